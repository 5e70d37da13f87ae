"""Leg kinematics and hybrid position/force control of the legs (numpy only).

- `find_legs`: the chain of joints from the base to each foot.
- `solve_leg_ik`: Newton-method inverse kinematics of one leg for a desired sole pose, the
  base held where it is (the paper's "inverse kinematics by the Newton method").
- `WholeBodyForceControl`: the lower layer. In support, a leg is force controlled: the QP's
  wrench reference W (Eqs 22-36) is imposed on the floating-base equations of motion (Eq 7)
  together with "this sole does not accelerate"; in swing (and for the arms), a leg is
  position controlled: its joints follow the IK reference through a joint servo
  (acceleration PD). With N joints and the 6 base rows of Eq 7, the unknown accelerations
  vdot are fixed by: base rows (6) + support-sole accelerations (6 per support foot) + servo
  joint accelerations (the remaining joints): a square system. The joint torques then follow
  from the joint rows of Eq 7:

      tau = [H vdot + C v + g - sum_s K_s W_s]_joints + D omega.

  This is the paper's hybrid position/force control written as computed torque: the force
  loop is closed through the model (the contact wrench that keeps a support sole still is
  exactly W when W satisfies the contact constraints the QP enforced), instead of as an
  admittance correction of a position reference; an optional proportional force feedback on
  the measured sole wrench (the plant's "force sensor") adds -J_leg^T K_f (W - W_meas).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_drake import dynamics
from biped_drake.dynamics import Kinematics
from biped_drake.gait import LEFT, RIGHT
from biped_drake.robot import Foot, RobotModel


@dataclass(frozen=True)
class Leg:
    """A leg: the revolute joints from the base to a foot, base side first."""

    side: int  # RIGHT or LEFT
    foot: Foot
    joints: np.ndarray  # indices into theta
    cols: np.ndarray  # velocity columns 6 + joints


def find_legs(robot: RobotModel) -> dict[int, Leg]:
    """Return {RIGHT: Leg, LEFT: Leg}: feet named r_*/l_*, else by side (y < 0 is right)."""
    if len(robot.feet) != 2:
        raise ValueError(f"a biped needs exactly two feet (collision boxes), got {len(robot.feet)}")
    kin = robot.kinematics(robot.neutral_configuration())
    legs = {}
    for foot in robot.feet:
        if foot.name.startswith(("r_", "right")):
            side = RIGHT
        elif foot.name.startswith(("l_", "left")):
            side = LEFT
        else:
            side = RIGHT if robot.foot_pose(kin, foot)[1][1] < 0 else LEFT
        joints = []
        link = foot.link
        while link > 0:
            q = robot.tree.q_index[link]
            if q < robot.num_joints:
                joints.append(q)
            link = robot.tree.parent[link]
        joints = np.array(joints[::-1], dtype=int)
        legs[side] = Leg(side, foot, joints, joints + 6)
    if set(legs) != {RIGHT, LEFT}:
        raise ValueError("could not tell the right foot from the left one")
    return legs


def foot_jacobian(robot: RobotModel, kin: Kinematics, foot: Foot) -> np.ndarray:
    """Return J (6, 6+N): [angular velocity; velocity of the sole center] of a foot, in W."""
    _, p_WS = robot.foot_pose(kin, foot)
    J_link = kin.link_jacobians[foot.link]  # world-origin spatial Jacobian of the link
    J = np.empty((6, robot.num_velocities))
    J[:3] = J_link[:3]
    # v_p = v_Wo + omega x p  ->  J_lin = J_link_lin - [p x] J_ang.
    J[3:] = J_link[3:] - _skew3(p_WS) @ J_link[:3]
    return J


def _skew3(p: np.ndarray) -> np.ndarray:
    x, y, z = p
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Return the rotation vector w (3,) [rad] with exp([w x]) = R."""
    c = np.clip(0.5 * (np.trace(R) - 1.0), -1.0, 1.0)
    angle = np.arccos(c)
    axis2 = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-6:
        return 0.5 * axis2  # sin(angle) ~ angle
    if np.pi - angle < 1e-6:
        # Near pi: axis from the symmetric part.
        M = 0.5 * (R + np.eye(3))
        k = int(np.argmax(np.diag(M)))
        axis = M[:, k] / np.sqrt(max(M[k, k], 1e-300))
        return angle * axis / np.linalg.norm(axis)
    return angle / (2.0 * np.sin(angle)) * axis2


def solve_leg_ik(
    robot: RobotModel,
    x: np.ndarray,
    leg: Leg,
    R_WS_des: np.ndarray,
    p_WS_des: np.ndarray,
    tol: float = 1e-10,
    max_iter: int = 30,
) -> tuple[np.ndarray, int, float]:
    """Return (x with the leg's joints solved, iterations, final error [m, rad]) (Newton)."""
    x = np.array(x, dtype=float)
    err = np.inf
    for it in range(max_iter + 1):
        kin = robot.kinematics(x)
        R_WS, p_WS = robot.foot_pose(kin, leg.foot)
        e = np.concatenate([rotation_log(R_WS_des @ R_WS.T), p_WS_des - p_WS])
        err = float(np.abs(e).max())
        if err < tol or it == max_iter:
            return x, it, err
        J = foot_jacobian(robot, kin, leg.foot)[:, leg.cols]
        step = np.linalg.lstsq(J, e, rcond=None)[0]
        # Limit the Newton step for robustness far from the solution.
        scale = min(1.0, 0.5 / max(np.abs(step).max(), 1e-300))
        x[12 + leg.joints] += scale * step
    return x, max_iter, err


def spatial_velocities_and_bias(kin: Kinematics, v: np.ndarray):
    """Return (V (L,6), A0 (L,6)): link spatial velocities and accelerations at vdot = 0."""
    return dynamics.motion_bias(kin, v)


def point_bias_acceleration(V: np.ndarray, A0: np.ndarray, p_W: np.ndarray) -> np.ndarray:
    """Return Jdot v (6,) = [angular acc; classical acc of the body point at p_W] for vdot = 0."""
    w, v_o = V[:3], V[3:]
    alpha, a_o = A0[:3], A0[3:]
    v_p = v_o + _cross3(w, p_W)
    return np.concatenate([alpha, a_o + _cross3(alpha, p_W) + _cross3(w, v_p)])


class WholeBodyForceControl:
    """Joint torques that impose support-sole wrenches and servo the other joints."""

    def __init__(self, robot: RobotModel, legs: dict[int, Leg], gravity=(0.0, 0.0, -9.81)):
        self.robot = robot
        self.legs = legs
        self.gravity = np.asarray(gravity, dtype=float)
        self.nv = robot.num_velocities
        self.N = robot.num_joints

    def torque(
        self,
        x: np.ndarray,
        v: np.ndarray,
        support: dict[int, np.ndarray],
        qdd_servo: np.ndarray,
        sole_damping: float = 20.0,
        wrench_feedback: dict[int, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return (tau (N,) [N m], vdot (6+N,)) for support {side: W (6,) [f; n], world}.

        qdd_servo (N,) holds the desired accelerations [rad/s^2] of the joints that are not in
        a support leg (ignored for the support legs' joints).
        """
        robot = self.robot
        kin = robot.kinematics(x)
        H = robot.mass_matrix(x, kin)
        b = robot.bias(x, v, kin, self.gravity)
        V, A0 = dynamics.motion_bias(kin, v)
        nv = self.nv
        uE = np.zeros(nv)  # generalized force of the wrench references, K W
        servo = np.ones(self.N, dtype=bool)
        J_support, J_rows, rhs = {}, [], []
        for side, W in support.items():
            leg = self.legs[side]
            J = foot_jacobian(robot, kin, leg.foot)
            J_support[side] = J
            uE += J[:3].T @ W[3:] + J[3:].T @ W[:3]  # W = [f; n], J = [angular; linear]
            _, p_WS = robot.foot_pose(kin, leg.foot)
            bias = point_bias_acceleration(V[leg.foot.link], A0[leg.foot.link], p_WS)
            J_rows.append(J)
            rhs.append(-sole_damping * (J @ v) - bias)
            servo[leg.joints] = False
        # Unknowns: base and support-leg accelerations; the servo joints' are given. The
        # servo columns do not move a support sole (other branches of the tree), so only the
        # base rows (Eq 7, first 6) see them.
        known = 6 + np.nonzero(servo)[0]
        unknown = np.concatenate([np.arange(6), 6 + np.nonzero(~servo)[0]])
        vdot = np.empty(nv)
        vdot[known] = qdd_servo[known - 6]
        A = np.vstack([H[:6]] + J_rows)
        r = np.concatenate([uE[:6] - b[:6]] + rhs) - A[:, known] @ vdot[known]
        A_u = A[:, unknown]
        if A_u.shape[0] == A_u.shape[1]:
            vdot[unknown] = np.linalg.solve(A_u, r)
        else:
            vdot[unknown] = np.linalg.lstsq(A_u, r, rcond=None)[0]
        tau = (H[6:] @ vdot + b[6:] - uE[6:]) + robot.damping * v[6:]
        if wrench_feedback:
            for side, dW in wrench_feedback.items():
                if side in J_support:
                    J = J_support[side]
                    tau -= J[3:, 6:].T @ dW[:3] + J[:3, 6:].T @ dW[3:]
        return tau, vdot
