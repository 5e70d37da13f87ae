"""Whole-body force control: the lower layer's hybrid position/force control of the legs.

In support, a leg is force controlled: the posture QP's wrench reference W (Eqs 22-36) is
imposed on the floating-base equations of motion (Eq 7) together with "this sole does not
accelerate"; in swing (and for the arms), a leg is position controlled: its joints follow
the IK reference through a joint servo (acceleration PD). With N joints and the 6 base rows
of Eq 7, the unknown accelerations vdot are fixed by: base rows (6) + support-sole
accelerations (6 per support foot) + servo joint accelerations (the remaining joints): a
square system. The joint torques then follow from the joint rows of Eq 7:

    tau = [H vdot + C v + g - sum_s K_s W_s]_joints + D omega.

This is the paper's hybrid position/force control written as computed torque: the force
loop is closed through the model (the contact wrench that keeps a support sole still is
exactly W when W satisfies the contact constraints the QP enforced), instead of as an
admittance correction of a position reference; an optional proportional force feedback on
the measured sole wrench (the plant's "force sensor") adds -J_leg^T K_f (W - W_meas).

The per-tick work (the reduced system of the support phase, the sole Jacobians and bias
accelerations) is compiled (`biped_drake._jit.kernel`) over index arrays resolved once in
`__init__`.

Imports: numpy, biped_drake.model (robot, dynamics, legs), linalg, rotation, gait, _jit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_drake._jit import kernel
from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT
from biped_drake.linalg import lu_solve
from biped_drake.model import dynamics
from biped_drake.model.dynamics import GRAVITY, Kinematics
from biped_drake.model.legs import PIVOT_RTOL, Leg, path_joints, sole_jacobian_into
from biped_drake.model.robot import RobotModel
from biped_drake.rotation import cross

__all__ = ["WholeBodyForceControl", "point_bias_acceleration", "spatial_velocities_and_bias"]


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
        sole_jacobian_into(S, mask[li], p, Jf)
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
    if not lu_solve(A_u, r, PIVOT_RTOL):
        return False
    for j in range(unknown.shape[0]):
        vdot[unknown[j]] = r[j]
    _wbc_torque(H, b, uE, damping, v, vdot, tau)
    return True


@kernel
def servo_acceleration(ref, theta, thetadot, t, kp, kd, qdd):
    """qdd <- the joint servo acceleration [rad/s^2] from the held references at time t.

    ref = [theta_ref, thetadot_ref, thetaddot_ref, t_ref] extrapolated to t (second-order
    hold), then a PD: qdd = acc + kp (pos - theta) + kd (vel - thetadot).
    """
    N = theta.shape[0]
    dt = t - ref[3 * N]
    for i in range(N):
        acc = ref[2 * N + i]
        vel = ref[N + i] + acc * dt
        pos = ref[i] + (ref[N + i] + 0.5 * acc * dt) * dt
        qdd[i] = acc + kp * (pos - theta[i]) + kd * (vel - thetadot[i])


@kernel
def clip_effort(tau, effort):
    """Clip tau to +-effort in place; return True if any entry was clipped (or is nan)."""
    hit = False
    for i in range(tau.shape[0]):
        e = effort[i]
        if tau[i] > e:
            tau[i] = e
            hit = True
        elif tau[i] < -e:
            tau[i] = -e
            hit = True
        elif tau[i] != tau[i]:
            hit = True
    return hit


@kernel
def _servo_wbc(
    ref, t, kp, kd, effort, H, b, S, mask, R_WL, p_WL, x, v, W, sole_damping, links, w_off,
    centers, chains, chain_len, known, unknown, damping, J, A_u, r, uE, vdot, tau, qdd,
):  # fmt: skip
    """`servo_acceleration`, `_wbc_solve` and `clip_effort` in one call: 1 the torques
    were clipped, 0 not, -1 the reduced system is singular (nothing clipped)."""
    N = tau.shape[0]
    servo_acceleration(ref, x[12 : 12 + N], v[6:], t, kp, kd, qdd)
    if not _wbc_solve(
        H, b, S, mask, R_WL, p_WL, v, qdd, W, sole_damping, links, w_off, centers, chains,
        chain_len, known, unknown, damping, J, A_u, r, uE, vdot, tau,
    ):  # fmt: skip
        return -1
    return 1 if clip_effort(tau, effort) else 0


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

    def __init__(self, robot: RobotModel, legs: dict[int, Leg], gravity=(0.0, 0.0, -GRAVITY)):
        self.robot = robot
        self.legs = legs
        self.gravity = np.asarray(gravity, dtype=float)
        self.nv = robot.num_velocities
        self.N = robot.num_joints
        self._damping = np.ascontiguousarray(robot.damping, dtype=float)
        self._uE = np.empty(self.nv)
        self._vdot = np.empty(self.nv)  # servo_torque's work arrays
        self._qdd = np.empty(self.N)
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
        paths = [6 + path_joints(self.robot, leg.foot) for leg in legs]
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

    def servo_torque(
        self, x, v, support: int, W, ref, t: float, kp: float, kd: float, effort,
        sole_damping: float = 20.0,
    ) -> tuple[np.ndarray, bool]:  # fmt: skip
        """Return (tau (N,) [N m], clipped) for a support code and the wrench references W =
        [W_R; W_L] (12,), the servo joints following ref = [theta_ref, thetadot_ref,
        thetaddot_ref, t_ref] (3N + 1) at time t [s] (`servo_acceleration`, gains kp [1/s^2],
        kd [1/s]); tau clipped to +-effort (N,) [N m] (`clip_effort`). One compiled call (the
        hot path: shapes are the caller's)."""
        sup = self._codes[support]
        kin, H, b = self.robot.dynamics_terms(x, v, self.gravity)  # memoized; the plant's too
        tau = np.empty(self.N)
        qdd = self._qdd
        status = _servo_wbc(
            ref, t, kp, kd, effort, H, b, kin.S, kin.mask, kin.R_WL, kin.p_WL, x, v, W,
            float(sole_damping), sup.links, sup.w_off, sup.centers, sup.chains, sup.chain_len,
            sup.known, sup.unknown, self._damping, sup.J, sup.A_u, sup.r, self._uE,
            self._vdot, tau, qdd,
        )  # fmt: skip
        if status < 0:  # singular reduced system: LAPACK (`_solve`)
            tau = self._solve(x, v, sup, W, qdd, sole_damping)[0]
            return tau, bool(clip_effort(tau, effort))
        return tau, status == 1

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
