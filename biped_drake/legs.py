"""Leg kinematics and hybrid position/force control of the legs.

- `find_legs`: the chain of joints from the base to each foot.
- `solve_leg_ik`: Newton-method inverse kinematics of one leg for a desired sole pose, the
  base held where it is (the paper's "inverse kinematics by the Newton method"). Only the
  leg's chain is evaluated per iteration (`LegChain`: the base pose, then the leg's links).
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

The per-tick work (the reduced system of the support phase, the sole Jacobians and bias
accelerations) and the IK's Newton loop are numba kernels (`biped_drake._jit.kernel`) over
index arrays resolved once in `__init__` / `find_legs`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_drake import dynamics
from biped_drake._jit import kernel
from biped_drake.dynamics import Kinematics
from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT
from biped_drake.linalg import lu_solve
from biped_drake.robot import Foot, RobotModel
from biped_drake.rotation import cross, rotation_log_into

# A pivot below this fraction of the largest matrix entry counts as singular: the kernels then
# hand the step to LAPACK (np.linalg.lstsq / solve), which behaves as before on such systems.
_PIVOT_RTOL = 1e-13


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


def _path_joints(robot: RobotModel, foot: Foot) -> np.ndarray:
    """Return the revolute joints (indices into theta) from the base to a foot, base first."""
    q = robot.tree.q_index[_path_links(robot, foot)]
    return q[q < robot.num_joints].astype(int)


def leg_chain(robot: RobotModel, foot: Foot, joints: np.ndarray) -> LegChain:
    """Return the `LegChain` of the links from the base to foot; joints are the leg's angles."""
    tree = robot.tree
    links = _path_links(robot, foot)
    path = _path_joints(robot, foot)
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
        joints = _path_joints(robot, foot)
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
def _sole_jacobian(S, mask_row, p, J):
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
def _sole_bias(S, v, chain, p, out):
    """out (6,) <- Jdot v of the sole point p for vdot = 0: [alpha; a_p] (Eqs 52-56).

    chain: the leg's velocity columns base side first (the sole link's ancestors are the
    base's 6 columns and these). Link velocities V accumulate down the chain; each column
    k >= 3 adds (V_k x S_k) qd_k, V_k the velocity of the link it moves (the base for the
    base rotation, which gives the base's [0; v_B x omega_B]); the translation columns add 0.
    """
    V = np.zeros(6)
    for k in range(6):
        for i in range(6):
            V[i] += S[i, k] * v[k]
    A0 = np.zeros(6)
    for m in range(3 + chain.shape[0]):
        if m < 3:
            k = 3 + m
        else:
            k = chain[m - 3]
            for i in range(6):
                V[i] += S[i, k] * v[k]
        ax, ay, az = S[0, k] * v[k], S[1, k] * v[k], S[2, k] * v[k]
        bx, by, bz = S[3, k] * v[k], S[4, k] * v[k], S[5, k] * v[k]
        wx, wy, wz, ux, uy, uz = V[0], V[1], V[2], V[3], V[4], V[5]
        # [V x] s = [w x a; u x a + w x b] for V = [w; u], s = [a; b].
        A0[0] += wy * az - wz * ay
        A0[1] += wz * ax - wx * az
        A0[2] += wx * ay - wy * ax
        A0[3] += uy * az - uz * ay + wy * bz - wz * by
        A0[4] += uz * ax - ux * az + wz * bx - wx * bz
        A0[5] += ux * ay - uy * ax + wx * by - wy * bx
    # Classical acceleration of the point: a_o + alpha x p + w x (v_o + w x p).
    w0, w1, w2 = V[0], V[1], V[2]
    vp0 = V[3] + (w1 * p[2] - w2 * p[1])
    vp1 = V[4] + (w2 * p[0] - w0 * p[2])
    vp2 = V[5] + (w0 * p[1] - w1 * p[0])
    al0, al1, al2 = A0[0], A0[1], A0[2]
    out[0] = al0
    out[1] = al1
    out[2] = al2
    out[3] = A0[3] + (al1 * p[2] - al2 * p[1]) + (w1 * vp2 - w2 * vp1)
    out[4] = A0[4] + (al2 * p[0] - al0 * p[2]) + (w2 * vp0 - w0 * vp2)
    out[5] = A0[5] + (al0 * p[1] - al1 * p[0]) + (w0 * vp1 - w1 * vp0)


@kernel
def _wbc_system(
    H, b, S, mask, R_WL, p_WL, v, qdd, W, sole_damping, links, w_off, centers, chains,
    chain_len, known, unknown, J, A_u, r, uE, vdot,
):  # fmt: skip
    """Fill J (s,6,nv), uE, the reduced system A_u (nu,nu), r and vdot[known] (Eq 7 + soles)."""
    nv = v.shape[0]
    ns = links.shape[0]
    nu = unknown.shape[0]
    p = np.empty(3)
    bias = np.empty(6)
    for k in range(nv):
        uE[k] = 0.0
    for k in known:
        vdot[k] = qdd[k - 6]
    for i in range(6):  # base rows of Eq 7: H[:6] vdot = uE[:6] - b[:6]
        for j in range(nu):
            A_u[i, j] = H[i, unknown[j]]
    for f in range(ns):
        li = links[f]
        for a in range(3):
            p[a] = p_WL[li, a]
            for c in range(3):
                p[a] += R_WL[li, a, c] * centers[f, c]
        Jf = J[f]
        _sole_jacobian(S, mask[li], p, Jf)
        o = w_off[f]
        for k in range(nv):  # uE = K W = J_lin^T f + J_ang^T n, W = [f; n]
            uE[k] += (
                Jf[3, k] * W[o] + Jf[4, k] * W[o + 1] + Jf[5, k] * W[o + 2]
                + Jf[0, k] * W[o + 3] + Jf[1, k] * W[o + 4] + Jf[2, k] * W[o + 5]
            )  # fmt: skip
        _sole_bias(S, v, chains[f, : chain_len[f]], p, bias)
        # Sole rows: J vdot = -sole_damping J v - Jdot v (a damped "does not accelerate").
        for i in range(6):
            row = 6 + 6 * f + i
            Jv = 0.0
            for k in range(nv):
                Jv += Jf[i, k] * v[k]
            acc = -sole_damping * Jv - bias[i]
            for k in known:
                acc -= Jf[i, k] * vdot[k]
            r[row] = acc
            for j in range(nu):
                A_u[row, j] = Jf[i, unknown[j]]
    for i in range(6):
        acc = uE[i] - b[i]
        for k in known:
            acc -= H[i, k] * vdot[k]
        r[i] = acc


@kernel
def _wbc_torque(H, b, uE, damping, v, vdot, tau):
    """tau <- [H vdot + b - uE]_joints + D omega (joint rows of Eq 7, Eq 62)."""
    nv = v.shape[0]
    for i in range(tau.shape[0]):
        acc = 0.0
        for k in range(nv):
            acc += H[6 + i, k] * vdot[k]
        tau[i] = acc + b[6 + i] - uE[6 + i] + damping[i] * v[6 + i]


@kernel
def _wbc_solve(
    H, b, S, mask, R_WL, p_WL, v, qdd, W, sole_damping, links, w_off, centers, chains,
    chain_len, known, unknown, damping, J, A_u, r, uE, vdot, tau,
):  # fmt: skip
    """The whole tick of `WholeBodyForceControl`: system, solve, torque. False: singular."""
    _wbc_system(
        H, b, S, mask, R_WL, p_WL, v, qdd, W, sole_damping, links, w_off, centers, chains,
        chain_len, known, unknown, J, A_u, r, uE, vdot,
    )  # fmt: skip
    if A_u.shape[0] != A_u.shape[1]:
        return False
    if not lu_solve(A_u, r, _PIVOT_RTOL):
        return False
    for j in range(unknown.shape[0]):
        vdot[unknown[j]] = r[j]
    _wbc_torque(H, b, uE, damping, v, vdot, tau)
    return True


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
        if not lu_solve(Jw, step, _PIVOT_RTOL):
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
    _sole_jacobian(kin.S, kin.mask[foot.link], np.asarray(p_WS, dtype=float), J)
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
    if J.shape[0] != J.shape[1] or not lu_solve(J.copy(), thetadot, _PIVOT_RTOL):
        thetadot = np.linalg.solve(J, V)
    return theta, thetadot, it, err


def spatial_velocities_and_bias(kin: Kinematics, v: np.ndarray):
    """Return (V (L,6), A0 (L,6)): link spatial velocities and accelerations at vdot = 0."""
    return dynamics.motion_bias(kin, v)


def point_bias_acceleration(V: np.ndarray, A0: np.ndarray, p_W: np.ndarray) -> np.ndarray:
    """Return Jdot v (6,) = [angular acc; classical acc of the body point at p_W] for vdot = 0."""
    w, v_o = V[:3], V[3:]
    alpha, a_o = A0[:3], A0[3:]
    v_p = v_o + cross(w, p_W)
    return np.concatenate([alpha, a_o + cross(alpha, p_W) + cross(w, v_p)])


# --------------------------------------------------------------------------------------------
# whole-body force control
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Support:
    """Index arrays of one support set (resolved once)."""

    sides: tuple
    links: np.ndarray  # (s,) foot links
    w_off: np.ndarray  # (s,) offset of each foot's W in the wrench vector
    centers: np.ndarray  # (s,3) sole centers in the link frames
    chains: np.ndarray  # (s, n_max) leg velocity columns, base side first (padded)
    chain_len: np.ndarray  # (s,)
    known: np.ndarray  # velocity columns of the servo joints
    unknown: np.ndarray  # base columns, then the support legs' columns
    J: np.ndarray  # (s,6,nv) work: sole Jacobians
    A_u: np.ndarray  # (6+6s, nu) work
    r: np.ndarray  # (6+6s,) work


class WholeBodyForceControl:
    """Joint torques that impose support-sole wrenches and servo the other joints."""

    def __init__(self, robot: RobotModel, legs: dict[int, Leg], gravity=(0.0, 0.0, -9.81)):
        self.robot = robot
        self.legs = legs
        self.gravity = np.asarray(gravity, dtype=float)
        self.nv = robot.num_velocities
        self.N = robot.num_joints
        self._damping = np.ascontiguousarray(robot.damping, dtype=float)
        self._uE = np.empty(self.nv)
        self._supports = {}
        # Support sets by dict order (wrenches stacked in that order) and by support code
        # (wrench vector [W_R; W_L]).
        for sides in ((), (RIGHT,), (LEFT,), (RIGHT, LEFT), (LEFT, RIGHT)):
            self._supports[sides] = self._support(sides, [6 * i for i in range(len(sides))])
        self._codes = {
            DOUBLE: self._support((RIGHT, LEFT), [0, 6]),
            RIGHT: self._supports[(RIGHT,)],
            LEFT: self._support((LEFT,), [6]),
            NONE: self._supports[()],
        }

    def _support(self, sides, w_off) -> _Support:
        legs = [self.legs[s] for s in sides]
        servo = np.ones(self.N, dtype=bool)
        for leg in legs:
            servo[leg.joints] = False
        # Unknowns: base and support-leg accelerations; the servo joints' are given. The
        # servo columns do not move a support sole (other branches of the tree), so only the
        # base rows (Eq 7, first 6) see them.
        unknown = np.concatenate([np.arange(6), 6 + np.nonzero(~servo)[0]]).astype(np.int64)
        # The bias acceleration of a sole runs over all the joints up to its link.
        paths = [6 + _path_joints(self.robot, leg.foot) for leg in legs]
        n_max = max([len(c) for c in paths], default=0)
        chains = np.zeros((len(legs), n_max), dtype=np.int64)
        for f, cols in enumerate(paths):
            chains[f, : len(cols)] = cols
        rows = 6 + 6 * len(legs)
        return _Support(
            sides=tuple(sides),
            links=np.array([leg.foot.link for leg in legs], dtype=np.int64),
            w_off=np.array(w_off, dtype=np.int64),
            centers=np.array([leg.foot.center_L for leg in legs], dtype=float).reshape(-1, 3),
            chains=chains,
            chain_len=np.array([len(c) for c in paths], dtype=np.int64),
            known=(6 + np.nonzero(servo)[0]).astype(np.int64),
            unknown=unknown,
            J=np.zeros((len(legs), 6, self.nv)),
            A_u=np.zeros((rows, len(unknown))),
            r=np.zeros(rows),
        )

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
        sides = tuple(support)
        sup = self._supports.get(sides)
        if sup is None:
            unknown_sides = [s for s in sides if s not in self.legs]
            if unknown_sides:
                raise KeyError(unknown_sides[0])
            sup = self._supports[sides] = self._support(sides, [6 * i for i in range(len(sides))])
        W = np.empty(6 * len(sides))
        for i, side in enumerate(sides):
            W[6 * i : 6 * i + 6] = support[side]
        tau, vdot = self._solve(x, v, sup, W, qdd_servo, sole_damping)
        if wrench_feedback:
            for side, dW in wrench_feedback.items():
                if side in support:
                    J = sup.J[sides.index(side)]
                    tau -= J[3:, 6:].T @ dW[:3] + J[:3, 6:].T @ dW[3:]
        return tau, vdot

    def torque_phase(
        self,
        x: np.ndarray,
        v: np.ndarray,
        support: int,
        W: np.ndarray,
        qdd_servo: np.ndarray,
        sole_damping: float = 20.0,
    ) -> np.ndarray:
        """Return tau (N,) [N m] for a support code (DOUBLE, RIGHT, LEFT, NONE) and the
        wrench references W = [W_R; W_L] (12,) [f; n] (as `torque` with that support)."""
        return self._solve(x, v, self._codes[support], W, qdd_servo, sole_damping)[0]

    def _solve(self, x, v, sup: _Support, W, qdd, sole_damping):
        # The kernels do not check bounds: check the shapes here.
        v = np.asarray(v, dtype=float)
        qdd = np.asarray(qdd, dtype=float)
        W = np.asarray(W, dtype=float)
        if v.shape != (self.nv,):
            raise ValueError(f"v must have shape ({self.nv},), got {v.shape}")
        if qdd.shape != (self.N,):
            raise ValueError(f"qdd_servo must have shape ({self.N},), got {qdd.shape}")
        if W.ndim != 1 or W.shape[0] < (sup.w_off.max(initial=-6) + 6):
            raise ValueError(f"the wrench references must be 6 per support foot, got {W.shape}")
        robot = self.robot
        kin, H, b = robot.dynamics_terms(x, v, self.gravity)  # memoized; shared with the plant
        uE = self._uE
        vdot = np.empty(self.nv)
        tau = np.empty(self.N)
        args = (H, b, kin.S, kin.mask, kin.R_WL, kin.p_WL, v, qdd, W, float(sole_damping),
                sup.links, sup.w_off, sup.centers, sup.chains, sup.chain_len, sup.known,
                sup.unknown)  # fmt: skip
        if not _wbc_solve(*args, self._damping, sup.J, sup.A_u, sup.r, uE, vdot, tau):
            # Singular or non-square reduced system: LAPACK, as np.linalg.solve / lstsq did.
            _wbc_system(*args, sup.J, sup.A_u, sup.r, uE, vdot)
            A_u, r = sup.A_u, sup.r
            if A_u.shape[0] == A_u.shape[1]:
                vdot[sup.unknown] = np.linalg.solve(A_u, r)
            else:
                vdot[sup.unknown] = np.linalg.lstsq(A_u, r, rcond=None)[0]
            _wbc_torque(H, b, uE, self._damping, v, vdot, tau)
        return tau, vdot
