"""Posture controller of Fujimoto & Kawamura (1998): COM/attitude feedback and foot-wrench QP.

Two layers, both evaluated once per control period:

- ``posture_feedback`` (Eq 16) turns the COM and body-attitude errors into the ideal external
  wrench u_E* = [force on the COM; moment about the COM], both in world.
- ``FootWrenchQP`` (Eqs 17-36) distributes u_E* to the two feet under the contact limits
  (repulsive normal force, linearized friction cone, yaw friction, ZMP inside the sole).

Conventions: f_A = [f_R, n_R, f_L, n_L] (Eq 13), world frame, n_* the moment about the foot
center (the center of the sole). r_R, r_L are the foot centers relative to the COM, world.
The contact limits are written in each foot's frame F (R_WF maps F vectors to world), so a
yawed or tilted foot is handled; with R_WF = I they are exactly the paper's Eq 29.

Speed: both run once per control period of the walk, so their arithmetic is compiled
(``biped_drake._jit.kernel``): ``posture_feedback`` is one kernel call after cheap input
checks, and ``FootWrenchQP.solve`` first tries an exact active-set solve that is accepted only
when it certifies the QP's optimality conditions, else the MathematicalProgram and Clarabel
(see the class docstring for what was measured).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from biped_drake._jit import kernel
from biped_drake.model.dynamics import GRAVITY

__all__ = [
    "FOOT_HALF_LENGTH",
    "FOOT_HALF_WIDTH",
    "GRAVITY_W",
    "FootWrenchInfo",
    "FootWrenchQP",
    "PostureGains",
    "foot_constraint_matrix",
    "gravity_bias",
    "nominal_inertia_matrix",
    "posture_feedback",
    "rotation_log",
    "wrench_about_com",
    "wrench_map",
    "zmp_from_foot_wrenches",
]

_logger = logging.getLogger(__name__)

FOOT_HALF_LENGTH = 0.1  # [m], d_x: half of the 0.2 m sole length (Eq 21)
FOOT_HALF_WIDTH = 0.05  # [m], d_y: half of the 0.1 m sole width (Eq 20)
GRAVITY_W = (0.0, 0.0, -GRAVITY)  # [m/s^2], gravity in world

_EYE3 = np.eye(3)
_EYE3.setflags(write=False)
_ROTATION_TOL = 1e-6  # max |R^T R - I| accepted as a rotation matrix (float32-ish inputs)
_ZERO3 = (0.0, 0.0, 0.0)  # the default reference velocities/accelerations (one shared object)
_ZERO3_ARRAY = np.zeros(3)
_GRAVITY_ARRAY = np.array(GRAVITY_W)
for _a in (_ZERO3_ARRAY, _GRAVITY_ARRAY):
    _a.setflags(write=False)


# ----------------------------------------------------------------------------------------------
# Input checking
# ----------------------------------------------------------------------------------------------


def _vector(name: str, value, n: int) -> np.ndarray:
    """Return value as a finite float (n,) array or raise ValueError naming the argument."""
    a = np.asarray(value, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a}")
    return a


def _rotation(name: str, value) -> np.ndarray:
    """Return value as a (3, 3) rotation matrix or raise ValueError naming the argument."""
    R = np.asarray(value, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {R.shape}")
    if not np.isfinite(R).all():
        raise ValueError(f"{name} must be finite")
    E = R.T @ R
    E.flat[::4] -= 1.0
    if np.abs(E).max() > _ROTATION_TOL or _cross(R[:, 0], R[:, 1]) @ R[:, 2] < 0.0:
        raise ValueError(f"{name} must be a rotation matrix (orthonormal, det +1)")
    return R


def _scalar(name: str, value, *, low: float, strict: bool, allow_inf: bool = False) -> float:
    """Return value as a float > low (strict) or >= low, else raise ValueError naming it."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if math.isnan(x) or (math.isinf(x) and not (allow_inf and x > 0)):
        raise ValueError(f"{name} must be finite, got {x}")
    if (strict and not x > low) or (not strict and not x >= low):
        raise ValueError(f"{name} must be {'>' if strict else '>='} {low}, got {x}")
    return x


def _flag(name: str, value) -> bool:
    """Return a support flag as bool; accept bool, numpy bool or the integers 0/1."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise TypeError(f"{name} must be a bool, got {value!r}")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return a x b for 3-vectors (np.cross is ~10x slower on single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _fast_array(value, shape: tuple) -> np.ndarray | None:
    """Return value itself if it is a C-contiguous float64 array of the shape (the common case,
    no copy), the shared constant for the default tuples, else None (caller validates).
    """
    if type(value) is np.ndarray:
        if value.dtype == np.float64 and value.shape == shape and value.flags.c_contiguous:
            return value
    elif value is _ZERO3:
        return _ZERO3_ARRAY
    elif value is GRAVITY_W:
        return _GRAVITY_ARRAY
    return None


@kernel
def _all_finite(a) -> bool:
    """Return True if every entry of the array a is finite."""
    for x in a.flat:
        if not math.isfinite(x):
            return False
    return True


@kernel
def _is_rotation(R) -> bool:
    """Return True if R (3, 3) is finite, orthonormal to _ROTATION_TOL and has det +1 (the
    criteria of ``_rotation``).
    """
    if not _all_finite(R):
        return False
    for i in range(3):
        for j in range(3):
            e = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            if i == j:
                e -= 1.0
            if abs(e) > _ROTATION_TOL:
                return False
    c0 = R[1, 0] * R[2, 1] - R[2, 0] * R[1, 1]  # (R[:, 0] x R[:, 1]) . R[:, 2]
    c1 = R[2, 0] * R[0, 1] - R[0, 0] * R[2, 1]
    c2 = R[0, 0] * R[1, 1] - R[1, 0] * R[0, 1]
    return c0 * R[0, 2] + c1 * R[1, 2] + c2 * R[2, 2] >= 0.0


def _status(result) -> str:
    """Return the solver's own status string (e.g. Clarabel's "Solved"), else the Drake one."""
    try:
        return str(result.get_solver_details().status)
    except (RuntimeError, AttributeError):  # no details (solver did not run) or no .status
        return result.get_solution_result().name


def _skew(a: np.ndarray) -> np.ndarray:
    """Return [a x], the (3, 3) cross-product matrix of a."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


# ----------------------------------------------------------------------------------------------
# Eq 16: state feedback for the ideal external wrench
# ----------------------------------------------------------------------------------------------


def rotation_log(R) -> np.ndarray:
    """Return the rotation vector theta * axis (3,) [rad] of a rotation matrix (log map, SO(3))."""
    R = _rotation("R", R)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin * axis
    s = float(np.linalg.norm(w))
    c = 0.5 * (np.trace(R) - 1.0)
    theta = math.atan2(s, min(max(c, -1.0), 1.0))
    if c > 0.0:  # theta < pi/2: theta / sin(theta) is well conditioned
        return w * (theta / s) if s > 1e-300 else w
    # theta >= pi/2: axis from the symmetric part, R_sym = c I + (1 - c) a a^T, sign from w.
    S = 0.5 * (R + R.T) - c * np.eye(3)
    k = int(np.argmax(np.diag(S)))
    a = S[:, k] / math.sqrt(S[k, k] * (1.0 - c))
    a /= np.linalg.norm(a)
    if a @ w < 0.0:
        a = -a
    return theta * a


@dataclass(frozen=True)
class PostureGains:
    """Diagonal gains of Eq 16: COM position/velocity and body attitude/angular velocity.

    kp_* [1/s^2] and kd_* [1/s] are 3-vectors (world x, y, z), all >= 0.
    """

    kp_com: np.ndarray
    kd_com: np.ndarray
    kp_rot: np.ndarray
    kd_rot: np.ndarray

    def __post_init__(self):
        for name in ("kp_com", "kd_com", "kp_rot", "kd_rot"):
            k = _vector(name, getattr(self, name), 3)
            if np.any(k < 0.0):
                raise ValueError(f"{name} must be >= 0, got {k}")
            k.setflags(write=False)
            object.__setattr__(self, name, k)

    @classmethod
    def from_natural_frequency(cls, omega_com, omega_rot, zeta: float = 1.0) -> PostureGains:
        """Return gains kp = omega^2, kd = 2 zeta omega per axis (omega [rad/s], 3 or scalar)."""
        zeta = _scalar("zeta", zeta, low=0.0, strict=False)
        omegas = []
        for name, value in (("omega_com", omega_com), ("omega_rot", omega_rot)):
            a = np.asarray(value, dtype=float)
            om = _vector(name, np.full(3, a) if a.ndim == 0 else a, 3)
            if np.any(om < 0.0):
                raise ValueError(f"{name} must be >= 0, got {om}")
            omegas.append(om)
        wc, wr = omegas
        return cls(wc**2, 2.0 * zeta * wc, wr**2, 2.0 * zeta * wr)


def nominal_inertia_matrix(mass: float, inertia) -> np.ndarray:
    """Return H_n = diag(M, M, M, Ixx, Iyy, Izz) (6, 6) [kg, kg m^2], the nominal inertia."""
    mass = _scalar("mass", mass, low=0.0, strict=True)
    inertia = _vector("inertia", inertia, 3)
    if np.any(inertia <= 0.0):
        raise ValueError(f"inertia must be > 0, got {inertia}")
    return np.diag(np.r_[mass, mass, mass, inertia])


def gravity_bias(mass: float, g_W=GRAVITY_W) -> np.ndarray:
    """Return b_n = [-M g_W; 0] (6,) [N, N m]: the support wrench that cancels gravity."""
    mass = _scalar("mass", mass, low=0.0, strict=True)
    g_W = _vector("g_W", g_W, 3)
    return np.r_[-mass * g_W, np.zeros(3)]


@kernel
def _rotation_log_kernel(R, out) -> None:
    """Write the rotation vector theta * axis (3,) [rad] of the rotation R into out (the
    arithmetic of ``rotation_log``, without its input check).
    """
    w0 = 0.5 * (R[2, 1] - R[1, 2])  # sin(theta) * axis
    w1 = 0.5 * (R[0, 2] - R[2, 0])
    w2 = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, min(max(c, -1.0), 1.0))
    if c > 0.0:  # theta < pi/2: theta / sin(theta) is well conditioned
        k = theta / s if s > 1e-300 else 1.0
        out[0], out[1], out[2] = w0 * k, w1 * k, w2 * k
        return
    # theta >= pi/2: axis from the symmetric part, R_sym = c I + (1 - c) a a^T, sign from w.
    k = 0
    for i in range(1, 3):
        if R[i, i] > R[k, k]:  # argmax of diag(S), S = R_sym - c I (same order as R's diagonal)
            k = i
    d = math.sqrt((R[k, k] - c) * (1.0 - c))
    for i in range(3):
        out[i] = (0.5 * (R[i, k] + R[k, i]) - (c if i == k else 0.0)) / d
    n = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    sign = 1.0 if out[0] * w0 + out[1] * w1 + out[2] * w2 >= 0.0 else -1.0
    for i in range(3):
        out[i] = sign * theta * (out[i] / n)


@kernel
def _posture_kernel(
    p, v, R, w, p_ref, v_ref, a_ref, R_ref, w_ref, alpha_ref,
    kp_com, kd_com, kp_rot, kd_rot, mass, inertia, g_W, check, out,
) -> bool:  # fmt: skip
    """Write u_E* of Eq 16 into out (6,) (see ``posture_feedback``); return False, without
    writing, if check is set and an input is invalid (the caller then reports which).
    """
    if check:
        if not (mass > 0.0 and math.isfinite(mass)):
            return False
        finite = _all_finite(p) and _all_finite(v) and _all_finite(w) and _all_finite(p_ref)
        finite = finite and _all_finite(v_ref) and _all_finite(a_ref) and _all_finite(w_ref)
        if not (finite and _all_finite(alpha_ref) and _all_finite(g_W)):
            return False
        if not _all_finite(inertia):
            return False
        for i in range(3):
            if not inertia[i] > 0.0:
                return False
        if not (_is_rotation(R) and _is_rotation(R_ref)):
            return False
    E = np.empty((3, 3))  # R_ref R^T
    for i in range(3):
        for j in range(3):
            E[i, j] = R_ref[i, 0] * R[j, 0] + R_ref[i, 1] * R[j, 1] + R_ref[i, 2] * R[j, 2]
    e_R = np.empty(3)  # [rad], world frame
    _rotation_log_kernel(E, e_R)
    for i in range(3):  # Eq 16 with H_n = diag(M, M, M, inertia), b_n = [-M g_W; 0]
        acc = kp_com[i] * (p_ref[i] - p[i]) + kd_com[i] * (v_ref[i] - v[i]) + a_ref[i]
        out[i] = mass * acc + -mass * g_W[i]
        alpha = kp_rot[i] * e_R[i] + kd_rot[i] * (w_ref[i] - w[i]) + alpha_ref[i]
        out[3 + i] = inertia[i] * alpha
    return True


def posture_feedback(
    p_WCm,
    v_WCm,
    R_WB,
    w_WB,
    *,
    p_WCm_ref,
    R_WB_ref,
    gains: PostureGains,
    mass: float,
    inertia,
    v_WCm_ref=_ZERO3,
    a_WCm_ref=_ZERO3,
    w_WB_ref=_ZERO3,
    alpha_WB_ref=_ZERO3,
    g_W=GRAVITY_W,
) -> np.ndarray:
    """Return u_E* (6,) = [force on the COM (world) [N]; moment about the COM (world) [N m]].

    Eq 16: u_E* = H_n [K_p (x_ref - x) + K_d (xdot_ref - xdot) + xddot_ref] + b_n with
    H_n = diag(M, M, M, inertia) and b_n = [-M g_W; 0]. The translational rows use the COM
    p_WCm, v_WCm, a_WCm_ref [m, m/s, m/s^2]. The rotational rows use the body attitude error
    as the world-frame rotation vector e_R = log(R_WB_ref R_WB^T) (so R_WB_ref = exp(e_R) R_WB)
    and the angular-velocity error w_WB_ref - w_WB [rad/s]; alpha_WB_ref [rad/s^2] is the
    reference angular acceleration. The nominal inertia is taken diagonal in world (paper).

    One compiled kernel (``_posture_kernel``) does the checks and the arithmetic when the
    inputs are already float64 arrays; otherwise, or when it finds an invalid input, the
    inputs are validated here one by one (ValueError naming the argument).
    """
    if not isinstance(gains, PostureGains):
        raise TypeError(f"gains must be a PostureGains, got {type(gains).__name__}")
    vectors = (p_WCm, v_WCm, w_WB, p_WCm_ref, v_WCm_ref, a_WCm_ref, w_WB_ref, alpha_WB_ref)
    args = [_fast_array(x, (3,)) for x in vectors]
    args += [_fast_array(R_WB, (3, 3)), _fast_array(R_WB_ref, (3, 3))]
    args += [_fast_array(inertia, (3,)), _fast_array(g_W, (3,))]
    out = np.empty(6)
    if isinstance(mass, float) and not any(a is None for a in args):
        p, v, w, p_ref, v_ref, a_ref, w_ref, alpha_ref, R, R_ref, inertia_a, g_a = args
        if _posture_kernel(
            p, v, R, w, p_ref, v_ref, a_ref, R_ref, w_ref, alpha_ref, gains.kp_com,
            gains.kd_com, gains.kp_rot, gains.kd_rot, float(mass), inertia_a, g_a, True, out,
        ):  # fmt: skip
            return out
    # Slow path: validate every input in the order of the signature (raises), then compute.
    nominal_inertia_matrix(mass, inertia)
    gravity_bias(mass, g_W)
    p = np.ascontiguousarray(_vector("p_WCm", p_WCm, 3))
    v = np.ascontiguousarray(_vector("v_WCm", v_WCm, 3))
    w = np.ascontiguousarray(_vector("w_WB", w_WB, 3))
    R = np.ascontiguousarray(_rotation("R_WB", R_WB))
    p_ref = np.ascontiguousarray(_vector("p_WCm_ref", p_WCm_ref, 3))
    v_ref = np.ascontiguousarray(_vector("v_WCm_ref", v_WCm_ref, 3))
    a_ref = np.ascontiguousarray(_vector("a_WCm_ref", a_WCm_ref, 3))
    R_ref = np.ascontiguousarray(_rotation("R_WB_ref", R_WB_ref))
    w_ref = np.ascontiguousarray(_vector("w_WB_ref", w_WB_ref, 3))
    alpha_ref = np.ascontiguousarray(_vector("alpha_WB_ref", alpha_WB_ref, 3))
    inertia_a = np.ascontiguousarray(_vector("inertia", inertia, 3))
    g_a = np.ascontiguousarray(_vector("g_W", g_W, 3))
    _posture_kernel(
        p, v, R, w, p_ref, v_ref, a_ref, R_ref, w_ref, alpha_ref, gains.kp_com, gains.kd_com,
        gains.kp_rot, gains.kd_rot, float(mass), inertia_a, g_a, False, out,
    )  # fmt: skip
    return out


# ----------------------------------------------------------------------------------------------
# Eqs 14, 17-21, 29: wrench map and contact limits
# ----------------------------------------------------------------------------------------------


def wrench_map(r_R, r_L) -> np.ndarray:
    """Return K~ (6, 12) of Eq 14, mapping f_A (world) to [force; moment about the COM] (world)."""
    r_R = _vector("r_R", r_R, 3)
    r_L = _vector("r_L", r_L, 3)
    K = np.zeros((6, 12))
    _fill_wrench_map(K, r_R, r_L)
    return K


def _fill_wrench_map(K: np.ndarray, r_R: np.ndarray, r_L: np.ndarray) -> None:
    """Write K~ (Eq 14) into the preallocated (6, 12) array K."""
    K[:3, 0:3] = _EYE3
    K[:3, 6:9] = _EYE3
    K[3:, 0:3] = _skew(r_R)
    K[3:, 3:6] = _EYE3
    K[3:, 6:9] = _skew(r_L)
    K[3:, 9:12] = _EYE3


def wrench_about_com(f_A, r_R, r_L) -> np.ndarray:
    """Return K~ f_A (6,) = [f_R + f_L; n_R + r_R x f_R + n_L + r_L x f_L] [N, N m], world."""
    f_A = _vector("f_A", f_A, 12)
    r_R = _vector("r_R", r_R, 3)
    r_L = _vector("r_L", r_L, 3)
    f_R, n_R, f_L, n_L = f_A[0:3], f_A[3:6], f_A[6:9], f_A[9:12]
    return np.r_[f_R + f_L, n_R + _cross(r_R, f_R) + n_L + _cross(r_L, f_L)]


def foot_constraint_matrix(mu, mu_yaw, d_x, d_y, R_WF=None) -> np.ndarray:
    """Return A' (12, 6) of Eq 29 acting on one foot's [f; n] in world: A' diag(R_WF^T, R_WF^T).

    Rows (foot frame): +-f_x <= mu f_z, +-f_y <= mu f_z (Eq 18 as a pyramid), f_z <= z and
    -f_z <= 0 (Eq 17; rows 5/6), +-n_x <= d_y f_z, +-n_y <= d_x f_z (Eqs 20-21, ZMP),
    +-n_z <= mu' f_z (Eq 19). The matching right side is b' = [0, 0, 0, 0, z, 0, ..., 0].
    """
    mu = _scalar("mu", mu, low=0.0, strict=False)
    mu_yaw = _scalar("mu_yaw", mu_yaw, low=0.0, strict=False)
    d_x = _scalar("d_x", d_x, low=0.0, strict=True)
    d_y = _scalar("d_y", d_y, low=0.0, strict=True)
    A_foot = _paper_foot_matrix(mu, mu_yaw, d_x, d_y)
    if R_WF is None:
        return A_foot
    R_FW = _rotation("R_WF", R_WF).T
    return np.hstack([A_foot[:, :3] @ R_FW, A_foot[:, 3:] @ R_FW])


def _paper_foot_matrix(mu: float, mu_yaw: float, d_x: float, d_y: float) -> np.ndarray:
    """Return A' of Eq 29 (12, 6) for a foot whose frame is the world frame."""
    A = np.zeros((12, 6))
    A[0:2, 0] = (1.0, -1.0)  # |f_x| <= mu f_z      (Eq 18, linearized)
    A[2:4, 1] = (1.0, -1.0)  # |f_y| <= mu f_z
    A[0:4, 2] = -mu
    A[4:6, 2] = (1.0, -1.0)  # 0 <= f_z <= z        (Eqs 17, 33-34)
    A[6:8, 3] = (1.0, -1.0)  # |n_x| <= d_y f_z     (Eq 20)
    A[6:8, 2] = -d_y
    A[8:10, 4] = (1.0, -1.0)  # |n_y| <= d_x f_z    (Eq 21)
    A[8:10, 2] = -d_x
    A[10:12, 5] = (1.0, -1.0)  # |n_z| <= mu' f_z   (Eq 19)
    A[10:12, 2] = -mu_yaw
    return A


def zmp_from_foot_wrenches(f_A, p_WR, p_WL, ground_height: float = 0.0) -> np.ndarray:
    """Return the ZMP (3,) [m], world: the point at z = ground_height where the horizontal
    moment of the total foot wrench vanishes; NaN (3,) if the total normal force is <= 0.
    """
    f_A = _vector("f_A", f_A, 12)
    p_WR = _vector("p_WR", p_WR, 3)
    p_WL = _vector("p_WL", p_WL, 3)
    h = _scalar("ground_height", ground_height, low=-math.inf, strict=False)
    F = f_A[0:3] + f_A[6:9]
    N = f_A[3:6] + _cross(p_WR, f_A[0:3]) + f_A[9:12] + _cross(p_WL, f_A[6:9])  # about W_o
    if not F[2] > 1e-9 * max(1.0, float(np.linalg.norm(F))):
        return np.full(3, np.nan)
    # Moment about q = (x, y, h): N - q x F; its x and y components vanish at the ZMP.
    return np.array([(h * F[0] - N[1]) / F[2], (h * F[1] + N[0]) / F[2], h])


# ----------------------------------------------------------------------------------------------
# Eqs 22-36: the foot-wrench QP
# ----------------------------------------------------------------------------------------------

# Codes of the QP kernel (``_foot_wrench_kernel``) and of its active-set layer.
_GUESS = 0  # the previous solve's active set certified the optimality conditions
_ACTIVE_SET = 1  # the active-set method's answer certified them
_NEED_SOLVER = 2  # not certified: solve the MathematicalProgram
_NO_SUPPORT = 3  # no supporting foot: f_A = 0, the only feasible point
_INVALID = 4  # an input is not finite or not a rotation matrix

_CERTIFY_TOL = 1e-12  # relative tolerance of the optimality certificate (see _certify)
_ADD_TOL = 1e-13  # violations below this (relative, y-space distance) are not worked on
_PIVOT_TOL = 1e-10  # smallest Cholesky pivot accepted, relative to its diagonal entry
_MAX_ITER = 60  # active-set steps (adds + drops); the walk's optima have <= 3 active rows


@kernel
def _dot(a, b) -> float:
    """Return a . b for 1-D arrays (a loop: numba's np.dot needs SciPy's BLAS)."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@kernel
def _cholesky(Q, L) -> bool:
    """Write the lower Cholesky factor of Q (n, n) into L; return False if Q is not PD."""
    n = Q.shape[0]
    for j in range(n):
        s = Q[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > _PIVOT_TOL * Q[j, j]:  # (numerically) singular: leave it to the solver
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = Q[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@kernel
def _forward(L, rhs, out) -> None:
    """Solve L out = rhs for lower-triangular L (n, n)."""
    n = L.shape[0]
    for i in range(n):
        t = rhs[i]
        for k in range(i):
            t -= L[i, k] * out[k]
        out[i] = t / L[i, i]


@kernel
def _backward_transposed(L, rhs, out) -> None:
    """Solve L^T out = rhs for lower-triangular L (n, n)."""
    n = L.shape[0]
    for i in range(n - 1, -1, -1):
        t = rhs[i]
        for k in range(i + 1, n):
            t -= L[k, i] * out[k]
        out[i] = t / L[i, i]


@kernel
def _qr_active(D, W, q, Q1, R) -> bool:
    """Thin QR of the active normals B = [-D[W[0]], ..., -D[W[q-1]]] (n, q): B = Q1 R.

    Gram-Schmidt with one reorthogonalization pass (orthogonal to round-off for these q <= 12
    columns); returns False if a column is dependent on the previous ones (1e-10 relative).
    """
    n = D.shape[1]
    for k in range(q):
        nrm0 = 0.0
        for i in range(n):
            Q1[i, k] = -D[W[k], i]
            nrm0 += Q1[i, k] * Q1[i, k]
        for j in range(q):
            R[j, k] = 0.0
        for _ in range(2):
            for j in range(k):
                dot = 0.0
                for i in range(n):
                    dot += Q1[i, j] * Q1[i, k]
                R[j, k] += dot
                for i in range(n):
                    Q1[i, k] -= dot * Q1[i, j]
        nrm = 0.0
        for i in range(n):
            nrm += Q1[i, k] * Q1[i, k]
        nrm = math.sqrt(nrm)
        if not nrm > 1e-10 * math.sqrt(nrm0):
            return False
        R[k, k] = nrm
        for i in range(n):
            Q1[i, k] /= nrm
    return True


@kernel
def _kkt_on_active_set(L, D, chat, b, W, q, x, lam) -> bool:
    """Solve the equality-constrained KKT system of the QP with rows W[:q] active.

    In y = L^T x (Q = L L^T) the QP is min 1/2 |y|^2 - chat^T y s.t. D y <= b with
    D = A L^-T, chat = L^-1 c. With the active normals B = -D_W^T = Q1 R:
    y = (I - Q1 Q1^T) chat + Q1 R^-T (-b_W), multipliers u = R^-1 (R^-T (-b_W) - Q1^T chat)
    (stationarity y - chat = B u). Writes x = L^-T y (n,) and lam (m,) (u on W, 0 elsewhere);
    returns False if the active rows are dependent or unbounded (b = inf).
    """
    n, m = D.shape[1], D.shape[0]
    Q1 = np.empty((n, max(q, 1)))
    R = np.empty((max(q, 1), max(q, 1)))
    for j in range(q):
        if not math.isfinite(b[W[j]]):
            return False
    if not _qr_active(D, W, q, Q1, R):
        return False
    g = np.empty(q)  # R^T g = -b_W
    a = np.empty(q)  # Q1^T chat
    for j in range(q):
        t = -b[W[j]]
        for k in range(j):
            t -= R[k, j] * g[k]
        g[j] = t / R[j, j]
        s = 0.0
        for i in range(n):
            s += Q1[i, j] * chat[i]
        a[j] = s
    y = chat.copy()
    for j in range(q):
        for i in range(n):
            y[i] += Q1[i, j] * (g[j] - a[j])
    _backward_transposed(L, y, x)
    for i in range(m):
        lam[i] = 0.0
    for j in range(q - 1, -1, -1):  # R u = g - a
        t = g[j] - a[j]
        for k in range(j + 1, q):
            t -= R[j, k] * lam[W[k]]
        lam[W[j]] = t / R[j, j]
    return True


@kernel
def _certify(Q, c, A, b, x, lam, tol) -> bool:
    """Return True if (x, lam) satisfy the KKT conditions of min 1/2 x^T Q x - c^T x s.t.
    A x <= b to the relative tolerance tol:

    - primal feasibility: A_i x - b_i <= tol max(1, |x|_inf) max_i |A_i|_1 for every row;
    - stationarity: |Q x - c + A^T lam|_inf <= tol S, S the largest row sum of the absolute
      values of the three terms;
    - dual feasibility: lam >= -tol S;
    - complementarity: a row with lam_i > 0 has slack b_i - A_i x <= the primal tolerance.

    For a convex QP these conditions make x its optimum (to the tolerance).
    """
    n, m = Q.shape[0], A.shape[0]
    sx = 1.0
    for j in range(n):
        sx = max(sx, abs(x[j]))
    row = 0.0
    for i in range(m):
        r = 0.0
        for j in range(n):
            r += abs(A[i, j])
        row = max(row, r)
    tol_p = tol * sx * row
    for i in range(m):
        t = -b[i]
        for j in range(n):
            t += A[i, j] * x[j]
        if not t <= tol_p:  # also rejects NaN
            return False
        if lam[i] > 0.0 and -t > tol_p:
            return False
    res, scale = 0.0, 0.0
    for k in range(n):
        r = -c[k]
        s = abs(c[k])
        for j in range(n):
            r += Q[k, j] * x[j]
            s += abs(Q[k, j] * x[j])
        for i in range(m):
            r += A[i, k] * lam[i]
            s += abs(A[i, k] * lam[i])
        res = max(res, abs(r))
        scale = max(scale, s)
    if not res <= tol * scale:
        return False
    for i in range(m):
        if not lam[i] >= -tol * scale:
            return False
    return True


@kernel
def _active_set_qp(Q, c, A, b, guess, x, lam) -> int:
    """Solve min 1/2 x^T Q x - c^T x s.t. A x <= b (Q positive definite) exactly; return
    _GUESS or _ACTIVE_SET if (x, lam) certify the KKT conditions (``_certify``), else
    _NEED_SOLVER.

    1. The guess: the rows marked in guess (m,) (the previous solve's active set) solved as
       equalities (``_kkt_on_active_set``) and certified.
    2. Otherwise the dual active-set method of Goldfarb & Idnani (1983) from the unconstrained
       minimum, in y = L^T x where Q is the identity: add the most violated row (distance in
       y), step along its normal projected off the active rows until it holds (full step) or a
       multiplier reaches zero (partial step: drop that row). Its active set is solved again
       as in 1 (removing the steps' round-off) and certified; guess is set to it.
    """
    n, m = Q.shape[0], A.shape[0]
    L = np.zeros((n, n))
    if not _cholesky(Q, L):
        return _NEED_SOLVER
    D = np.empty((m, n))  # D_i = L^-1 A_i: row i of A L^-T
    dn = np.empty(m)  # |D_i|
    for i in range(m):
        _forward(L, A[i], D[i])
        dn[i] = math.sqrt(_dot(D[i], D[i]))
    chat = np.empty(n)
    _forward(L, c, chat)

    W = np.empty(n, np.int64)
    q = 0
    fits = True
    for i in range(m):
        if guess[i]:
            if q == n:
                fits = False
                break
            W[q] = i
            q += 1
    if fits and _kkt_on_active_set(L, D, chat, b, W, q, x, lam):
        if _certify(Q, c, A, b, x, lam, _CERTIFY_TOL):
            return _GUESS

    # Goldfarb-Idnani with constraints n_i^T y >= b'_i, n_i = -D_i, b'_i = -b_i.
    y = chat.copy()
    u = np.zeros(n)  # multipliers of W[:q]
    active = np.zeros(m, np.bool_)
    Q1 = np.empty((n, n))
    R = np.empty((n, n))
    z = np.empty(n)
    r = np.empty(n)
    tol_add = _ADD_TOL * max(math.sqrt(_dot(chat, chat)), 1e-300)
    q = 0
    steps = 0
    while True:
        p = -1
        worst = -tol_add
        for i in range(m):
            if active[i] or not math.isfinite(b[i]) or not dn[i] > 0.0:
                continue
            s = (b[i] - _dot(D[i], y)) / dn[i]
            if s < worst:
                worst, p = s, i
        if p < 0:
            break
        u_p = 0.0
        while True:
            steps += 1
            if steps > _MAX_ITER or not _qr_active(D, W, q, Q1, R):
                return _NEED_SOLVER
            # z = (I - Q1 Q1^T) n_p (primal step), r = R^-1 Q1^T n_p (minus the dual step).
            for i in range(n):
                z[i] = -D[p, i]
            for j in range(q):
                s = 0.0
                for i in range(n):
                    s -= Q1[i, j] * D[p, i]
                r[j] = s
                for i in range(n):
                    z[i] -= s * Q1[i, j]
            for j in range(q - 1, -1, -1):
                t = r[j]
                for k in range(j + 1, q):
                    t -= R[j, k] * r[k]
                r[j] = t / R[j, j]
            t1, drop = math.inf, -1  # partial step: the first multiplier to reach zero
            for j in range(q):
                if r[j] > 0.0 and u[j] / r[j] < t1:
                    t1, drop = u[j] / r[j], j
            zz = _dot(z, z)
            t2 = math.inf  # full step: row p becomes active
            if zz > (1e-12 * dn[p]) ** 2:  # n_p is independent of the active normals
                t2 = (_dot(D[p], y) - b[p]) / zz
            t = min(t1, t2)
            if t == math.inf:
                return _NEED_SOLVER  # infeasible QP (not here: f_A = 0 is always feasible)
            if t2 < math.inf:
                for i in range(n):
                    y[i] += t * z[i]
            for j in range(q):
                u[j] -= t * r[j]
            u_p += t
            if t2 <= t1:  # full step: add p
                W[q], u[q] = p, u_p
                active[p] = True
                q += 1
                break
            active[W[drop]] = False  # partial (or dual-only) step: drop a row, keep p
            for j in range(drop, q - 1):
                W[j], u[j] = W[j + 1], u[j + 1]
            q -= 1
    if not _kkt_on_active_set(L, D, chat, b, W, q, x, lam):
        return _NEED_SOLVER
    if not _certify(Q, c, A, b, x, lam, _CERTIFY_TOL):
        return _NEED_SOLVER
    for i in range(m):
        guess[i] = False
    for j in range(q):
        guess[W[j]] = True
    return _ACTIVE_SET


@kernel
def _fill_skew(K, k, r) -> None:
    """Write [r x] into K[3:6, k:k+3] (Eq 14)."""
    K[3, k + 1], K[3, k + 2] = -r[2], r[1]
    K[4, k + 0], K[4, k + 2] = r[2], -r[0]
    K[5, k + 0], K[5, k + 1] = -r[1], r[0]


@kernel
def _fill_foot_limits(A, k, A_foot, R) -> None:
    """Write A' diag(R^T, R^T) (Eq 29 in the foot frame, R = R_WF) into foot k's block of A."""
    for i in range(12):
        for j in range(3):
            A[12 * k + i, 6 * k + j] = (
                A_foot[i, 0] * R[j, 0] + A_foot[i, 1] * R[j, 1] + A_foot[i, 2] * R[j, 2]
            )
            A[12 * k + i, 6 * k + 3 + j] = (
                A_foot[i, 3] * R[j, 0] + A_foot[i, 4] * R[j, 1] + A_foot[i, 5] * R[j, 2]
            )


@kernel
def _stance_realization(f0, k, u, r) -> None:
    """Write the stance foot's [F; N - r x F] (K~ f0 = u with one foot) into f0[k:k+6]."""
    f0[k], f0[k + 1], f0[k + 2] = u[0], u[1], u[2]
    f0[k + 3] = u[3] - (r[1] * u[2] - r[2] * u[1])
    f0[k + 4] = u[4] - (r[2] * u[0] - r[0] * u[2])
    f0[k + 5] = u[5] - (r[0] * u[1] - r[1] * u[0])


@kernel
def _assemble(u, r_R, r_L, s_R, s_L, R_WR, R_WL, A_foot, w, eps, f_z_max, C2, K, A, b, f0, Q, c0):
    """Fill K~ (Eq 14), A, b (Eqs 28-34, limits in the foot frames), the balanced realization
    f0 and Q, c0 of Eq 35 (Q = K~^T C1 K~ + eps C2 symmetrized, c0 = K~^T C1 u_E*).
    """
    for i in range(6):
        for j in range(12):
            K[i, j] = 0.0
    for i in range(3):
        K[i, i] = K[i, 6 + i] = K[3 + i, 3 + i] = K[3 + i, 9 + i] = 1.0
    _fill_skew(K, 0, r_R)
    _fill_skew(K, 6, r_L)
    for i in range(24):
        for j in range(12):
            A[i, j] = 0.0
    _fill_foot_limits(A, 0, A_foot, R_WR)
    _fill_foot_limits(A, 1, A_foot, R_WL)
    for i in range(24):
        b[i] = 0.0
    b[4] = f_z_max if s_R else 0.0  # Eqs 31-34 (5th row of each foot)
    b[16] = f_z_max if s_L else 0.0

    # f0: K~ f0 = u with equal feet (double) or the stance foot alone (single support).
    for i in range(12):
        f0[i] = 0.0
    if s_R and s_L:
        f = 0.5 * u[:3]
        rs = r_R + r_L
        n = 0.5 * (u[3:] - np.array([rs[1] * f[2] - rs[2] * f[1], rs[2] * f[0] - rs[0] * f[2],
                                     rs[0] * f[1] - rs[1] * f[0]]))  # fmt: skip
        f0[0:3] = f
        f0[3:6] = n
        f0[6:9] = f
        f0[9:12] = n
    elif s_R:
        _stance_realization(f0, 0, u, r_R)
    elif s_L:
        _stance_realization(f0, 6, u, r_L)

    for i in range(12):  # Eq 35
        for j in range(12):
            s = 0.0
            for k in range(6):
                s += K[k, i] * (w[k] * K[k, j])
            Q[i, j] = s + eps * C2[i, j]
        s = 0.0
        for k in range(6):
            s += K[k, i] * (w[k] * u[k])
        c0[i] = s
    for i in range(12):
        for j in range(i):
            Q[i, j] = Q[j, i] = 0.5 * (Q[i, j] + Q[j, i])


@kernel
def _diagnostics(K, A, b, u, w, eps, C2, f, wrench, diag) -> None:
    """Write K~ f (6,) into wrench and [J_main + eps J_sub, J_main, max(A f - b)] into diag."""
    cost_main = 0.0
    for i in range(6):
        s = 0.0
        for j in range(12):
            s += K[i, j] * f[j]
        wrench[i] = s
        e = s - u[i]
        cost_main += e * (w[i] * e)
    cost_main *= 0.5  # Eq 22
    cost_sub = 0.0
    for j in range(12):  # (f^T C2) f, the order of numpy's f @ C2 @ f
        s = 0.0
        for i in range(12):
            s += f[i] * C2[i, j]
        cost_sub += s * f[j]
    worst = -math.inf
    for i in range(24):
        s = -b[i]
        for j in range(12):
            s += A[i, j] * f[j]
        worst = max(worst, s)
    diag[0] = cost_main + eps * 0.5 * cost_sub  # Eqs 23-24
    diag[1] = cost_main
    diag[2] = worst


@kernel
def _foot_wrench_kernel(
    u, r_R, r_L, s_R, s_L, R_WR, R_WL, A_foot, w, eps, f_z_max, C2, check, use_active_set,
    guess, K, A, b, f0, Q, c0, f, lam, wrench, diag,
) -> int:  # fmt: skip
    """One FootWrenchQP.solve up to the solver: check the inputs (if check), assemble, try the
    exact active-set layer on the supporting feet's variables; return a code (_GUESS ...).

    On _GUESS/_ACTIVE_SET/_NO_SUPPORT f (12,), wrench and diag are written; on _NEED_SOLVER
    only the problem data K, A, b, f0, Q, c0.
    """
    if check:
        if not (_all_finite(u) and _all_finite(r_R) and _all_finite(r_L)):
            return _INVALID
        if not (_is_rotation(R_WR) and _is_rotation(R_WL)):
            return _INVALID
    _assemble(u, r_R, r_L, s_R, s_L, R_WR, R_WL, A_foot, w, eps, f_z_max, C2, K, A, b, f0, Q, c0)
    for i in range(12):
        f[i] = 0.0
    if not (s_R or s_L):
        _diagnostics(K, A, b, u, w, eps, C2, f, wrench, diag)
        return _NO_SUPPORT
    if not use_active_set:
        return _NEED_SOLVER
    # Reduced problem: the supporting feet's variables and limits. A swing foot's limits pin
    # its wrench to zero, and its 12 limit normals span R^6 (+-e_i - k e_3 with +-e_3), so its
    # stationarity rows always have nonnegative multipliers: removing it is exact.
    lo = 0 if s_R else 6
    hi = 12 if s_L else 6
    n = hi - lo
    m = 2 * n
    Qr = np.ascontiguousarray(Q[lo:hi, lo:hi])
    cr = c0[lo:hi].copy()
    Ar = np.ascontiguousarray(A[2 * lo : 2 * hi, lo:hi])
    br = b[2 * lo : 2 * hi].copy()
    x = np.empty(n)
    code = _active_set_qp(Qr, cr, Ar, br, guess[:m], x, lam[:m])
    if code == _NEED_SOLVER:
        return code
    f[lo:hi] = x
    _diagnostics(K, A, b, u, w, eps, C2, f, wrench, diag)
    return code


@dataclass(frozen=True)
class FootWrenchInfo:
    """Diagnostics of one FootWrenchQP.solve.

    wrench: realized K~ f_A (6,) [N, N m] world, about the COM; cost: J_main + eps J_sub;
    cost_main: J_main (Eq 22); max_violation: largest A f_A - b over all contact limits
    [N or N m] (<= 0 when feasible); status: the solver's status string, "no_support" when no
    foot supports (f_A = 0 without a solve), "active_set" when the exact active-set layer
    answered (certified, no solver run); success: the answer is certified or the solver
    reported success; used_fallback: the closed-form fallback replaced a failed solve.
    """

    wrench: np.ndarray
    cost: float
    cost_main: float
    max_violation: float
    status: str
    success: bool
    used_fallback: bool


class FootWrenchQP:
    """Foot-wrench distribution QP of Eqs 22-36, built once and re-solved with new data.

    min_f 1/2 f^T Q f - c0^T f  s.t.  A f <= b  (Eqs 35-36), f = f_A (12,) world, with
    Q = K~^T C1 K~ + eps C2, c0 = K~^T C1 u_E*, C1 = diag(w1..w6) (Eq 26), C2 of Eq 27 and
    A = diag(A'_R, A'_L) in each foot's frame (Eqs 28-34).

    Implementation notes:
    - The program's variable is the deviation df = f_A - f0 from the closed-form balanced
      realization f0 of u_E* (K~ f0 = u_E*, C2 f0 = 0 by default). The same QP under a change of
      variables; the objective the solver sees is then J itself rather than J - |u_E*|^2 / 2,
      so its relative gap tolerance is relative to J. Measured (table below): max f_A error
      3e-1 N -> 4e-6 N at the same Clarabel tolerances.
    - In single support the swing foot's wrench is pinned to zero by its limits (z = 0) and
      Eq 27's J_sub would reduce to |[f; n]_stance|^2 / 2, a regularizer that shrinks the
      stance wrench by ~eps / w (u_E* would never be realized exactly). J_sub balances the two
      feet, so by default it is replaced in single support by |swing wrench|^2 / 2 (zero at the
      solution; keeps Q positive definite). ``sub_index_in_single_support=True`` keeps Eq 27
      as printed.
    - Exact active-set layer first (``active_set=True``, compiled, ``_active_set_qp``): on the
      supporting feet's variables (6 or 12; a swing foot is pinned to zero), the previous
      solve's active set of the same support phase is solved as equalities; if that does not
      certify, the Goldfarb-Idnani dual active-set method from the unconstrained optimum f0.
      An answer is accepted only if it certifies the KKT conditions to 1e-12 relative
      (``_certify``: every limit, multipliers >= 0, stationarity, complementarity), which for
      this convex QP makes it the optimum; otherwise (e.g. a singular Q when eps = 0 in double
      support) the program is updated and solved by Clarabel as before: the program stays
      the defined path, updated only when it is used. ``solver_stats()`` counts the paths;
      ``active_set = False`` (constructor or attribute) solves every problem with Clarabel.
    - Solver: Clarabel, created once; gap/feasibility tolerances 1e-11 (measured below).
      On failure the answer is a closed-form feasible distribution (``fallback_distribution``),
      ``num_failures`` is incremented, ``last_info.used_fallback`` is set and a warning logged.
    """

    # Solver choice, measured on this QP (12 variables, 24 inequalities), Drake 1.51.1, shared
    # 2-core machine: 400 seeded random demands x 3 rounds (40% double, 30% right, 30% left
    # support; foot yaw ~ N(0, 0.3 rad); horizontal force ~ N(0, 0.4 M g): 96% infeasible).
    # Time = UpdateCoefficients + Solve (+ the shift), candidates interleaved per demand,
    # median (p95). Errors (max over all solves) against a KKT-verified reference (best of
    # Clarabel/SNOPT/OSQP/Clp answers after an exact active-set polish that passes a KKT
    # check); "shift" = the df = f_A - f0 variable described above.
    #   candidate                     time [us]   |f-f*| [N]  |K(f-f*)|  viol [N]  |J-J*|
    #   Clarabel default              163 (240)   2e-1        4e-3       4e-11     5e-4
    #   Clarabel tol 1e-10            144 (208)   2e-3        3e-5       4e-13     5e-6
    #   Clarabel tol 1e-11            139 (218)   3e-1        1e-2       8e-14     1e-2 (*)
    #   Clarabel default, shift       149 (220)   6e-3        4e-4       7e-11     5e-5
    #   Clarabel 1e-10, shift         151 (216)   2e-4        4e-7       7e-13     5e-7
    #   Clarabel 1e-11, shift         151 (206)   4e-6        6e-8       7e-13     3e-8  <- chosen
    #   Clarabel 1e-12, shift         153 (229)   6 of 1200 failed (InsufficientProgress)
    #   OSQP Drake default            138 (190)   6e+1        2e+0       3e-1      3e+1
    #   OSQP 1e-8 polishing           138 (346)   1e-3        4e-5       3e-6      6e-4
    #   OSQP 1e-8 polishing, shift    123 (270)   2e-6        4e-6       2e-6      2e-4
    #   SCS default                   161 (273)   1e+0        1e-2       4e-3      7e-1
    #   SCS 1e-9, shift               260 (468)   1e-5        6e-7       4e-7      2e-5
    #   Clp                           263 (386)   3e-6        5e-8       3e-11     2e-6  (**)
    #   SNOPT                         860 (1169)  6e-2        2e-4       3e-13     1e-5
    #   Ipopt (earlier run)           ~13000      6 of 1200 failed
    # (*) "AlmostSolved" (reported as success) on some double-support demands.
    # (**) Drake warns that Clp QPs may fail on feasible problems; not used.
    # Realized-wrench error of the chosen setting on the feasible demands: 2e-12 N.
    # FootWrenchQP.solve end to end (input checks, matrices, update, solve, diagnostics):
    # ~240 us median on the same demands run alone (Solve itself ~160 us of it).
    # Mosek and Gurobi are not enabled in this wheel.
    #
    # Speed (measured on 768 solve calls recorded from the 3 s default walk: 308 double, 460
    # single support; old and new code in one process, 7 interleaved rounds, median):
    # - solve: 254 us (numpy assembly + program update + Clarabel) -> 10.9 us. The compiled
    #   kernel is ~4.2 us of it; the rest is the Python call, input checks, FootWrenchInfo.
    #   Paths: 761 previous active set, 7 active-set method, 0 Clarabel. Against the old
    #   answers: max |df_A| 5e-8 N (Clarabel's error), cost 5e-12 relative.
    # - The previous-active-set guess saves ~0.6 us per double-support solve (kernel median
    #   6.3 vs 6.9 us from scratch), nothing in single support (its guess is the empty set).
    # - Clarabel path (active_set=False or not certified): solve 244 -> 191 us; of it Solve is
    #   149 us wall, 136 us inside Clarabel (its solve_time: so Drake's program conversion is
    #   ~13 us) for a median of 15 iterations (max 20). Looser tolerances save 1-2 iterations
    #   (1e-10: 147 us, |df| 7e-7 N; 1e-8: 139 us, 7e-5 N): 1e-11 kept.
    # - 12000 seeded random problems (default, f_z_max = 200 N, Eq 27 in single support,
    #   tilted feet; horizontal demand up to 1 M g): all certified by the layer; cost within
    #   2.5e-11 relative of Clarabel's and never above it by more than 2e-14; Clarabel itself
    #   failed (InsufficientProgress) on 5 of them. Against the exact NNLS dual optimum (2000
    #   problems of the tests' distribution): max |df_A| 1.1e-10 N.
    _SOLVER_TOLERANCE = 1e-11

    def __init__(
        self,
        *,
        mu: float,
        mu_yaw: float,
        d_x: float = FOOT_HALF_LENGTH,
        d_y: float = FOOT_HALF_WIDTH,
        weights=(1.0, 1.0, 1.0, 1.0, 1.0, 1.0),
        eps: float = 1e-3,
        f_z_max: float = math.inf,
        sub_index_in_single_support: bool = False,
        active_set: bool = True,
    ):
        """Build the program once; mu, mu' (mu_yaw [m]) friction, d_x, d_y [m], C1 weights,
        eps >= 0 (Eq 24), f_z_max [N] normal-force bound of a supporting foot (Eqs 33-34);
        active_set: try the certified exact active-set layer before the solver.
        """
        mu = _scalar("mu", mu, low=0.0, strict=False)
        mu_yaw = _scalar("mu_yaw", mu_yaw, low=0.0, strict=False)
        d_x = _scalar("d_x", d_x, low=0.0, strict=True)
        d_y = _scalar("d_y", d_y, low=0.0, strict=True)
        w = _vector("weights", weights, 6)
        if np.any(w <= 0.0):
            raise ValueError(f"weights must be > 0, got {w}")
        w.setflags(write=False)
        eps = _scalar("eps", eps, low=0.0, strict=False)
        f_z_max = _scalar("f_z_max", f_z_max, low=0.0, strict=True, allow_inf=True)
        paper_sub = _flag("sub_index_in_single_support", sub_index_in_single_support)
        self.active_set = _flag("active_set", active_set)
        # Fixed at construction (read-only properties; the program is built from them).
        self._mu, self._mu_yaw, self._d_x, self._d_y = mu, mu_yaw, d_x, d_y
        self._weights, self._eps, self._f_z_max = w, eps, f_z_max

        self._A_foot = _paper_foot_matrix(mu, mu_yaw, d_x, d_y)  # Eq 29
        self._A_foot.setflags(write=False)
        self._C1 = np.diag(w)  # Eq 26
        eye6 = np.eye(6)
        self._C2 = {  # Eq 27 and its single-support replacements, keyed by (support_R, L)
            (True, True): np.block([[eye6, -eye6], [-eye6, eye6]]),
            (True, False): np.diag(np.r_[np.zeros(6), np.ones(6)]),
            (False, True): np.diag(np.r_[np.ones(6), np.zeros(6)]),
            (False, False): np.zeros((12, 12)),  # no support: f_A = 0, J_sub = 0
        }
        if paper_sub:
            self._C2[True, False] = self._C2[False, True] = self._C2[True, True]
        # The previous active set (rows of the supporting feet's limits) per support phase.
        self._guess = {key: np.zeros(24, dtype=np.bool_) for key in self._C2}

        # Preallocated work arrays (written by the kernel).
        self._K = np.zeros((6, 12))
        self._A = np.zeros((24, 12))
        self._b = np.zeros(24)
        self._lb = np.full(24, -np.inf)
        self._f0 = np.zeros(12)
        self._Q = np.zeros((12, 12))
        self._c0 = np.zeros(12)
        self._lam = np.zeros(24)
        self._diag = np.zeros(3)

        # The program: quadratic cost + one 24-row linear constraint, placeholder data.
        self._prog = MathematicalProgram()
        self._df = self._prog.NewContinuousVariables(12, "df_A")
        self._cost = self._prog.AddQuadraticCost(
            np.eye(12), np.zeros(12), 0.0, self._df, is_convex=True
        )
        self._A[:12, :6] = self._A_foot
        self._A[12:, 6:] = self._A_foot
        self._limits = self._prog.AddLinearConstraint(self._A, self._lb, self._b, self._df)
        self._solver = ClarabelSolver()
        if not (self._solver.available() and self._solver.enabled()):
            raise RuntimeError("ClarabelSolver is not available in this Drake build")
        self._options = SolverOptions()
        for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
            self._options.SetOption(ClarabelSolver.id(), key, self._SOLVER_TOLERANCE)

        self.num_solves = 0
        self.num_failures = 0
        self._stats = dict.fromkeys(("no_support", "guess", "active_set", "clarabel"), 0)
        self.last_info: FootWrenchInfo | None = None

    mu = property(lambda self: self._mu, doc="Friction coefficient mu (Eq 18) [-].")
    mu_yaw = property(lambda self: self._mu_yaw, doc="Yaw friction mu' (Eq 19) [m].")
    d_x = property(lambda self: self._d_x, doc="Half sole length (Eq 21) [m].")
    d_y = property(lambda self: self._d_y, doc="Half sole width (Eq 20) [m].")
    weights = property(lambda self: self._weights, doc="C1 diagonal w1..w6 (Eq 26).")
    eps = property(lambda self: self._eps, doc="Weight of J_sub (Eq 24) [-].")
    f_z_max = property(lambda self: self._f_z_max, doc="Normal-force bound z (Eq 33) [N].")

    @property
    def program(self) -> MathematicalProgram:
        """Return the MathematicalProgram (built once; for inspection, do not modify)."""
        return self._prog

    def solver_stats(self) -> dict[str, int]:
        """Return how the solves so far were answered: "no_support" (f_A = 0), "guess" (the
        previous active set certified), "active_set" (the active-set method, certified),
        "clarabel" (the program solved by Clarabel; its failures are ``num_failures``).
        """
        return dict(self._stats)

    def solve(self, u_star, r_R, r_L, support_R, support_L, R_WR=None, R_WL=None) -> np.ndarray:
        """Return f_A (12,) = [f_R, n_R, f_L, n_L] [N, N m], world, n about the foot centers.

        u_star: u_E* (6,) [N, N m] about the COM, world (Eq 16); r_R, r_L: foot centers
        relative to the COM (3,) [m], world; support_R/L: bool (z = f_z_max if True, else 0;
        Eqs 33-34); R_WR, R_WL: foot rotations (3, 3), identity if None. A swing foot's wrench
        is exactly zero. Diagnostics go to ``last_info``.
        """
        args = (
            _fast_array(u_star, (6,)),
            _fast_array(r_R, (3,)),
            _fast_array(r_L, (3,)),
            support_R if type(support_R) is bool else None,
            support_L if type(support_L) is bool else None,
            _EYE3 if R_WR is None else _fast_array(R_WR, (3, 3)),
            _EYE3 if R_WL is None else _fast_array(R_WL, (3, 3)),
        )
        check = True
        if any(a is None for a in args):  # validate one by one (raises on bad input)
            args = self._checked_inputs(u_star, r_R, r_L, support_R, support_L, R_WR, R_WL)
            check = False
        u, r_R, r_L, s_R, s_L, R_WR, R_WL = args
        key = (s_R, s_L)
        C2 = self._C2[key]
        f_A, wrench = np.empty(12), np.empty(6)
        K, A, b, f0, Q, c0, diag = (
            self._K,
            self._A,
            self._b,
            self._f0,
            self._Q,
            self._c0,
            self._diag,
        )
        kernel_args = (
            self._A_foot, self._weights, self._eps, self._f_z_max, C2, check, self.active_set,
            self._guess[key], K, A, b, f0, Q, c0, f_A, self._lam, wrench, diag,
        )  # fmt: skip
        code = _foot_wrench_kernel(u, r_R, r_L, s_R, s_L, R_WR, R_WL, *kernel_args)
        if code == _INVALID:  # report which input, as the one-by-one checks do
            u, r_R, r_L, s_R, s_L, R_WR, R_WL = self._checked_inputs(*args)
            kernel_args = kernel_args[:5] + (False,) + kernel_args[6:]
            code = _foot_wrench_kernel(u, r_R, r_L, s_R, s_L, R_WR, R_WL, *kernel_args)
        self.num_solves += 1
        if code == _NO_SUPPORT:  # every limit reads f_z = 0 => f = n = 0: the unique point
            self._stats["no_support"] += 1
            return self._finish(f_A, wrench, "no_support", success=True, fallback=False)
        if code != _NEED_SOLVER:
            self._stats["guess" if code == _GUESS else "active_set"] += 1
            return self._finish(f_A, wrench, "active_set", success=True, fallback=False)

        # The MathematicalProgram, updated with this tick's data, solved by Clarabel.
        self._stats["clarabel"] += 1
        # J(f0 + df) = 1/2 df^T Q df + (Q f0 - c0)^T df + J(f0), with J(f0) = eps/2 f0^T C2 f0.
        self._cost.evaluator().UpdateCoefficients(
            Q, Q @ f0 - c0, 0.5 * self._eps * float(f0 @ C2 @ f0), is_convex=True
        )
        self._limits.evaluator().UpdateCoefficients(A, self._lb, b - A @ f0)
        result = self._solver.Solve(self._prog, None, self._options)
        status = _status(result)
        df = result.get_x_val() if result.is_success() else None  # the program's only variables
        if df is not None and np.isfinite(df).all():
            np.add(f0, df, out=f_A)
            if not s_R:  # pinned to zero by its limits; remove the solver's round-off
                f_A[0:6] = 0.0
            if not s_L:
                f_A[6:12] = 0.0
            self._guess[key][:] = False  # the next solve of this phase starts afresh
            _diagnostics(K, A, b, u, self._weights, self._eps, C2, f_A, wrench, diag)
            return self._finish(f_A, wrench, status, success=True, fallback=False)

        self.num_failures += 1
        _logger.warning(
            "FootWrenchQP: solver failed (%s, %s); using the closed-form fallback "
            "(%d failures in %d solves)",
            result.get_solution_result(),
            status,
            self.num_failures,
            self.num_solves,
        )
        f_A = self.fallback_distribution(u, r_R, r_L, s_R, s_L, R_WR, R_WL)
        _diagnostics(K, A, b, u, self._weights, self._eps, C2, f_A, wrench, diag)
        return self._finish(f_A, wrench, status, success=False, fallback=True)

    @staticmethod
    def _checked_inputs(u_star, r_R, r_L, support_R, support_L, R_WR, R_WL) -> tuple:
        """Return the solve inputs validated and converted (ValueError/TypeError naming the
        first bad one, in the signature's order).
        """
        return (
            np.ascontiguousarray(_vector("u_star", u_star, 6)),
            np.ascontiguousarray(_vector("r_R", r_R, 3)),
            np.ascontiguousarray(_vector("r_L", r_L, 3)),
            _flag("support_R", support_R),
            _flag("support_L", support_L),
            _EYE3 if R_WR is None else np.ascontiguousarray(_rotation("R_WR", R_WR)),
            _EYE3 if R_WL is None else np.ascontiguousarray(_rotation("R_WL", R_WL)),
        )

    def fallback_distribution(
        self, u_star, r_R, r_L, support_R, support_L, R_WR=None, R_WL=None
    ) -> np.ndarray:
        """Return a feasible f_A (12,) [N, N m], world: each supporting foot pushes along its
        sole normal, n = 0; the demanded vertical force max(u_z*, 0) is split by the lever rule
        (COM ground projection on the segment between the foot centers), capped at f_z_max.
        """
        u = _vector("u_star", u_star, 6)
        r_R = _vector("r_R", r_R, 3)
        r_L = _vector("r_L", r_L, 3)
        s_R = _flag("support_R", support_R)
        s_L = _flag("support_L", support_L)
        R_WR = _EYE3 if R_WR is None else _rotation("R_WR", R_WR)
        R_WL = _EYE3 if R_WL is None else _rotation("R_WL", R_WL)
        demand = max(float(u[2]), 0.0)
        if s_R and s_L:
            d = (r_L - r_R)[:2]
            dd = float(d @ d)
            t = 0.5 if dd < 1e-12 else min(max(float(-r_R[:2] @ d) / dd, 0.0), 1.0)
            shares = (1.0 - t, t)
        else:
            shares = (1.0 if s_R else 0.0, 1.0 if s_L else 0.0)
        f_A = np.zeros(12)
        for k, (share, R_WF) in enumerate(zip(shares, (R_WR, R_WL), strict=True)):
            normal_W = R_WF[:, 2]
            if share == 0.0 or normal_W[2] <= 1e-6:
                continue
            s = min(share * demand / normal_W[2], self._f_z_max)  # foot-frame normal force
            f_A[6 * k : 6 * k + 3] = s * normal_W
        return f_A

    def _finish(self, f_A, wrench, status, *, success, fallback) -> np.ndarray:
        """Record diagnostics of f_A from the kernel's wrench (6,) and self._diag."""
        cost, cost_main, max_violation = self._diag
        self.last_info = FootWrenchInfo(
            wrench=wrench,
            cost=float(cost),
            cost_main=float(cost_main),
            max_violation=float(max_violation),
            status=status,
            success=success,
            used_fallback=fallback,
        )
        return f_A
