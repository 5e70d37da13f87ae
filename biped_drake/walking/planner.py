"""The footstep planner LeafSystem: the DIPM's landing points (Eq 39), the step adjustment and
the placement QPs, and when each step starts (by the schedule, or by contact).

Timing as in `walking.controllers` (an update at tick n reads x_n and writes the plan in force
from tick n+1 on). By time, the decision runs on the tick before each step start (periodic
events at exact tick times) and the step adjustment every control period; by contact
(`Touchdown`), one event per tick watches the swing sole's force and starts the next step;
with the step timing adaptation (`control.step_timing`) the step adjustment also moves the
swing's planned touchdown, and one event per tick starts the next step then (or at the
contact).

Imports: numpy, pydrake.systems.framework, biped_drake (control, gait, model, walking).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from biped_drake.control import dipm
from biped_drake.control.footholds import TerrainSwing, snap_foothold
from biped_drake.control.ground_estimate import (
    LEVEL,
    GroundEstimate,
    GroundSwing,
    is_level,
    link_angular_speed,
    plane_height,
)
from biped_drake.control.plan import (
    PLAN_COM0,
    PLAN_COP,
    PLAN_GROUND,
    PLAN_LAND_RATE,
    PLAN_N_SWING0,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_SHIFT,
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_START,
    PLAN_STEP,
    PLAN_TIMING,
    PLAN_U,
    PLAN_W_HAT,
    PLAN_X3,
    PLAN_YAW,
    StepClock,
    other,
)
from biped_drake.control.reference import WalkingReference
from biped_drake.control.steering import SteeredGait
from biped_drake.control.step_adjust import (
    StepLimits,
    adjusted_landing,
    answers_push,
    capture_point,
    filtered_landing,
    landing_error,
)
from biped_drake.control.step_mpc import StepPlacement
from biped_drake.control.step_timing import StepTiming, choose_touchdown
from biped_drake.control.swing import PRESS_DROP, clearance_swing, swing_reference
from biped_drake.gait import LEFT, GaitSchedule, TickPhases
from biped_drake.model import dynamics
from biped_drake.model.legs import Leg
from biped_drake.model.robot import RobotModel
from biped_drake.rotation import turn_xy
from biped_drake.walking.controllers import RobotState

__all__ = ["FootstepPlanner", "StepAdjustment", "Touchdown"]


class FootstepPlanner(LeafSystem):
    """Once per step, the DIPM landing point of the next swing foot (Eq 39); with step
    adjustment, that point re-solved every control period until the touchdown.

    adjustment: None (the paper's planner) or a `StepAdjustment` (`control.step_adjust`):
    the landing point moves by the capture-point error carried to the touchdown, within the
    swing foot's reach and speed, and the DIPM then plans in the command shifted by the
    adjustments made so far (the walk goes on from where the pushed robot landed instead of
    stepping back to the original line).
    """

    def __init__(
        self,
        robot: RobotModel,
        legs: dict[int, Leg],
        schedule: GaitSchedule,
        planner: dipm.FootPlacementPlanner,
        initial_plan: np.ndarray,
        ground_height: float = 0.0,
        disturbance_gain: float = 0.0,
        adjustment: StepAdjustment | None = None,
        touchdown: Touchdown | None = None,
        terrain=None,
        cop_limit: float = 0.0,
        timing: StepTiming | None = None,
        ground: GroundEstimate | None = None,
    ):
        super().__init__()
        if timing is not None and adjustment is None:
            raise ValueError("the step timing adaptation needs the step adjustment")
        self.timing = timing
        # the known terrain (None: flat at ground_height): landings where a sole stands, the
        # move answered by the step's pivot up to cop_limit [m] (the ankle strategy)
        self.terrain, self.cop_limit = terrain, float(cop_limit)
        self._sole = (legs[LEFT].foot.half_length, legs[LEFT].foot.half_width)
        self._terrain_swing = None  # the swing reference over the known terrain (by contact)
        if terrain is not None and touchdown is not None:
            self._terrain_swing = TerrainSwing(terrain, touchdown.swing_height, self._sole[0])
        # blind, by contact: the ground under the landing estimated from the stance sole
        if ground is not None and (terrain is not None or touchdown is None):
            raise ValueError("the ground estimate is for blind walks with touchdown by contact")
        self.ground = ground
        if ground is not None:
            self._terrain_swing = GroundSwing(touchdown.swing_height, self._sole[0])
        if not 0.0 <= disturbance_gain < 1.0:
            raise ValueError(f"disturbance_gain must be in [0, 1), got {disturbance_gain}")
        self.disturbance_gain = float(disturbance_gain)
        self.robot, self.legs, self.schedule, self.planner = robot, legs, schedule, planner
        self.adjustment, self.touchdown = adjustment, touchdown
        self.rs = RobotState(robot)
        self.ground_height = float(ground_height)
        self.state_port = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        self._plan = self.DeclareDiscreteState(BasicVector(np.asarray(initial_plan, float)))
        self.DeclareStateOutputPort("plan", self._plan)
        self.num_decisions = 0
        self.num_adjustments = 0  # control periods whose landing point moved
        self.num_early = self.num_late = 0  # steps started before / after their planned tick
        self.num_retimed = 0  # control periods that moved the swing's planned touchdown
        self._ticks = ticks = TickPhases(schedule)
        # writes each step's start and timing, reads its phase
        self._clock = StepClock(schedule, by_time=touchdown is None)
        h = schedule.time_step
        if touchdown is not None:  # the swing foot's force ends the swing
            self.wrench_port = self.DeclareVectorInputPort("foot_wrenches", 6 * len(robot.feet))
            # [touched, held]: 1 once the swing sole has carried the touchdown force in the
            # swing's final descent (it may bounce off again before the nominal tick: the
            # touchdown has happened); the ticks it has been loaded in a row
            self._touched = self.DeclareDiscreteState(2)
            self._fz = {side: 6 * robot.feet.index(legs[side].foot) + 2 for side in legs}
        self._clocked = touchdown is not None or timing is not None
        if self._clocked:  # every tick: a step starts when due
            self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._on_tick_clock)
            return
        if ticks.binary_exact():  # only the ticks before step starts (exact event times)
            for period, offset in ticks.step_events():
                self.DeclarePeriodicDiscreteUpdateEvent(period * h, offset * h, self._update)
        else:  # every tick; acts on the tick before a step start
            self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._update)
        if adjustment is not None:
            self.DeclarePeriodicDiscreteUpdateEvent(adjustment.control_ticks * h, 0.0, self._adjust)

    def _com_state(self, x, v):
        kin = self.robot.kinematics(x)
        p_c = dynamics.center_of_mass(self.robot.tree, kin)
        v_c = dynamics.com_jacobian(self.robot.tree, kin) @ v
        return kin, p_c, v_c

    def _update(self, context, discrete_state):
        # Every tick: only the last tick before a step start acts (a table lookup otherwise).
        ticks = self._ticks
        n = int(round(context.get_time() / ticks.time_step))
        if not ticks.step_start(n + 1):
            return
        ph = self.schedule.phase(n + 1)
        self._decide(context, discrete_state, n, ph.step, ph.stance)

    def _on_tick_clock(self, context, discrete_state):
        """Every tick (touchdown by contact, or the step timing adaptation): start step
        k + 1 at tick n + 1 when it is due; otherwise the step adjustment's control period.
        By time the step is due at the swing's planned end; by contact when the swing foot
        carries more than the touchdown force after the earliest swing phase (early or on
        time), or else at the latest extension of the swing past its planned end (late)."""
        h = self.schedule.time_step
        n = int(round(context.get_time() / h))
        old = context.get_discrete_state(0).get_value()
        k = int(old[PLAN_STEP])
        if k < 0:
            if n + 1 == self.schedule.start_ticks:
                self._decide(context, discrete_state, n, 0, self.schedule.stance_of(0))
            return
        if self.touchdown is None:
            if n + 1 == self._clock.end(old):
                self._decide(context, discrete_state, n, k + 1, self.schedule.stance_of(k + 1))
                return
        elif self._touchdown_due(context, discrete_state, n, old):
            self._decide(context, discrete_state, n, k + 1, self.schedule.stance_of(k + 1))
            discrete_state.get_mutable_vector(self._touched).SetFromVector([0.0, 0.0])
            return
        if self.adjustment is not None and n % self.adjustment.control_ticks == 0:
            self._adjust(context, discrete_state)

    def _touchdown_due(self, context, discrete_state, n: int, old) -> bool:
        """Return True when the swing's sole has landed by tick n (touchdown by contact) or
        its extension is over; count it early or late against the planned end."""
        td = self.touchdown
        local = n + 1 - int(old[PLAN_START])
        end = self._clock.end(old)
        if local >= td.earliest_ticks:
            swing = other(int(old[PLAN_STANCE]))
            touched, held = context.get_discrete_state(self._touched).get_value()
            fz = self.wrench_port.Eval(context)[self._fz[swing]]
            loaded = fz > td.force
            held = held + 1.0 if loaded else 0.0  # ticks the sole has been loaded in a row
            high = False  # the swing reference still above the final descent
            if n + 1 < end:
                z = self._swing_z(old, self._clock.swing_phase(old, n + 1))
                high = z - old[PLAN_P_LAND][2] > td.early_height
            # a touch in the final descent, up to the nominal tick: any load above
            # touch_force; in the extension (late) the touchdown force
            light = min(td.touch_force, td.force) if n + 1 <= end else td.force
            touched = touched or (fz > light and not high)
            discrete_state.get_mutable_vector(self._touched).SetFromVector([touched, held])
            if high:  # early: the sole loaded for a while (not a scuff) with the foot up
                landed = held >= td.confirm_ticks
            else:  # on time (a touch in the final descent, maybe bounced off) or late
                landed = bool(touched) and n + 1 >= end
            if landed or n + 1 >= end + td.max_late_ticks:
                self.num_early += n + 1 < end
                self.num_late += n + 1 > end
                return True
        return False

    def _stance_ground(self, kin, v, stance: int):
        """Return (the ground normal (3,) read from the stance sole, its centre (3,) [m]), W,
        or None while that sole turns faster than the estimate's settled rate."""
        foot = self.legs[stance].foot
        if not self.ground.is_settled(link_angular_speed(kin, foot.link, v)):
            return None
        R_WS, p_WS = self.robot.foot_pose(kin, foot)
        return self.ground.normal(R_WS), p_WS

    def _swing_z(self, plan, m: float) -> float:
        """Return the swing reference's height [m] at phase m: the leg controller's (Eq 44,
        or the swing over the known terrain)."""
        td, T_sw = self.touchdown, self._clock.swing_duration(plan)
        p0, p1 = plan[PLAN_P_SWING0], plan[PLAN_P_LAND]
        over = self._terrain_swing.of(plan) if self._terrain_swing is not None else None
        if over is None:
            return float(swing_reference(p0, p1, td.swing_height, m, T_sw)[0][2])
        return float(clearance_swing(p0, p1, over[0], m, T_sw)[0][2])

    def _decide(self, context, discrete_state, n: int, step: int, stance: int) -> None:
        """Start step `step` (stance foot `stance`) at tick n + 1: its plan (Eq 39 / the
        placement QPs) from the state at tick n."""
        contact = self.touchdown is not None
        h = self.schedule.time_step
        x, v = self.rs.split(self.state_port.Eval(context))
        kin, p_c, v_c = self._com_state(x, v)
        # Predict the touchdown tick with the pendulum of the ending step (its pivot is the
        # previous stance foot; before step 0, the foot the initial movement swings over).
        old = context.get_discrete_state(0).get_value()
        pivot = old[PLAN_P_STANCE][:2] + old[PLAN_COP] if step > 0 else old[PLAN_P_SWING0][:2]
        a_c = np.zeros(3)
        a_c[:2] = self.planner.omega**2 * (p_c[:2] - pivot)
        p_c = p_c + h * v_c + 0.5 * h * h * a_c
        v_c = v_c + h * a_c
        end = self._clock.end(old)
        late = n + 1 - end  # [ticks] after the planned end (< 0: early)
        retimed = end != int(old[PLAN_START]) + self.schedule.step_ticks
        if contact and step > 0:
            # An early / late touchdown: the DIPM (Eq 38, a fixed step period) plans from
            # the COM state the ending step's pendulum had at the planned touchdown; from
            # the actual one, a late step's extra travel read as a state error was answered
            # with steps at the reach (the timing is not a disturbance to correct).
            if late != 0:
                omega = self.planner.omega
                xy, vxy, _ = dipm.lipm_closed_form(p_c[:2], v_c[:2], pivot, omega, -late * h)
                p_c, v_c = p_c.copy(), v_c.copy()
                p_c[:2], v_c[:2] = xy, vxy
        p_st = self.robot.foot_pose(kin, self.legs[stance].foot)[1].copy()
        p_sw = self.robot.foot_pose(kin, self.legs[other(stance)].foot)[1].copy()
        if self.terrain is not None:  # the known ground under the soles
            p_st[2], p_sw[2] = self.terrain.height(np.stack([p_st[:2], p_sw[:2]]))
        elif not contact:  # the paper's: the ground is at ground_height
            p_st[2] = p_sw[2] = self.ground_height
        # else the soles where they are: the next landing expected at the stance's height,
        # or on the plane of the stance sole (the ground estimate)
        n_st = n_sw = LEVEL
        if self.ground is not None:
            n_sw = self.ground.normal(self.robot.foot_pose(kin, self.legs[other(stance)].foot)[0])
            read = self._stance_ground(kin, v, stance)
            # still turning onto its ground: the ground the other sole stood on
            n_st = n_sw if read is None else self.ground.landing_normal(read[0], n_sw)
        # The ending step's landing command: the DIPM's, or where the adjustment moved it.
        u_prev, shift = old[PLAN_U], old[PLAN_SHIFT]
        adjusted, cop = np.zeros(2), np.zeros(2)
        if self.adjustment is not None and step > 0:
            adjusted = old[PLAN_P_LAND][:2] - old[PLAN_U]
            u_prev, shift = old[PLAN_P_LAND][:2], shift + adjusted
        # Disturbance estimate (extension, gain 0 = the paper's DIPM): the residual of Eq 38's
        # one-step prediction from the previous touchdown, low-pass filtered; sagittal plane
        # only (the lateral residual alternates with the support side). A step the
        # adjustment moved by more than PUSHED_STEP answered a push, not a constant
        # disturbance: it is left out, as is a step that ended off its nominal tick (touchdown
        # by contact, or the step timing adaptation: Eq 38's period did not hold).
        # Steered (control.steering): "sagittal" is the heading's axis; w_hat is kept in the
        # heading frame of the step and its offset turned back to W.
        psi = self._gait_heading(step)
        w_hat = old[PLAN_W_HAT].reshape(2, 3).copy()
        pushed = answers_push(adjusted)
        if step > 0 and self.disturbance_gain > 0.0 and not (pushed or retimed) and late == 0:
            x3_prev = old[PLAN_X3].reshape(2, 3)
            pred = self.planner.predict(x3_prev[:, 0], x3_prev[:, 1], x3_prev[:, 2], u_prev)
            # the ending step's pivot offset (the ankle strategy) is not a disturbance
            pred += np.outer(old[PLAN_COP], self.planner.A[:, 2])
            x3_now = np.stack([p_c[:2], v_c[:2], p_st[:2]], axis=-1)
            residual = turn_xy(x3_now - pred, -psi) if psi is not None else x3_now - pred
            w_hat[0] += self.disturbance_gain * (residual[0] - w_hat[0])
        offset = self.planner.compensation(w_hat)
        if psi is not None:
            offset = turn_xy(offset, psi)
        if self.adjustment is None:
            land = self.planner.next_landing(step, p_c[:2], v_c[:2], p_st[:2], offset)
        else:  # Eq 39 in the command shifted by the adjustments so far
            land = shift + self.planner.next_landing(
                step, p_c[:2] - shift, v_c[:2], p_st[:2] - shift, offset
            )
            placement, sagittal = self.adjustment.placement, self.adjustment.sagittal
            if psi is not None and (placement is not None or sagittal is not None):
                # in the landing's heading frame (the mid yaw of the two soles), where the
                # reach's bounds hold
                psi1 = self.planner.gait.step_heading(step + 1)
                land, cop = self._place_turned(step, psi1, p_c, v_c, p_st, shift, land, w_hat)
            else:
                if placement is not None:  # laterally: the placement QP over a few steps
                    land[1], cop[1] = placement.solve(step, p_c[1], v_c[1], p_st[1], shift[1])
                if sagittal is not None:  # and in x, with the disturbance estimate predicted
                    land[0], cop[0] = sagittal.solve(
                        step, p_c[0], v_c[0], p_st[0], shift[0], w_hat[0]
                    )
        z_land = p_st[2] if contact else self.ground_height
        if self.ground is not None:
            z_land = plane_height(land, p_st, n_st)
        if self.terrain is not None:  # moved to where the sole stands (footholds.snap_foothold)
            gait = self.planner.gait
            yaw, planned = gait.foot_yaw(step + 1), gait.foothold(step + 1) + shift
            stand = snap_foothold(self.terrain, land, yaw, *self._sole, toward=planned)
            # The DIPM's landing moved by delta to where the sole stands: the pivot of this
            # step moved by c carries the COM's divergent component there too (Eq 37 about
            # p_g + c: d xi(k+1) / dc = 1 - e^(omega T)), within the sole's cop_limit.
            delta = stand.p[:2] - land
            gain = 1.0 - math.exp(self.planner.omega * self.schedule.step_period)
            cop = np.clip(cop + delta / gain, -self.cop_limit, self.cop_limit)
            land, z_land = stand.p[:2], stand.p[2]
        plan = np.zeros(PLAN_SIZE)
        plan[PLAN_X3] = np.stack([p_c[:2], v_c[:2], p_st[:2]], axis=-1).ravel()
        plan[PLAN_U] = land
        plan[PLAN_W_HAT] = w_hat.ravel()
        plan[PLAN_SHIFT] = shift
        plan[PLAN_STEP], plan[PLAN_STANCE] = step, stance
        plan[PLAN_P_STANCE], plan[PLAN_P_SWING0] = p_st, p_sw
        plan[PLAN_P_LAND] = [land[0], land[1], z_land]
        plan[PLAN_COM0] = np.r_[p_c, v_c]
        plan[PLAN_COP] = cop
        plan[PLAN_GROUND], plan[PLAN_N_SWING0] = n_st, n_sw
        self._clock.start(plan, n + 1)
        if psi is not None:  # the swing sole turns from its last stance yaw to its landing's
            gait = self.planner.gait
            plan[PLAN_YAW] = [gait.foot_yaw(j) for j in (step, step - 1, step + 1)]
        discrete_state.get_mutable_vector(0).SetFromVector(plan)
        self.num_decisions += 1

    def _place_turned(self, step, psi, p_c, v_c, p_st, shift, land, w_hat):
        """Return (landing (2,), pivot offset (2,)) [m], W, of the placement QPs solved in the
        heading frame of step `step` (a steered gait: W turned by psi about z); the planes
        without a QP keep Eq 39's landing. w_hat is of that frame already."""
        pc, vc, pg, sh, u = (turn_xy(a[:2], -psi) for a in (p_c, v_c, p_st, shift, land))
        cop = np.zeros(2)
        placement, sagittal = self.adjustment.placement, self.adjustment.sagittal
        if placement is not None:
            u[1], cop[1] = placement.solve(step, pc[1], vc[1], pg[1], sh[1], heading=psi)
        if sagittal is not None:
            u[0], cop[0] = sagittal.solve(step, pc[0], vc[0], pg[0], sh[0], w_hat[0], psi)
        return turn_xy(u, psi), turn_xy(cop, psi)

    def _gait_heading(self, step: int) -> float | None:
        """Return the commanded heading psi_k [rad] of a steered gait (None: the paper's)."""
        gait = self.planner.gait
        return gait.step_heading(step) if isinstance(gait, SteeredGait) else None

    def _adjust(self, context, discrete_state):
        """Step adjustment (`control.step_adjust`): move the landing point of the step in
        progress by the capture-point error carried to its touchdown; with the step timing
        adaptation (`control.step_timing`) move that touchdown too when the landing point
        is out of reach. Over known terrain not in the last freeze_time of a swing between
        heights more than PRESS_DROP apart (a stair, a stride on a steep slope): moved then,
        the sole landed on its toe's corner down the stairs (docs/decisions.md)."""
        adj, clock = self.adjustment, self._clock
        ticks = self._ticks
        h = ticks.time_step
        n = int(round(context.get_time() / h))
        old = context.get_discrete_state(0).get_value()
        k = int(old[PLAN_STEP])
        if k < 0 or (not self._clocked and ticks.step_start(n + 1)):
            return  # before walking, or the step decision's tick (`_update` acts)
        t = (n + 1) * h  # the landing point in force from tick n + 1 on
        end = clock.end(old)
        tau = end * h - t  # to the planned touchdown
        frozen = (  # over known terrain, a swing's final descent onto another height
            self.terrain is not None
            and tau < adj.freeze_time
            and abs(old[PLAN_P_LAND][2] - old[PLAN_P_SWING0][2]) > PRESS_DROP
        )
        if tau <= 0.0 or frozen:  # or a late touchdown (by contact): it stays, at rest
            if np.any(old[PLAN_LAND_RATE]):
                plan = old.copy()
                plan[PLAN_LAND_RATE] = 0.0
                discrete_state.get_mutable_vector(0).SetFromVector(plan)
            return
        x, v = self.rs.split(self.state_port.Eval(context))
        kin, p_c, v_c = self._com_state(x, v)
        omega = self.planner.omega
        p_ref, v_ref, _ = adj.reference.posture_target(t, old)
        xi, xi_plan = capture_point(p_c + h * v_c, v_c, omega), capture_point(p_ref, v_ref, omega)
        sigma = 1 if other(int(old[PLAN_STANCE])) == LEFT else -1
        psi = self._gait_heading(k + 1)  # the reach in the landing step's heading frame
        heading = 0.0 if psi is None else psi
        lift_off = int(old[PLAN_START]) + self.schedule.ds_ticks
        if self.timing is None:
            delta = landing_error(xi, xi_plan, omega, tau, adj.deadband)
        else:  # the touchdown of Eq (2) (control.step_timing), and its landing's move
            nominal = int(old[PLAN_START]) + self.schedule.step_ticks
            pivot = old[PLAN_P_STANCE][:2] + old[PLAN_COP]
            new_end, delta = choose_touchdown(
                self.timing, (t, h, lift_off, end, nominal), old[PLAN_U], xi, xi_plan, pivot,
                omega, old[PLAN_P_STANCE], sigma, adj.limits, old[PLAN_P_LAND], heading,
                adj.deadband,
            )  # fmt: skip
            if new_end != end:
                m = max(clock.swing_phase(old, n + 1), 0.0)
                old = old.copy()
                old[PLAN_TIMING] = [max(n + 1, lift_off), m, new_end]
                end, tau = new_end, new_end * h - t
                self.num_retimed += 1
                discrete_state.get_mutable_vector(0).SetFromVector(old)
        land = adjusted_landing(
            old[PLAN_U], delta, old[PLAN_P_STANCE], sigma, adj.limits, old[PLAN_P_LAND],
            adj.control_ticks * h, heading,
        )  # fmt: skip
        if adj.filter_time > 0.0:  # scaled by Eq (1)'s amplification relative to lift-off
            scale = math.exp(omega * (tau - (end - lift_off) * h))
            land = filtered_landing(
                old[PLAN_P_LAND], land, adj.control_ticks * h, adj.filter_time * min(scale, 1.0)
            )
        moved = not np.array_equal(land, old[PLAN_P_LAND][:2])
        n_st, z_land = old[PLAN_GROUND], old[PLAN_P_LAND][2]
        stance = int(old[PLAN_STANCE])
        read = self._stance_ground(kin, v, stance) if self.ground is not None else None
        if read is not None:  # the stance sole has settled on its ground: read it again
            n_st = self.ground.landing_normal(read[0], old[PLAN_N_SWING0])
            # on a slope, the plane through the sole where it is now (it may have turned
            # onto the slope since the touchdown, its centre moving by up to a centimetre);
            # level, at the stance's height at the touchdown (as `_decide`)
            z_land = old[PLAN_P_STANCE][2] if is_level(n_st) else plane_height(land, read[1], n_st)
        regrounded = not (np.array_equal(n_st, old[PLAN_GROUND]) and z_land == old[PLAN_P_LAND][2])
        if not (moved or regrounded) and not np.any(old[PLAN_LAND_RATE]):
            return
        plan = old.copy()
        plan[PLAN_P_LAND.start : PLAN_P_LAND.start + 2] = land
        if self.terrain is not None:  # the known ground under the moved landing point
            plan[PLAN_P_LAND.start + 2] = float(self.terrain.height(land))
        elif self.ground is not None:  # the estimated ground under it
            plan[PLAN_GROUND] = n_st
            plan[PLAN_P_LAND.start + 2] = z_land
        # The landing point's velocity over this control period, fed forward by the legs.
        plan[PLAN_LAND_RATE] = (land - old[PLAN_P_LAND][:2]) / (adj.control_ticks * h)
        discrete_state.get_mutable_vector(0).SetFromVector(plan)
        self.num_adjustments += moved


@dataclass(frozen=True)
class StepAdjustment:
    """The FootstepPlanner's step adjustment: the posture reference (its capture-point plan),
    the swing foot's limits, the adjustment period in plant ticks and the deadband of
    `control.step_adjust.landing_error`."""

    reference: WalkingReference
    limits: StepLimits
    control_ticks: int
    deadband: float = 0.001  # [m] capture-point errors at touchdown left to the DIPM
    placement: StepPlacement | None = None  # lateral landings at step starts (None: Eq 39)
    sagittal: StepPlacement | None = None  # sagittal landings at step starts (None: Eq 39)
    # [s] the landing point's low-pass (`filtered_landing`; 0: none) at lift-off, scaled by
    # e^(omega (tau - T_sw)) toward the touchdown (Eq (1)'s noise gain relative to lift-off:
    # a late push is answered at once)
    filter_time: float = 0.0
    # [s] over known terrain the landing point stays put over the last freeze_time of a
    # swing between heights more than PRESS_DROP apart (`gait.known_terrain_freeze`; 0: never)
    freeze_time: float = 0.0


@dataclass(frozen=True)
class Touchdown:
    """Touchdown by contact (`gait.touchdown: contact`): the swing ends when its sole carries
    more than `force` [N], from `earliest_ticks` after the step's start (the swing phase
    `gait.earliest_touchdown`) — before its nominal end only while the swing reference is
    more than `early_height` above the landing point (ground higher than expected) and the
    sole has been loaded for `confirm_ticks` ticks in a row (a scuff is not a landing; a
    touch in the last millimetres of the descent waits for the nominal tick) — or at the
    latest `max_late_ticks` past its nominal end, its foot going on down meanwhile at up to
    `extension_speed` [m/s] (`control.swing.swing_extension`)."""

    force: float
    earliest_ticks: int
    max_late_ticks: int
    extension_speed: float
    swing_height: float  # [m] the swing's peak height (Eq 44)
    early_height: float  # [m] a contact counts as early while the swing reference is higher
    confirm_ticks: int  # an early contact must load the sole this many ticks in a row
    # [N] in the final descent, up to the nominal tick, a lighter load latches the touch (on
    # flat ground the swing reaches its landing point at rest, the sole barely loaded: at
    # 30 N every other step started ~11 ms late at 0.4 m/s, 0.5 s/step); inf: `force`
    touch_force: float = math.inf
