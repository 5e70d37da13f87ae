"""Leg kinematics: the legs' joint chains, Newton leg inverse kinematics, the standing pose.

- `find_legs`: the chain of joints from the base to each foot (`Leg`, `LegChain`).
- `solve_leg_ik`, `solve_leg_ik_velocity`: Newton-method inverse kinematics of one leg for a
  desired sole pose, the base held where it is (the paper's "inverse kinematics by the
  Newton method"). Only the leg's chain is evaluated per iteration (the base pose, then the
  leg's links); compiled (`biped_drake._jit.kernel`) over arrays resolved in `find_legs`.
- `foot_jacobian`, `leg_pose_jacobian`, `sole_jacobian_into`: sole Jacobians [angular;
  linear] in W.
- `standing_pose`: flat soles at given points, upright body, COM over a point, knees bent
  (the bend set on each leg's pitch joints, found from the chain's joint axes).

Imports: numpy, biped_drake.model (robot, dynamics), linalg, rotation, _jit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_drake._jit import kernel
from biped_drake.gait import LEFT, RIGHT
from biped_drake.linalg import lu_solve
from biped_drake.model.dynamics import Kinematics
from biped_drake.model.robot import Foot, RobotModel
from biped_drake.rotation import cross, rotation_log_into

# A pivot below this fraction of the largest matrix entry counts as singular: the kernels then
# hand the step to LAPACK (np.linalg.lstsq / solve), which behaves as before on such systems.
PIVOT_RTOL = 1e-13


@dataclass(frozen=True)
class LegChain:
    """The links from the base (exclusive) to a foot (inclusive), base side first.

    Link e has X_PC(theta) = X_PF Rot(axis_F, theta) X_MC (the tree's convention); joint[e]
    is the position of its angle in the leg's joint list, -1 for a weld.
    """

    R_PF: np.ndarray  # (n,3,3)
    p_PF: np.ndarray  # (n,3) [m]
    axis_F: np.ndarray  # (n,3) unit joint axis in F
    R_MC: np.ndarray  # (n,3,3)
    p_MC: np.ndarray  # (n,3) [m]
    joint: np.ndarray  # (n,) int
    R_LS: np.ndarray  # (3,3) sole frame in the foot link frame
    center_L: np.ndarray  # (3,) [m] sole center in the foot link frame


@dataclass(frozen=True)
class Leg:
    """A leg: the revolute joints from the base to a foot, base side first."""

    side: int  # RIGHT or LEFT
    foot: Foot
    joints: np.ndarray  # indices into theta
    cols: np.ndarray  # velocity columns 6 + joints
    chain: LegChain | None = field(default=None, repr=False, compare=False)


def _path_links(robot: RobotModel, foot: Foot) -> np.ndarray:
    """Return the links from the base (exclusive) to the foot's link, base side first."""
    links = []
    link = foot.link
    while link > 0:
        links.append(link)
        link = robot.tree.parent[link]
    return np.array(links[::-1], dtype=int)


def path_joints(robot: RobotModel, foot: Foot) -> np.ndarray:
    """Return the revolute joints (indices into theta) from the base to a foot, base first."""
    q = robot.tree.q_index[_path_links(robot, foot)]
    return q[q < robot.num_joints].astype(int)


def leg_chain(robot: RobotModel, foot: Foot, joints: np.ndarray) -> LegChain:
    """Return the `LegChain` of the links from the base to foot; joints are the leg's angles."""
    tree = robot.tree
    links = _path_links(robot, foot)
    path = path_joints(robot, foot)
    if sorted(path.tolist()) != sorted(np.asarray(joints, dtype=int).tolist()):
        raise ValueError(
            f"joints {list(joints)} are not the revolute joints {path.tolist()} up to {foot.name}"
        )
    where = {int(q): k for k, q in enumerate(joints)}
    joint = np.array([where.get(int(tree.q_index[i]), -1) for i in links], dtype=np.int64)
    return LegChain(
        R_PF=np.ascontiguousarray(tree.R_PF[links]),
        p_PF=np.ascontiguousarray(tree.p_PF[links]),
        axis_F=np.ascontiguousarray(tree.axis_F[links]),
        R_MC=np.ascontiguousarray(tree.R_MC[links]),
        p_MC=np.ascontiguousarray(tree.p_MC[links]),
        joint=joint,
        R_LS=np.ascontiguousarray(foot.R_LS, dtype=float),
        center_L=np.ascontiguousarray(foot.center_L, dtype=float),
    )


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
        joints = path_joints(robot, foot)
        legs[side] = Leg(side, foot, joints, joints + 6, leg_chain(robot, foot, joints))
    if set(legs) != {RIGHT, LEFT}:
        raise ValueError("could not tell the right foot from the left one")
    return legs


def _chain_of(robot: RobotModel, leg: Leg) -> LegChain:
    return leg.chain if leg.chain is not None else leg_chain(robot, leg.foot, leg.joints)


# --------------------------------------------------------------------------------------------
# kernels
# --------------------------------------------------------------------------------------------


@kernel
def sole_jacobian_into(S, mask_row, p, J):  # pragma: no cover - compiled
    """J (6, nv) <- [angular velocity; velocity of the point p] of the link with mask_row."""
    for k in range(S.shape[1]):
        if mask_row[k] != 0.0:
            wx, wy, wz = S[0, k], S[1, k], S[2, k]
            J[0, k] = wx
            J[1, k] = wy
            J[2, k] = wz
            # v_p = v_Wo + omega x p  ->  J_lin = J_link_lin - p x J_ang.
            J[3, k] = S[3, k] - (p[1] * wz - p[2] * wy)
            J[4, k] = S[4, k] - (p[2] * wx - p[0] * wz)
            J[5, k] = S[5, k] - (p[0] * wy - p[1] * wx)
        else:
            for i in range(6):
                J[i, k] = 0.0


@kernel
def _chain_pose(A_B, p_B, theta, R_PF, p_PF, axis_F, R_MC, p_MC, joint, R_LS, center_L, R_WS,
                p_WS, J):  # fmt: skip
    """R_WS, p_WS <- the sole pose in W; J (6, nj) <- its Jacobian in the leg's angles.

    Link poses down the chain: R_WC = R_WP R_PF Rot(axis, theta) R_MC, p_WC = p_WF + R_WM p_MC
    (Eqs 49-50); joint j's column is [z_j; z_j x (p_WS - p_Fj)], z_j its axis in W.
    """
    R = A_B.copy()
    p = p_B.copy()
    RF = np.empty((3, 3))
    RM = np.empty((3, 3))
    Rot = np.empty((3, 3))
    n = joint.shape[0]
    nj = theta.shape[0]
    z = np.empty((nj, 3))
    o = np.empty((nj, 3))
    pF = np.empty(3)
    for e in range(n):
        for i in range(3):
            pF[i] = p[i] + R[i, 0] * p_PF[e, 0] + R[i, 1] * p_PF[e, 1] + R[i, 2] * p_PF[e, 2]
            for j in range(3):
                RF[i, j] = (
                    R[i, 0] * R_PF[e, 0, j] + R[i, 1] * R_PF[e, 1, j] + R[i, 2] * R_PF[e, 2, j]
                )
        q = joint[e]
        if q >= 0:
            ax, ay, az = axis_F[e, 0], axis_F[e, 1], axis_F[e, 2]
            c, s = np.cos(theta[q]), np.sin(theta[q])
            t = 1.0 - c
            # Rot = c I + s [a x] + (1 - c) a a^T (Rodrigues, Eq 49).
            Rot[0, 0] = c + t * ax * ax
            Rot[0, 1] = t * ax * ay - s * az
            Rot[0, 2] = t * ax * az + s * ay
            Rot[1, 0] = t * ay * ax + s * az
            Rot[1, 1] = c + t * ay * ay
            Rot[1, 2] = t * ay * az - s * ax
            Rot[2, 0] = t * az * ax - s * ay
            Rot[2, 1] = t * az * ay + s * ax
            Rot[2, 2] = c + t * az * az
            for i in range(3):
                z[q, i] = RF[i, 0] * ax + RF[i, 1] * ay + RF[i, 2] * az
                o[q, i] = pF[i]
                for j in range(3):
                    RM[i, j] = RF[i, 0] * Rot[0, j] + RF[i, 1] * Rot[1, j] + RF[i, 2] * Rot[2, j]
        else:
            RM[:, :] = RF
        for i in range(3):
            p[i] = pF[i] + RM[i, 0] * p_MC[e, 0] + RM[i, 1] * p_MC[e, 1] + RM[i, 2] * p_MC[e, 2]
            for j in range(3):
                R[i, j] = (
                    RM[i, 0] * R_MC[e, 0, j] + RM[i, 1] * R_MC[e, 1, j] + RM[i, 2] * R_MC[e, 2, j]
                )
    for i in range(3):
        p_WS[i] = p[i] + R[i, 0] * center_L[0] + R[i, 1] * center_L[1] + R[i, 2] * center_L[2]
        for j in range(3):
            R_WS[i, j] = R[i, 0] * R_LS[0, j] + R[i, 1] * R_LS[1, j] + R[i, 2] * R_LS[2, j]
    for q in range(nj):
        dx, dy, dz = p_WS[0] - o[q, 0], p_WS[1] - o[q, 1], p_WS[2] - o[q, 2]
        zx, zy, zz = z[q, 0], z[q, 1], z[q, 2]
        J[0, q], J[1, q], J[2, q] = zx, zy, zz
        J[3, q] = zy * dz - zz * dy
        J[4, q] = zz * dx - zx * dz
        J[5, q] = zx * dy - zy * dx


@kernel
def _pose_error(R_des, p_des, R_WS, p_WS, e):
    """e (6,) <- [log(R_des R_WS^T); p_des - p_WS]; return max |e| (nan if e has a nan)."""
    Rerr = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            Rerr[i, j] = (
                R_des[i, 0] * R_WS[j, 0] + R_des[i, 1] * R_WS[j, 1] + R_des[i, 2] * R_WS[j, 2]
            )
    rotation_log_into(Rerr, e[:3])
    for i in range(3):
        e[3 + i] = p_des[i] - p_WS[i]
    err = 0.0
    for i in range(6):
        a = abs(e[i])
        if a != a:
            return np.nan
        if a > err:
            err = a
    return err


@kernel
def _leg_newton(A_B, p_B, theta, R_PF, p_PF, axis_F, R_MC, p_MC, joint, R_LS, center_L, R_des,
                p_des, tol, max_iter, R_WS, p_WS, J, e):  # fmt: skip
    """Newton IK of a 6-joint leg on theta (in place); return (iterations, error, done).

    On return R_WS, p_WS, J and e belong to the final theta. done is False when a step needs
    the least-squares fallback (a numerically singular or non-square J) at that iteration.
    """
    nj = theta.shape[0]
    Jw = np.empty((6, 6))
    step = np.empty(6)
    err = np.inf
    for it in range(max_iter + 1):
        _chain_pose(A_B, p_B, theta, R_PF, p_PF, axis_F, R_MC, p_MC, joint, R_LS, center_L,
                    R_WS, p_WS, J)  # fmt: skip
        err = _pose_error(R_des, p_des, R_WS, p_WS, e)
        if err < tol or it == max_iter:
            return it, err, True
        if nj != 6:
            return it, err, False
        Jw[:, :] = J
        step[:] = e
        if not lu_solve(Jw, step, PIVOT_RTOL):
            return it, err, False
        # Limit the Newton step for robustness far from the solution.
        big = 0.0
        for i in range(6):
            big = max(big, abs(step[i]))
        scale = min(1.0, 0.5 / max(big, 1e-300))
        for i in range(6):
            theta[i] += scale * step[i]
    return max_iter, err, True


# --------------------------------------------------------------------------------------------
# leg kinematics
# --------------------------------------------------------------------------------------------


def foot_jacobian(robot: RobotModel, kin: Kinematics, foot: Foot) -> np.ndarray:
    """Return J (6, 6+N): [angular velocity; velocity of the sole center] of a foot, in W."""
    _, p_WS = robot.foot_pose(kin, foot)
    J = np.empty((6, robot.num_velocities))
    # Column k of the link: S_k where joint k moves the link (Eq 54), else 0.
    sole_jacobian_into(kin.S, kin.mask[foot.link], np.asarray(p_WS, dtype=float), J)
    return J


def leg_pose_jacobian(
    robot: RobotModel, x: np.ndarray, leg: Leg
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (R_WS (3,3), p_WS (3,) [m], J (6, n_leg)): the sole pose in W at x and its
    Jacobian [angular; linear velocity] in the leg's joint rates, from the leg's chain only."""
    c = _chain_of(robot, leg)
    x = np.asarray(x, dtype=float)
    R_WS, p_WS, J = np.empty((3, 3)), np.empty(3), np.empty((6, len(leg.joints)))
    _chain_pose(
        np.ascontiguousarray(x[3:12]).reshape(3, 3), x[0:3].copy(), x[12 + leg.joints],
        c.R_PF, c.p_PF, c.axis_F, c.R_MC, c.p_MC, c.joint, c.R_LS, c.center_L, R_WS, p_WS, J,
    )  # fmt: skip
    return R_WS, p_WS, J


def _newton_theta(
    x: np.ndarray,
    leg: Leg,
    c: LegChain,
    theta: np.ndarray,
    R_WS_des: np.ndarray,
    p_WS_des: np.ndarray,
    tol: float,
    max_iter: int,
):
    """Newton IK on the leg angles theta (in place); return (it, err, R_WS, p_WS, J)."""
    if int(max_iter) < 0:
        raise ValueError(f"max_iter must be >= 0, got {max_iter}")
    A_B = np.ascontiguousarray(x[3:12], dtype=float).reshape(3, 3)
    p_B = np.array(x[0:3], dtype=float)
    R_des = np.ascontiguousarray(R_WS_des, dtype=float)
    p_des = np.ascontiguousarray(p_WS_des, dtype=float)
    R_WS, p_WS, J, e = np.empty((3, 3)), np.empty(3), np.empty((6, theta.shape[0])), np.empty(6)
    args = (c.R_PF, c.p_PF, c.axis_F, c.R_MC, c.p_MC, c.joint, c.R_LS, c.center_L)
    it, err, done = _leg_newton(
        A_B, p_B, theta, *args, R_des, p_des, float(tol), int(max_iter), R_WS, p_WS, J, e
    )
    while not done:
        # One least-squares step (singular or non-square J), then back to the kernel's loop.
        step = np.linalg.lstsq(J, e, rcond=None)[0]
        scale = min(1.0, 0.5 / max(np.abs(step).max(), 1e-300))
        theta += scale * step
        it += 1
        it_more, err, done = _leg_newton(
            A_B, p_B, theta, *args, R_des, p_des, float(tol), int(max_iter - it), R_WS, p_WS, J, e
        )
        it += it_more
    return int(it), float(err), R_WS, p_WS, J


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
    theta = x[12 + leg.joints]
    it, err, _, _, _ = _newton_theta(
        x, leg, _chain_of(robot, leg), theta, R_WS_des, p_WS_des, tol, max_iter
    )
    x[12 + leg.joints] = theta
    return x, it, err


def solve_leg_ik_velocity(
    robot: RobotModel,
    x: np.ndarray,
    v: np.ndarray,
    leg: Leg,
    theta_guess: np.ndarray,
    R_WS_des: np.ndarray,
    p_WS_des: np.ndarray,
    V_WS_des: np.ndarray,
    tol: float = 1e-10,
    max_iter: int = 30,
) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Return (theta_leg, thetadot_leg [rad/s], iterations, error): the leg's IK from
    theta_guess (the rest of x held) and the joint rates giving the sole the spatial velocity
    V_WS_des = [omega; v] (6,) in W with the measured base velocity v[:6]."""
    v = np.asarray(v, dtype=float)
    theta = np.array(theta_guess, dtype=float)
    if theta.shape != leg.joints.shape:
        raise ValueError(f"theta_guess must have shape {leg.joints.shape}, got {theta.shape}")
    it, err, _, p_WS, J = _newton_theta(
        x, leg, _chain_of(robot, leg), theta, R_WS_des, p_WS_des, tol, max_iter
    )
    # Base columns of the sole Jacobian: [omega_B; v_B + omega_B x (p_WS - p_B)].
    w_B = v[3:6]
    V = np.array(V_WS_des, dtype=float)
    V[:3] -= w_B
    V[3:] -= v[0:3] + cross(w_B, p_WS - x[0:3])
    thetadot = V.copy()
    if J.shape[0] != J.shape[1] or not lu_solve(J.copy(), thetadot, PIVOT_RTOL):
        thetadot = np.linalg.solve(J, V)
    return theta, thetadot, it, err


KNEE_BEND = 1.1  # [rad] knee angle of the standing pose (bent: no singular support leg)


def pitch_joints(robot: RobotModel, leg: Leg) -> tuple[np.ndarray, np.ndarray]:
    """Return (joints, signs): the leg's joints whose axis is lateral (the world y axis) at the
    neutral pose, base side first (hip, knee, ankle pitch), and the sign of each axis along +y."""
    kin = robot.kinematics(robot.neutral_configuration())
    axes = kin.S[:3, 6 + leg.joints]  # joint axes in W (the angular rows of the motion columns)
    lateral = np.abs(axes[1]) > 1.0 - 1e-9
    return leg.joints[lateral], np.sign(axes[1, lateral])


def standing_pose(
    robot: RobotModel, legs: dict[int, Leg], p_right, p_left, com_xy=(0.0, 0.0), iters: int = 4
) -> np.ndarray:
    """Return x: flat soles at p_right/p_left [m] (W), upright body, COM over com_xy [m], knees
    bent by KNEE_BEND (hip and ankle pitch -KNEE_BEND / 2 each: the shank and thigh meet the
    sole and the body square). Raises ValueError if a leg has not 3 pitch joints or the leg
    IK does not converge."""
    theta = np.zeros(robot.num_joints)
    for leg in legs.values():
        joints, signs = pitch_joints(robot, leg)
        if joints.size != 3:
            names = [robot.joint_names[j] for j in joints]
            raise ValueError(
                f"standing pose: the leg to {leg.foot.name!r} needs 3 pitch joints (hip, knee, "
                f"ankle: axes along y), found {names}"
            )
        theta[joints] = signs * np.array([-KNEE_BEND / 2, KNEE_BEND, -KNEE_BEND / 2])
    x = robot.neutral_configuration(theta=theta)
    kin = robot.kinematics(x)
    sole_z = min(robot.foot_pose(kin, leg.foot)[1][2] for leg in legs.values())
    x[2] -= sole_z
    targets = {RIGHT: np.asarray(p_right, float), LEFT: np.asarray(p_left, float)}
    for _ in range(iters):
        for side, leg in legs.items():
            x, _, err = solve_leg_ik(
                robot, x, leg, np.eye(3), targets[side], tol=1e-12, max_iter=100
            )
            if err > 1e-9:
                raise ValueError(f"standing pose: leg IK did not converge (error {err:.2e})")
        com = robot.com(x)
        x[0:2] += np.asarray(com_xy, float) - com[:2]
    for side, leg in legs.items():
        x, _, err = solve_leg_ik(robot, x, leg, np.eye(3), targets[side], tol=1e-12, max_iter=100)
        if err > 1e-9:
            raise ValueError(f"standing pose: leg IK did not converge (error {err:.2e})")
    return x
