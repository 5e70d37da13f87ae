"""The controller's LeafSystems: thin shells over pendulum, posture and legs.

Timing (all on the plant's tick grid, h = time_step; tick n is time n h):
- The upper layer (footstep planner, posture QP, swing IK) runs in periodic discrete updates.
  An update at tick n reads the plant state x_n and computes what is in force from tick n+1
  on (Drake applies same-time updates together, and the plant's update at tick n reads the
  pre-update values). So the upper layer acts on a one-tick-old measurement; the phase it
  plans for (support, swing phase, reference time) is that of tick n+1, so nothing lags.
- The lower layer (hybrid position/force control, `legs.WholeBodyForceControl`) is the
  controller's torque output: computed from the plant state of the same tick, no delay.
  The plant's outputs depend on its state only, so this feedthrough makes no algebraic loop.
"""

from __future__ import annotations

import logging

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from biped_drake import dynamics, pendulum
from biped_drake.gait import DOUBLE, LEFT, RIGHT, GaitSchedule, quintic
from biped_drake.legs import Leg, WholeBodyForceControl, foot_jacobian, solve_leg_ik
from biped_drake.posture import FootWrenchQP, PostureGains, posture_feedback
from biped_drake.robot import RobotModel

_log = logging.getLogger(__name__)

# Layout of the planner's "plan" vector.
PLAN_STEP, PLAN_STANCE = 0, 1
PLAN_P_STANCE = slice(2, 5)  # stance sole center at the step's touchdown [m], W
PLAN_P_SWING0 = slice(5, 8)  # swing sole center at the step's touchdown [m], W
PLAN_P_LAND = slice(8, 11)  # landing point of the swing foot (Eq 39) [m], W
PLAN_COM0 = slice(11, 17)  # COM position and velocity at the touchdown [m, m/s], W
PLAN_X3 = slice(17, 23)  # DIPM state [p_c, pdot_c, p_g] (x rows, then y) at the touchdown
PLAN_U = slice(23, 25)  # the landing command given at the touchdown (x, y) [m]
PLAN_W_HAT = slice(25, 31)  # estimated constant step disturbance of Eq 38 (x, then y)
PLAN_SIZE = 31


def other(side: int) -> int:
    """Return the other foot."""
    return LEFT if side == RIGHT else RIGHT


class RobotState:
    """Shared helpers to read the plant state [x; v] into paper quantities."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self.nx = robot.num_positions
        self.nv = robot.num_velocities

    def split(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (x, v) from the plant state vector."""
        return s[: self.nx], s[self.nx : self.nx + self.nv]


class WalkingReference:
    """COM references: the commanded gait (p^cmd) and the posture target within each step."""

    def __init__(self, gait: pendulum.PeriodicGait, schedule: GaitSchedule, p_WCm0, z_c: float):
        self.gait = gait
        self.schedule = schedule
        self.z_c = float(z_c)
        self.p0 = np.asarray(p_WCm0, dtype=float)[:2].copy()
        self.t0 = schedule.start_time
        # The initial movement joins the gait orbit in the middle of step -1 (the COM then
        # swings over the first stance foot's predecessor as in steady walking), so that
        # the COM starts from rest without a large counter-movement.
        self.t_join = max(self.t0 - 0.5 * schedule.step_period, 0.5 * self.t0)
        p, v, a = gait.reference(self.t_join)
        self.x1, self.v1, self.a1 = (np.asarray(z, dtype=float).reshape(2) for z in (p, v, a))

    def initial(self, t: float):
        """Return (p, v, a) (2,) of the initial COM movement (quintic) at t < t_join."""
        return quintic(self.p0, 0.0, 0.0, self.x1, self.v1, self.a1, self.t_join, t)

    def command(self, t: float):
        """Return the commanded COM (p, v, a) (3,) each at t: quintic, then the gait orbit."""
        if t < self.t_join:
            p, v, a = self.initial(t)
        else:
            p, v, a = (np.asarray(z, dtype=float).reshape(2) for z in self.gait.reference(t))
        return np.r_[p, self.z_c], np.r_[v, 0.0], np.r_[a, 0.0]

    def posture_target(self, t: float, plan: np.ndarray):
        """Return the posture controller's COM target (p, v, a) (3,) each at t [s].

        Before walking: the commanded initial movement and orbit. Walking: the LIPM about the
        stance foot from the COM state at the step's touchdown (the COM "behaves like an
        inverted pendulum with the posture controller"; the DIPM planner steers it to p^cmd).
        """
        k = int(plan[PLAN_STEP])
        if k < 0 or t < self.t0:
            return self.command(t)
        else:
            tau = t - self.schedule.step_start_tick(k) * self.schedule.time_step
            com0 = plan[PLAN_COM0]
            p, v, a = pendulum.lipm_state(
                com0[:2], com0[3:5], plan[PLAN_P_STANCE][:2], self.gait.omega, tau
            )
        return np.r_[p, self.z_c], np.r_[v, 0.0], np.r_[a, 0.0]


class FootstepPlanner(LeafSystem):
    """Once per step, the DIPM landing point of the next swing foot (Eq 39)."""

    def __init__(
        self,
        robot: RobotModel,
        legs: dict[int, Leg],
        schedule: GaitSchedule,
        planner: pendulum.FootPlacementPlanner,
        initial_plan: np.ndarray,
        ground_height: float = 0.0,
        disturbance_gain: float = 0.0,
    ):
        super().__init__()
        if not 0.0 <= disturbance_gain < 1.0:
            raise ValueError(f"disturbance_gain must be in [0, 1), got {disturbance_gain}")
        self.disturbance_gain = float(disturbance_gain)
        self.robot, self.legs, self.schedule, self.planner = robot, legs, schedule, planner
        self.rs = RobotState(robot)
        self.ground_height = float(ground_height)
        self.state_port = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        self._plan = self.DeclareDiscreteState(BasicVector(np.asarray(initial_plan, float)))
        self.DeclarePeriodicDiscreteUpdateEvent(schedule.time_step, 0.0, self._update)
        self.DeclareStateOutputPort("plan", self._plan)
        self.num_decisions = 0

    def _update(self, context, discrete_state):
        n = self.schedule.tick(context.get_time())
        ph = self.schedule.phase(n + 1)
        if not ph.step_start:
            return
        h = self.schedule.time_step
        x, v = self.rs.split(self.state_port.Eval(context))
        kin = self.robot.kinematics(x)
        p_c = dynamics.center_of_mass(self.robot.tree, kin)
        v_c = dynamics.com_jacobian(self.robot.tree, kin) @ v
        # Predict the touchdown tick with the pendulum of the ending step (its pivot is the
        # previous stance foot; before step 0, the foot the initial movement swings over).
        old = context.get_discrete_state(0).get_value()
        pivot = old[PLAN_P_STANCE] if ph.step > 0 else old[PLAN_P_SWING0]
        a_c = np.zeros(3)
        a_c[:2] = self.planner.omega**2 * (p_c[:2] - pivot[:2])
        p_c = p_c + h * v_c + 0.5 * h * h * a_c
        v_c = v_c + h * a_c
        stance = ph.stance
        p_st = self.robot.foot_pose(kin, self.legs[stance].foot)[1].copy()
        p_sw = self.robot.foot_pose(kin, self.legs[other(stance)].foot)[1].copy()
        p_st[2] = p_sw[2] = self.ground_height
        # Disturbance estimate (extension, gain 0 = the paper's DIPM): the residual of Eq 38's
        # one-step prediction from the previous touchdown, low-pass filtered; sagittal plane
        # only (the lateral residual alternates with the support side).
        w_hat = old[PLAN_W_HAT].reshape(2, 3).copy()
        if ph.step > 0 and self.disturbance_gain > 0.0:
            x3_prev = old[PLAN_X3].reshape(2, 3)
            pred = self.planner.predict(x3_prev[:, 0], x3_prev[:, 1], x3_prev[:, 2], old[PLAN_U])
            x3_now = np.stack([p_c[:2], v_c[:2], p_st[:2]], axis=-1)
            w_hat[0] += self.disturbance_gain * ((x3_now - pred)[0] - w_hat[0])
        offset = self.planner.compensation(w_hat)
        land = self.planner.next_landing(ph.step, p_c[:2], v_c[:2], p_st[:2], offset)
        plan = np.zeros(PLAN_SIZE)
        plan[PLAN_X3] = np.stack([p_c[:2], v_c[:2], p_st[:2]], axis=-1).ravel()
        plan[PLAN_U] = land
        plan[PLAN_W_HAT] = w_hat.ravel()
        plan[PLAN_STEP], plan[PLAN_STANCE] = ph.step, stance
        plan[PLAN_P_STANCE], plan[PLAN_P_SWING0] = p_st, p_sw
        plan[PLAN_P_LAND] = [land[0], land[1], self.ground_height]
        plan[PLAN_COM0] = np.r_[p_c, v_c]
        discrete_state.get_mutable_vector(0).SetFromVector(plan)
        self.num_decisions += 1


class PostureController(LeafSystem):
    """COM/attitude feedback (Eq 16) distributed to the feet by the QP (Eqs 22-36)."""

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
        gravity=(0.0, 0.0, -9.81),
    ):
        super().__init__()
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
        self.control_ticks = int(control_ticks)
        self.state_port = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        self.plan_port = self.DeclareVectorInputPort("plan", PLAN_SIZE)
        w0 = np.zeros(12)
        w0[2] = w0[8] = 0.5 * self.mass * -self.gravity[2]
        self._wrench = self.DeclareDiscreteState(BasicVector(w0))
        self._target = self.DeclareDiscreteState(BasicVector(np.zeros(9)))
        self.DeclarePeriodicDiscreteUpdateEvent(
            schedule.time_step * self.control_ticks, 0.0, self._update
        )
        self.DeclareStateOutputPort("foot_wrench_ref", self._wrench)
        self.DeclareStateOutputPort("com_target", self._target)
        self._eye = np.eye(3)

    def _update(self, context, discrete_state):
        n = self.schedule.tick(context.get_time())
        ph = self.schedule.phase(n + 1)
        t1 = (n + 1) * self.schedule.time_step
        x, v = self.rs.split(self.state_port.Eval(context))
        plan = self.plan_port.Eval(context)
        robot = self.robot
        kin = robot.kinematics(x)
        p_c = dynamics.center_of_mass(robot.tree, kin)
        v_c = dynamics.com_jacobian(robot.tree, kin) @ v
        p_ref, v_ref, a_ref = self.ref.posture_target(t1, plan)
        u_star = posture_feedback(
            p_c, v_c, x[3:12].reshape(3, 3), v[3:6],
            p_WCm_ref=p_ref, R_WB_ref=self._eye, gains=self.gains, mass=self.mass,
            inertia=self.inertia, v_WCm_ref=v_ref, a_WCm_ref=a_ref, g_W=self.gravity,
        )  # fmt: skip
        R_R, p_R = robot.foot_pose(kin, self.legs[RIGHT].foot)
        R_L, p_L = robot.foot_pose(kin, self.legs[LEFT].foot)
        sup_R = ph.support in (DOUBLE, RIGHT)
        sup_L = ph.support in (DOUBLE, LEFT)
        f_A = self.qp.solve(u_star, p_R - p_c, p_L - p_c, sup_R, sup_L, R_R, R_L)
        discrete_state.get_mutable_vector(0).SetFromVector(f_A)
        discrete_state.get_mutable_vector(1).SetFromVector(np.r_[p_ref, v_ref, a_ref])


class LegController(LeafSystem):
    """Hybrid position/force control of the legs; joint servo of the upper body."""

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
        gravity=(0.0, 0.0, -9.81),
    ):
        super().__init__()
        self.robot, self.legs, self.schedule = robot, legs, schedule
        self.rs = RobotState(robot)
        self.N = robot.num_joints
        self.swing_height = float(swing_height)
        self.kp, self.kd = float(kp_joint), float(kd_joint)
        self.control_ticks = int(control_ticks)
        self.wbc = WholeBodyForceControl(robot, legs, gravity)
        self.effort = np.where(np.isfinite(robot.joint_effort), robot.joint_effort, np.inf)
        self.state_port = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        self.plan_port = self.DeclareVectorInputPort("plan", PLAN_SIZE)
        self.wrench_port = self.DeclareVectorInputPort("foot_wrench_ref", 12)
        theta_rest = np.asarray(theta_rest, float)
        # Joint references [theta_ref, thetadot_ref, thetaddot_ref, t_ref] of the servo joints,
        # consistent with the measured state at t_ref; the torque output extrapolates them to
        # its own time (second-order hold), so the base motion during the hold is compensated.
        self._ref = self.DeclareDiscreteState(
            BasicVector(np.r_[theta_rest, np.zeros(2 * self.N), 0.0])
        )
        self.DeclarePeriodicDiscreteUpdateEvent(
            schedule.time_step * self.control_ticks, 0.0, self._update
        )
        self.DeclareStateOutputPort("joint_ref", self._ref)
        self.DeclareVectorOutputPort(
            "joint_torque", self.N, self._calc_torque,
            prerequisites_of_calc={self.all_input_ports_ticket(), self.all_state_ticket(),
                                   self.time_ticket()},
        )  # fmt: skip
        self.num_saturated = 0
        self.max_ik_error = 0.0

    def _update(self, context, discrete_state):
        """Swing-foot reference (Eqs 43-44) -> Newton IK -> joint references."""
        n = self.schedule.tick(context.get_time())
        ph = self.schedule.phase(n + 1)
        ref = discrete_state.get_mutable_vector(0)
        if ph.swing_phase < 0:
            old = ref.get_value()
            if np.any(old[self.N : 3 * self.N] != 0.0):
                ref.SetFromVector(np.r_[old[: self.N], np.zeros(2 * self.N), 0.0])
            return
        x, v = self.rs.split(self.state_port.Eval(context))
        plan = self.plan_port.Eval(context)
        swing = self.legs[other(int(plan[PLAN_STANCE]))]
        m = ph.swing_phase
        p0, p1 = plan[PLAN_P_SWING0], plan[PLAN_P_LAND]
        p_ref = pendulum.swing_position(p0, p1, self.swing_height, m)
        v_ref = pendulum.swing_velocity(p0, p1, self.swing_height, m, self.schedule.swing_duration)
        old = ref.get_value()
        theta_ref = old[: self.N].copy()
        # Warm start: the previous reference extrapolated to now (Newton then needs ~1 step).
        dt = context.get_time() - old[3 * self.N]
        guess = theta_ref + old[self.N : 2 * self.N] * dt
        x_guess = x.copy()
        x_guess[12 + swing.joints] = guess[swing.joints]
        x_ik, _, err = solve_leg_ik(
            self.robot, x_guess, swing, np.eye(3), p_ref, tol=1e-7, max_iter=8
        )
        self.max_ik_error = max(self.max_ik_error, err)
        theta_ref[swing.joints] = x_ik[12 + swing.joints]
        kin = self.robot.kinematics(x_ik)
        J = foot_jacobian(self.robot, kin, swing.foot)
        V_ref = np.r_[0.0, 0.0, 0.0, v_ref]
        thetadot_ref = np.zeros(self.N)
        thetadot_ref[swing.joints] = np.linalg.solve(J[:, swing.cols], V_ref - J[:, :6] @ v[:6])
        # Feedforward acceleration: backward difference of the velocity reference (zero on
        # the first swing tick).
        period = self.schedule.time_step * self.control_ticks
        thetaddot_ref = np.zeros(self.N)
        if m > 0.0:
            thetaddot_ref[swing.joints] = (
                thetadot_ref[swing.joints] - old[self.N : 2 * self.N][swing.joints]
            ) / period
        ref.SetFromVector(np.r_[theta_ref, thetadot_ref, thetaddot_ref, context.get_time()])

    def _calc_torque(self, context, output):
        n = self.schedule.tick(context.get_time())
        ph = self.schedule.phase(n)
        x, v = self.rs.split(self.state_port.Eval(context))
        W = self.wrench_port.Eval(context)
        ref = context.get_discrete_state(0).get_value()
        theta, thetadot = x[12:], v[6:]
        N = self.N
        dt = context.get_time() - ref[3 * N]
        acc = ref[2 * N : 3 * N]
        vel = ref[N : 2 * N] + acc * dt
        pos = ref[:N] + (ref[N : 2 * N] + 0.5 * acc * dt) * dt
        qdd = acc + self.kp * (pos - theta) + self.kd * (vel - thetadot)
        if ph.support == DOUBLE:
            support = {RIGHT: W[:6], LEFT: W[6:]}
        else:
            support = {ph.support: W[:6] if ph.support == RIGHT else W[6:]}
        tau, _ = self.wbc.torque(x, v, support, qdd)
        clipped = np.clip(tau, -self.effort, self.effort)
        if np.any(clipped != tau):
            self.num_saturated += 1
        output.SetFromVector(clipped)
