"""The footstep plan: the layout of the planner's "plan" vector, read by every controller.

The FootstepPlanner (walking/planner) writes one plan per step, at its touchdown (with
step adjustment, `control.step_adjust`, it moves the landing point until the next one); the
posture and leg controllers and the Meshcat markers read it. All positions in W [m].
`StepClock`: the gait phase read from the plan's step start (touchdown by contact).

Imports: biped_drake.gait (support codes, the schedule).
"""

from __future__ import annotations

from biped_drake.gait import DOUBLE, LEFT, RIGHT, GaitSchedule

__all__ = [
    "PLAN_COM0",
    "PLAN_COP",
    "PLAN_GROUND",
    "PLAN_LAND_RATE",
    "PLAN_N_SWING0",
    "PLAN_P_LAND",
    "PLAN_P_STANCE",
    "PLAN_P_SWING0",
    "PLAN_SHIFT",
    "PLAN_SIZE",
    "PLAN_START",
    "PLAN_STANCE",
    "PLAN_STEP",
    "PLAN_TIMING",
    "PLAN_U",
    "PLAN_W_HAT",
    "PLAN_X3",
    "PLAN_YAW",
    "StepClock",
    "other",
]

# Layout of the planner's "plan" vector.
PLAN_STEP, PLAN_STANCE = 0, 1
PLAN_P_STANCE = slice(2, 5)  # stance sole center at the step's touchdown [m], W
PLAN_P_SWING0 = slice(5, 8)  # swing sole center at the step's touchdown [m], W
PLAN_P_LAND = slice(8, 11)  # landing point of the swing foot (Eq 39) [m], W
PLAN_COM0 = slice(11, 17)  # COM position and velocity at the touchdown [m, m/s], W
PLAN_X3 = slice(17, 23)  # DIPM state [p_c, pdot_c, p_g] (x rows, then y) at the touchdown
PLAN_U = slice(23, 25)  # the landing command given at the touchdown (x, y) [m]
PLAN_W_HAT = slice(25, 31)  # estimated constant step disturbance of Eq 38 (x, then y)
PLAN_SHIFT = slice(31, 33)  # the command's shift by the step adjustments so far (x, y) [m]
PLAN_LAND_RATE = slice(33, 35)  # the landing point's velocity (x, y) [m/s], W: its last change
#   by the step adjustment over the control period (zero without one)
PLAN_COP = slice(35, 37)  # offset (x, y) [m] of the step's pendulum pivot, the centre of
#   pressure the posture target swings about, from the stance sole's centre (the placement
#   QP's ankle strategy, `control.step_mpc`; zero without it)
PLAN_START = 37  # the current step's first tick (its touchdown; `StepClock` reads it)
PLAN_YAW = slice(38, 41)  # yaw [rad] about world z of the stance sole, of the swing sole at
#   lift-off and at its landing (a steered gait, `control.steering`; zero for the paper's)
PLAN_TIMING = slice(41, 44)  # the swing's timing [n_r, m_r, n_e]: from tick n_r on, its phase
#   rises from m_r to 1 at the tick n_e of its planned touchdown (nominally n_r the lift-off,
#   m_r = 0 and n_e = start + n_T; `StepClock`; the step timing adaptation moves n_e)
PLAN_GROUND = slice(44, 47)  # the ground's unit normal under the landing, W: the plane
#   through PLAN_P_STANCE estimated from the stance sole (blind, `gait.ground_estimate`,
#   `control.ground_estimate`; (0, 0, 1) otherwise)
PLAN_N_SWING0 = slice(47, 50)  # the same estimate under the swing sole at lift-off
PLAN_SIZE = 50


def other(side: int) -> int:
    """Return the other foot."""
    return LEFT if side == RIGHT else RIGHT


class StepClock:
    """Gait phase from the plan's step start and timing: touchdown by contact or the step
    timing adaptation (extensions).

    With `gait.touchdown: contact` the footstep planner starts step k+1 when the swing foot
    lands (its sole's normal force), not at a fixed tick, and writes the start tick into the
    plan (PLAN_START); with `gait.step_timing` it moves the swing's planned touchdown
    (PLAN_TIMING). Step k then has n_ds ticks of double support from its start, then single
    support on its stance foot, the swing phase m rising linearly to 1 at the planned
    touchdown n_e — from m_r at tick n_r, the last change of timing, so that m stays
    continuous — and held at 1 after it (a late touchdown: the swing foot goes on down,
    `late`) until the planner starts the next step. Before step 0: double support.

    by_time: the touchdown is at the planned end (the step timing without touchdown by
    contact), so the clock knows the next step's double support from that tick on, before
    the planner's plan of it is in force (as the fixed schedule does).
    """

    def __init__(self, schedule: GaitSchedule, by_time: bool = False):
        self.by_time = bool(by_time)
        self.time_step = schedule.time_step
        self.step_ticks = schedule.step_ticks
        self.ds_ticks = schedule.ds_ticks

    def start(self, plan, tick: int) -> None:
        """plan <- a step starting at tick (PLAN_START) on the nominal timing."""
        plan[PLAN_START] = tick
        plan[PLAN_TIMING] = [tick + self.ds_ticks, 0.0, tick + self.step_ticks]

    def local(self, plan, n: int) -> int:
        """Return the ticks since the current step's start at tick n (< 0 before walking)."""
        return -1 if plan[PLAN_STEP] < 0 else n - int(plan[PLAN_START])

    def support(self, plan, n: int) -> int:
        """Return the support code (DOUBLE, RIGHT, LEFT) at tick n under this plan."""
        local = self.local(plan, n)
        if local < self.ds_ticks or (self.by_time and n >= self.end(plan)):
            return DOUBLE
        return int(plan[PLAN_STANCE])

    def swing_phase(self, plan, n: int) -> float:
        """Return m in [0, 1] of the swing at tick n (1 when late), or -1 in double support."""
        if self.local(plan, n) < self.ds_ticks or (self.by_time and n >= self.end(plan)):
            return -1.0
        n_r, m_r, n_e = plan[PLAN_TIMING]
        return min(m_r + (1.0 - m_r) * (n - n_r) / (n_e - n_r), 1.0)

    def swing_duration(self, plan) -> float:
        """Return the swing's duration [s] at its current pace, 1 / (dm/dt)."""
        n_r, m_r, n_e = plan[PLAN_TIMING]
        return (n_e - n_r) * self.time_step / (1.0 - m_r)

    def end(self, plan) -> int:
        """Return the tick of the swing's planned touchdown n_e."""
        return int(plan[PLAN_TIMING.start + 2])

    def late(self, plan, n: int) -> float:
        """Return the time [s] the swing has gone on past its planned end at tick n (>= 0;
        0 by time)."""
        return 0.0 if self.by_time else max(n - self.end(plan), 0) * self.time_step
