"""The footstep plan: the layout of the planner's "plan" vector, read by every controller.

The FootstepPlanner (walking/controllers) writes one plan per step, at its touchdown (with
step adjustment, `control.step_adjust`, it moves the landing point until the next one); the
posture and leg controllers and the Meshcat markers read it. All positions in W [m].

Imports: biped_drake.gait (support codes).
"""

from __future__ import annotations

from biped_drake.gait import LEFT, RIGHT

__all__ = [
    "PLAN_COM0",
    "PLAN_COP",
    "PLAN_LAND_RATE",
    "PLAN_P_LAND",
    "PLAN_P_STANCE",
    "PLAN_P_SWING0",
    "PLAN_SHIFT",
    "PLAN_SIZE",
    "PLAN_STANCE",
    "PLAN_STEP",
    "PLAN_U",
    "PLAN_W_HAT",
    "PLAN_X3",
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
PLAN_SIZE = 37


def other(side: int) -> int:
    """Return the other foot."""
    return LEFT if side == RIGHT else RIGHT
