"""The controller's LeafSystems: thin shells over posture and legs (the footstep planner:
`walking.planner`).

Timing (all on the plant's tick grid, h = time_step; tick n is time n h):
- The upper layer (footstep planner, posture QP, swing IK) runs in periodic discrete updates.
  An update at tick n reads the plant state x_n and computes what is in force from tick n+1
  on (Drake applies same-time updates together, and the plant's update at tick n reads the
  pre-update values). So the upper layer acts on a one-tick-old measurement; the phase it
  plans for (support, swing phase, reference time) is that of tick n+1, so nothing lags.
- The posture QP and the swing IK run every `control_ticks` ticks and, in addition, on the
  tick before each support change (touchdown, lift-off; `TickPhases.due`). The phase
  durations need not be multiples of the control period (e.g. 51 ticks of double support),
  and without the extra update the lower layer would switch support with references planned
  for the old phase for up to control_ticks - 1 ticks: at a lift-off, the new swing leg
  servoed to the joint references held since its previous swing (tens of degrees off) and
  the stance foot alone given the double-support share of the weight.
- The lower layer (hybrid position/force control, `legs.WholeBodyForceControl`) is the
  controller's torque output: computed from the plant state of the same tick, no delay.
  The plant's outputs depend on its state only, so this feedthrough makes no algebraic loop.

Cost: the per-tick paths (the torque output, the upper layer's idle ticks) read the gait phase
from a table of one two-step cycle (`TickPhases`, built from `GaitSchedule.phase`) and do their
arithmetic in numba kernels; the swing leg's IK evaluates the leg's chain only.
"""

from __future__ import annotations

import logging

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from biped_drake.control.arm_swing import ArmSwing
from biped_drake.control.foot_wrench_qp import FootWrenchQP
from biped_drake.control.footholds import TerrainSwing
from biped_drake.control.ground_estimate import GroundSwing
from biped_drake.control.plan import (
    PLAN_LAND_RATE,
    PLAN_P_LAND,
    PLAN_P_SWING0,
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_START,
    PLAN_STEP,
    PLAN_U,
    PLAN_YAW,
    StepClock,
    other,
)
from biped_drake.control.posture import PostureGains, posture_feedback, yield_to_step
from biped_drake.control.reference import WalkingReference
from biped_drake.control.step_adjust import answers_push, is_lateral
from biped_drake.control.swing import (
    clearance_phase,
    clearance_swing,
    cosine_blend,
    swing_extension,
    swing_reference,
)
from biped_drake.control.whole_body import WholeBodyForceControl
from biped_drake.gait import DOUBLE, LEFT, RIGHT, GaitSchedule, TickPhases, smoothstep
from biped_drake.model import dynamics
from biped_drake.model.dynamics import GRAVITY
from biped_drake.model.legs import Leg, solve_leg_ik_velocity
from biped_drake.model.robot import RobotModel
from biped_drake.rotation import rodrigues, yaw_matrix

_log = logging.getLogger(__name__)


class RobotState:
    """Shared helpers to read the plant state [x; v] into paper quantities."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.nx = robot.num_positions
        self.nv = robot.num_velocities

    def split(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (x, v) from the plant state vector."""
        return s[: self.nx], s[self.nx : self.nx + self.nv]


class _UpperLayer(LeafSystem):
    """A controller LeafSystem whose `_update` runs on the ticks it is due (control ticks and
    the tick before each support change: `TickPhases.due`).

    With a time step that is a power of 2 the due ticks are the times of a few periodic
    events (`TickPhases.due_events`): no Python call on the other ticks. Otherwise (a time
    step not exact in binary, whose event times would drift from the ticks) one event per
    tick checks `due`.
    """

    def _declare_ticks(
        self, schedule: GaitSchedule, control_ticks: int, clock: StepClock | None = None
    ) -> None:
        self.control_ticks = int(control_ticks)
        self._ticks = ticks = TickPhases(schedule)
        self._clock = clock
        self._last_tick = -1  # the tick of the last update (two events may share a tick)
        self._last_step = None  # touchdown by contact: the (step, start) last updated for
        h = schedule.time_step
        if clock is not None:  # every tick: the support changes when the plan says
            self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._on_tick_clock)
            return
        if not ticks.binary_exact():
            self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._on_tick)
            return
        for period, offset in ticks.due_events(control_ticks):
            self.DeclarePeriodicDiscreteUpdateEvent(period * h, offset * h, self._on_due)

    def _on_tick(self, context, discrete_state):
        ticks = self._ticks
        if ticks.due(int(round(context.get_time() / ticks.time_step)), self.control_ticks):
            self._update(context, discrete_state)

    def _on_tick_clock(self, context, discrete_state):
        """The plan's clock: due on control ticks, before a support change under the
        current plan, and (touchdown by contact) on the first tick of a new plan (a step the
        planner started); by time the support change is known the tick before it."""
        n = int(round(context.get_time() / self._ticks.time_step))
        plan = self.plan_port.Eval(context)
        clock, step = self._clock, (plan[PLAN_STEP], plan[PLAN_START])
        if (
            n % self.control_ticks == 0
            or clock.support(plan, n + 1) != clock.support(plan, n)
            or (step != self._last_step and not clock.by_time)
        ):
            self._last_step = step
            self._update(context, discrete_state)

    def _support_next(self, plan, n: int) -> int:
        """Return the support code at tick n + 1 (the schedule's, or the plan's clock)."""
        if self._clock is None:
            return self.schedule.phase(n + 1).support
        return self._clock.support(plan, n + 1)

    def _on_due(self, context, discrete_state):
        n = int(round(context.get_time() / self._ticks.time_step))
        if n != self._last_tick:  # a change event on a control tick: one update
            self._last_tick = n
            self._update(context, discrete_state)


class PostureController(_UpperLayer):
    """COM/attitude feedback (Eq 16) distributed to the feet by the QP (Eqs 22-36).

    push_yield: in single support while the plan's landing point has been moved by the step
    adjustment by more than PUSHED_STEP (the step answers a push), the sagittal COM
    feedback is scaled by 1 - push_yield (`control.posture.yield_to_step`; 0: the paper's).
    hip_weight: then too, when the capture point's error points more sideways than along
    the heading (a lateral push), the QP's weights of the moment about the COM's
    horizontal axes (w4, w5 of Eq 26) are scaled by hip_weight (the hip strategy; 1: the
    paper's).
    """

    def __init__(
        self,
        robot: RobotModel,
        legs: dict[int, Leg],
        schedule: GaitSchedule,
        reference: WalkingReference,
        qp: FootWrenchQP,
        gains: PostureGains,
        inertia: np.ndarray,
        control_ticks: int = 1,
        gravity=(0.0, 0.0, -GRAVITY),
        clock: StepClock | None = None,
        push_yield: float = 0.0,
        hip_weight: float = 1.0,
    ):
        super().__init__()
        if not 0.0 <= push_yield <= 1.0:
            raise ValueError(f"push_yield must be in [0, 1], got {push_yield}")
        if not 0.0 < hip_weight <= 1.0:
            raise ValueError(f"hip_weight must be in (0, 1], got {hip_weight}")
        self.push_yield = float(push_yield)
        self._hip_weights = None  # the QP's C1 diagonal while a step answers a push
        if hip_weight < 1.0:
            self._hip_weights = np.array(qp.weights, dtype=float)
            self._hip_weights[3:5] *= hip_weight
        self.robot, self.legs, self.schedule, self.ref, self.qp = (
            robot,
            legs,
            schedule,
            reference,
            qp,
        )
        self.gains, self.inertia = gains, np.asarray(inertia, float)
        self.gravity = np.asarray(gravity, float)
        self.mass = robot.total_mass
        self.rs = RobotState(robot)
        self.state_port = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        self.plan_port = self.DeclareVectorInputPort("plan", PLAN_SIZE)
        w0 = np.zeros(12)
        w0[2] = w0[8] = 0.5 * self.mass * -self.gravity[2]
        self._wrench = self.DeclareDiscreteState(BasicVector(w0))
        self._target = self.DeclareDiscreteState(BasicVector(np.zeros(9)))
        # Every tick; acts when due (control ticks and the ticks before a support change).
        self._declare_ticks(schedule, control_ticks, clock)
        self.DeclareStateOutputPort("foot_wrench_ref", self._wrench)
        self.DeclareStateOutputPort("com_target", self._target)

    def _update(self, context, discrete_state):
        """COM/attitude feedback (Eq 16) -> foot-wrench QP (Eqs 22-36) for tick n + 1."""
        n = self.schedule.tick(context.get_time())
        t1 = (n + 1) * self.schedule.time_step
        x, v = self.rs.split(self.state_port.Eval(context))
        plan = self.plan_port.Eval(context)
        support = self._support_next(plan, n)
        robot = self.robot
        kin = robot.kinematics(x)
        p_c = dynamics.center_of_mass(robot.tree, kin)
        v_c = dynamics.com_jacobian(robot.tree, kin) @ v
        p_ref, v_ref, a_ref = self.ref.posture_target(t1, plan)
        weights = None  # the QP's own
        if (self.push_yield > 0.0 or self._hip_weights is not None) and support != DOUBLE:
            moved = plan[PLAN_P_LAND][:2] - plan[PLAN_U]
            if plan[PLAN_STEP] >= 0 and answers_push(moved):
                heading = plan[PLAN_YAW.start]  # the stance sole's yaw (0: the paper's)
                if self._hip_weights is not None:
                    # the push's direction: the capture point's error (Eq 37's omega), from
                    # the target before the yield moves it; sagittally the yield's trunk
                    # comes first
                    xi_err = (p_c - p_ref) + (v_c - v_ref) / self.ref.gait.omega
                    if is_lateral(xi_err, heading):
                        weights = self._hip_weights
                if self.push_yield > 0.0:
                    p_ref, v_ref = yield_to_step(p_ref, v_ref, p_c, v_c, heading, self.push_yield)
        R_ref, w_ref = self.ref.attitude(t1)
        u_star = posture_feedback(
            p_c, v_c, x[3:12].reshape(3, 3), v[3:6],
            p_WCm_ref=p_ref, R_WB_ref=R_ref, gains=self.gains, mass=self.mass,
            inertia=self.inertia, v_WCm_ref=v_ref, a_WCm_ref=a_ref, w_WB_ref=w_ref,
            g_W=self.gravity,
        )  # fmt: skip
        R_R, p_R = robot.foot_pose(kin, self.legs[RIGHT].foot)
        R_L, p_L = robot.foot_pose(kin, self.legs[LEFT].foot)
        sup_R = support in (DOUBLE, RIGHT)
        sup_L = support in (DOUBLE, LEFT)
        f_A = self.qp.solve(u_star, p_R - p_c, p_L - p_c, sup_R, sup_L, R_R, R_L, weights)
        discrete_state.get_mutable_vector(0).SetFromVector(f_A)
        discrete_state.get_mutable_vector(1).SetFromVector(np.concatenate([p_ref, v_ref, a_ref]))


class LegController(_UpperLayer):
    """Hybrid position/force control of the legs; joint servo of the upper body.

    arm_swing: None (the arms held at rest, the paper's walk) or a `control.arm_swing.ArmSwing`
    whose shoulder references are added to the rest pose at every update, blended in over
    the initial movement (a smoothstep of t / t0).
    """

    def __init__(
        self,
        robot: RobotModel,
        legs: dict[int, Leg],
        schedule: GaitSchedule,
        theta_rest: np.ndarray,
        swing_height: float,
        kp_joint: float = 2500.0,
        kd_joint: float = 100.0,
        control_ticks: int = 1,
        gravity=(0.0, 0.0, -GRAVITY),
        arm_swing: ArmSwing | None = None,
        clock: StepClock | None = None,
        extension_speed: float = 0.0,
        terrain=None,
        ground_estimate: bool = False,
    ):
        super().__init__()
        self.robot, self.legs, self.schedule = robot, legs, schedule
        # the known terrain (None: flat): swings over its heights, soles along its normals
        half = legs[LEFT].foot.half_length
        self._over = None if terrain is None else TerrainSwing(terrain, swing_height, half)
        if ground_estimate:  # blind: over the ground the planner estimated (the plan's)
            if terrain is not None:
                raise ValueError("the ground estimate is for blind walks (terrain None)")
            self._over = GroundSwing(swing_height, half)
        self.arm_swing = arm_swing
        self.rs = RobotState(robot)
        self.N = robot.num_joints
        self.swing_height = float(swing_height)
        self.kp, self.kd = float(kp_joint), float(kd_joint)
        self.wbc = WholeBodyForceControl(robot, legs, gravity)
        self.effort = np.where(np.isfinite(robot.joint_effort), robot.joint_effort, np.inf)
        self.state_port = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        self.plan_port = self.DeclareVectorInputPort("plan", PLAN_SIZE)
        self.wrench_port = self.DeclareVectorInputPort("foot_wrench_ref", 12)
        theta_rest = np.asarray(theta_rest, float)
        self._theta_rest = theta_rest.copy()
        # Joint references [theta_ref, thetadot_ref, thetaddot_ref, t_ref] of the servo joints,
        # consistent with the measured state at t_ref; the torque output extrapolates them to
        # its own time (second-order hold), so the base motion during the hold is compensated.
        self._ref = self.DeclareDiscreteState(
            BasicVector(np.r_[theta_rest, np.zeros(2 * self.N), 0.0])
        )
        # Every tick; acts when due (control ticks and the ticks before a support change).
        self._declare_ticks(schedule, control_ticks, clock)
        self.extension_speed = float(extension_speed)
        self.DeclareStateOutputPort("joint_ref", self._ref)
        self.DeclareVectorOutputPort(
            "joint_torque", self.N, self._calc_torque,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.all_state_ticket(),
                                   self.time_ticket()},
        )  # fmt: skip
        self.num_saturated = 0
        self.max_ik_error = 0.0
        self._nx, self._nv = robot.num_positions, robot.num_velocities
        self._eye = np.eye(3)

    def _update(self, context, discrete_state):
        """Swing-foot reference (Eqs 43-44) -> Newton IK -> joint references."""
        t = context.get_time()
        n = self.schedule.tick(t)
        if self._clock is None:
            m, late, plan = self.schedule.phase(n + 1).swing_phase, 0.0, None
            T_sw = self.schedule.swing_duration
        else:  # the phase and pace from the plan (touchdown by contact, step timing)
            plan = self.plan_port.Eval(context)
            m, late = self._clock.swing_phase(plan, n + 1), self._clock.late(plan, n + 1)
            T_sw = self._clock.swing_duration(plan)
        ref = discrete_state.get_mutable_vector(0)
        N = self.N
        if m < 0:
            old = ref.get_value()
            if np.any(old[N : 3 * N] != 0.0) or self.arm_swing is not None:
                new = np.zeros(3 * N + 1)
                new[:N] = old[:N]
                new[3 * N] = t
                self._swing_arms(context, t, new)
                ref.SetFromVector(new)
            return
        x, v = self.rs.split(self.state_port.Eval(context))
        if plan is None:
            plan = self.plan_port.Eval(context)
        swing = self.legs[other(int(plan[PLAN_STANCE]))]
        over = self._over.of(plan) if self._over is not None else None
        if over is None:  # Eqs 43-44
            p_ref, v_ref = swing_reference(
                plan[PLAN_P_SWING0], plan[PLAN_P_LAND], self.swing_height, m, T_sw,
                plan[PLAN_LAND_RATE],
            )  # fmt: skip
        else:  # rise over the known ground, then across and down
            p_ref, v_ref = clearance_swing(
                plan[PLAN_P_SWING0], plan[PLAN_P_LAND], over[0], m, T_sw,
                plan[PLAN_LAND_RATE],
            )  # fmt: skip
        if late > 0.0:  # touchdown by contact, late: the foot goes on down
            depth, rate = swing_extension(late, self.extension_speed)
            p_ref[2] -= depth
            v_ref[2] -= rate
        old = ref.get_value()
        joints = swing.joints
        # Warm start: the previous reference extrapolated to now (Newton then needs ~1 step).
        dt = t - old[3 * N]
        guess = old[joints] + old[N + joints] * dt
        V_ref = np.zeros(6)
        V_ref[3:] = v_ref
        R_ref = self._eye
        _, yaw0, yaw1 = plan[PLAN_YAW]
        if over is not None:  # the sole turns onto the landing's slope
            _, R0, rot = over
            s, ds = clearance_phase(m)
            R_ref = rodrigues(s * rot) @ R0
            V_ref[:3] = ds * rot / T_sw
        elif yaw0 != 0.0 or yaw1 != 0.0:  # a steered gait: the sole turns as Eq 43 moves it
            s, ds = cosine_blend(m)
            R_ref = yaw_matrix(yaw0 + s * (yaw1 - yaw0))
            V_ref[2] = ds * (yaw1 - yaw0) / T_sw
        theta, thetadot, _, err = solve_leg_ik_velocity(
            self.robot, x, v, swing, guess, R_ref, p_ref, V_ref, tol=1e-7, max_iter=8
        )
        self.max_ik_error = max(self.max_ik_error, err)
        new = np.zeros(3 * N + 1)  # [theta_ref, thetadot_ref, thetaddot_ref, t_ref]
        new[:N] = old[:N]
        new[joints] = theta
        new[N + joints] = thetadot
        # Feedforward acceleration: backward difference of the velocity reference over the
        # time since the last update (zero on the first swing tick).
        if m > 0.0 and dt > 0.0:
            new[2 * N + joints] = (thetadot - old[N + joints]) / dt
        new[3 * N] = t
        self._swing_arms(context, t, new, x, v)
        ref.SetFromVector(new)

    def _swing_arms(self, context, t, new, x=None, v=None) -> None:
        """new <- the shoulders' references of the arm swing (none without one)."""
        if self.arm_swing is None:
            return
        if x is None:
            x, v = self.rs.split(self.state_port.Eval(context))
        t0, N = self.schedule.start_time, self.N
        blend, rate, _ = smoothstep(t / t0) if t0 > 0.0 else (1.0, 0.0, 0.0)
        blend_rate = rate / t0 if t0 > 0.0 else 0.0
        kin = self.robot.kinematics(x)
        for j, (s, s_dot) in self.arm_swing.references(x, v, kin).items():
            new[j] = self._theta_rest[j] + blend * s
            new[N + j] = blend * s_dot + blend_rate * s
            new[2 * N + j] = 0.0

    def _calc_torque(self, context, output):
        t = context.get_time()
        n = int(round(t / self._ticks.time_step))
        if self._clock is None:
            support = self._ticks.support(n)
        else:
            support = self._clock.support(self.plan_port.Eval(context), n)
        s = self.state_port.Eval(context)
        x, v = s[: self._nx], s[self._nx : self._nx + self._nv]
        W = self.wrench_port.Eval(context)
        ref = context.get_discrete_state(0).get_value()
        tau, saturated = self.wbc.servo_torque(x, v, support, W, ref, t, self.kp, self.kd,
                                               self.effort)  # fmt: skip
        if saturated:
            self.num_saturated += 1
        output.SetFromVector(tau)
