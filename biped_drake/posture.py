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
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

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
GRAVITY_W = (0.0, 0.0, -9.81)  # [m/s^2], gravity in world

_EYE3 = np.eye(3)
_EYE3.setflags(write=False)
_ROTATION_TOL = 1e-6  # max |R^T R - I| accepted as a rotation matrix (float32-ish inputs)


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
    v_WCm_ref=(0.0, 0.0, 0.0),
    a_WCm_ref=(0.0, 0.0, 0.0),
    w_WB_ref=(0.0, 0.0, 0.0),
    alpha_WB_ref=(0.0, 0.0, 0.0),
    g_W=GRAVITY_W,
) -> np.ndarray:
    """Return u_E* (6,) = [force on the COM (world) [N]; moment about the COM (world) [N m]].

    Eq 16: u_E* = H_n [K_p (x_ref - x) + K_d (xdot_ref - xdot) + xddot_ref] + b_n with
    H_n = diag(M, M, M, inertia) and b_n = [-M g_W; 0]. The translational rows use the COM
    p_WCm, v_WCm, a_WCm_ref [m, m/s, m/s^2]. The rotational rows use the body attitude error
    as the world-frame rotation vector e_R = log(R_WB_ref R_WB^T) (so R_WB_ref = exp(e_R) R_WB)
    and the angular-velocity error w_WB_ref - w_WB [rad/s]; alpha_WB_ref [rad/s^2] is the
    reference angular acceleration. The nominal inertia is taken diagonal in world (paper).
    """
    if not isinstance(gains, PostureGains):
        raise TypeError(f"gains must be a PostureGains, got {type(gains).__name__}")
    H_n = nominal_inertia_matrix(mass, inertia)
    b_n = gravity_bias(mass, g_W)
    p = _vector("p_WCm", p_WCm, 3)
    v = _vector("v_WCm", v_WCm, 3)
    w = _vector("w_WB", w_WB, 3)
    R = _rotation("R_WB", R_WB)
    p_ref = _vector("p_WCm_ref", p_WCm_ref, 3)
    v_ref = _vector("v_WCm_ref", v_WCm_ref, 3)
    a_ref = _vector("a_WCm_ref", a_WCm_ref, 3)
    R_ref = _rotation("R_WB_ref", R_WB_ref)
    w_ref = _vector("w_WB_ref", w_WB_ref, 3)
    alpha_ref = _vector("alpha_WB_ref", alpha_WB_ref, 3)

    e_R = rotation_log(R_ref @ R.T)  # [rad], world frame
    acc = np.r_[
        gains.kp_com * (p_ref - p) + gains.kd_com * (v_ref - v) + a_ref,
        gains.kp_rot * e_R + gains.kd_rot * (w_ref - w) + alpha_ref,
    ]
    return H_n @ acc + b_n  # Eq 16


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


@dataclass(frozen=True)
class FootWrenchInfo:
    """Diagnostics of one FootWrenchQP.solve.

    wrench: realized K~ f_A (6,) [N, N m] world, about the COM; cost: J_main + eps J_sub;
    cost_main: J_main (Eq 22); max_violation: largest A f_A - b over all contact limits
    [N or N m] (<= 0 when feasible); status: the solver's status string, "no_support" when no
    foot supports (f_A = 0 without a solve); success: the solver reported success;
    used_fallback: the closed-form fallback replaced a failed solve.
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
    ):
        """Build the program once; mu, mu' (mu_yaw [m]) friction, d_x, d_y [m], C1 weights,
        eps >= 0 (Eq 24), f_z_max [N] normal-force bound of a supporting foot (Eqs 33-34).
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
        # Fixed at construction (read-only properties; the program is built from them).
        self._mu, self._mu_yaw, self._d_x, self._d_y = mu, mu_yaw, d_x, d_y
        self._weights, self._eps, self._f_z_max = w, eps, f_z_max

        self._A_foot = _paper_foot_matrix(mu, mu_yaw, d_x, d_y)  # Eq 29
        self._C1 = np.diag(w)  # Eq 26
        self._w_col = w[:, None]
        eye6 = np.eye(6)
        self._C2 = {  # Eq 27 and its single-support replacements, keyed by (support_R, L)
            (True, True): np.block([[eye6, -eye6], [-eye6, eye6]]),
            (True, False): np.diag(np.r_[np.zeros(6), np.ones(6)]),
            (False, True): np.diag(np.r_[np.ones(6), np.zeros(6)]),
        }
        if paper_sub:
            self._C2[True, False] = self._C2[False, True] = self._C2[True, True]

        # Preallocated work arrays.
        self._K = np.zeros((6, 12))
        self._A = np.zeros((24, 12))
        self._b = np.zeros(24)
        self._lb = np.full(24, -np.inf)
        self._f0 = np.zeros(12)
        self._R_WR = np.eye(3)  # the rotations self._A was built for
        self._R_WL = np.eye(3)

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

    def solve(self, u_star, r_R, r_L, support_R, support_L, R_WR=None, R_WL=None) -> np.ndarray:
        """Return f_A (12,) = [f_R, n_R, f_L, n_L] [N, N m], world, n about the foot centers.

        u_star: u_E* (6,) [N, N m] about the COM, world (Eq 16); r_R, r_L: foot centers
        relative to the COM (3,) [m], world; support_R/L: bool (z = f_z_max if True, else 0;
        Eqs 33-34); R_WR, R_WL: foot rotations (3, 3), identity if None. A swing foot's wrench
        is exactly zero. Diagnostics go to ``last_info``.
        """
        u = _vector("u_star", u_star, 6)
        r_R = _vector("r_R", r_R, 3)
        r_L = _vector("r_L", r_L, 3)
        s_R = _flag("support_R", support_R)
        s_L = _flag("support_L", support_L)
        R_WR = self._checked_rotation("R_WR", R_WR, self._R_WR)
        R_WL = self._checked_rotation("R_WL", R_WL, self._R_WL)
        self.num_solves += 1

        K = self._K
        _fill_wrench_map(K, r_R, r_L)
        A = self._A
        if not (np.array_equal(R_WR, self._R_WR) and np.array_equal(R_WL, self._R_WL)):
            self._R_WR[:], self._R_WL[:] = R_WR, R_WL
            A[:12, :3] = self._A_foot[:, :3] @ R_WR.T  # limits in the foot frame: A' R_FW
            A[:12, 3:6] = self._A_foot[:, 3:] @ R_WR.T
            A[12:, 6:9] = self._A_foot[:, :3] @ R_WL.T
            A[12:, 9:12] = self._A_foot[:, 3:] @ R_WL.T
        b = self._b
        b[4] = self._f_z_max if s_R else 0.0  # Eqs 31-34 (5th row of each foot)
        b[16] = self._f_z_max if s_L else 0.0

        if not (s_R or s_L):  # every limit reads f_z = 0 => f = n = 0: the unique point
            f_A = np.zeros(12)
            return self._finish(f_A, u, b, None, "no_support", success=True, fallback=False)

        f0 = self._balanced_realization(u, r_R, r_L, s_R, s_L)
        C2 = self._C2[s_R, s_L]
        Q = K.T @ (self._w_col * K) + self._eps * C2  # Eq 35: K~^T C1 K~ + eps C2
        Q = 0.5 * (Q + Q.T)
        c0 = K.T @ (self._weights * u)  # Eq 35: K~^T C1 u_E*
        # J(f0 + df) = 1/2 df^T Q df + (Q f0 - c0)^T df + J(f0), with J(f0) = eps/2 f0^T C2 f0.
        self._cost.evaluator().UpdateCoefficients(
            Q, Q @ f0 - c0, 0.5 * self._eps * float(f0 @ C2 @ f0), is_convex=True
        )
        self._limits.evaluator().UpdateCoefficients(A, self._lb, b - A @ f0)
        result = self._solver.Solve(self._prog, None, self._options)
        status = _status(result)
        df = result.get_x_val() if result.is_success() else None  # the program's only variables
        if df is not None and np.isfinite(df).all():
            f_A = f0 + df
            if not s_R:  # pinned to zero by its limits; remove the solver's round-off
                f_A[0:6] = 0.0
            if not s_L:
                f_A[6:12] = 0.0
            return self._finish(f_A, u, b, C2, status, success=True, fallback=False)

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
        return self._finish(f_A, u, b, C2, status, success=False, fallback=True)

    @staticmethod
    def _checked_rotation(name, value, last) -> np.ndarray:
        """Return value as a rotation matrix; the full check is skipped if it equals last."""
        if value is None:
            return _EYE3
        R = np.asarray(value, dtype=float)
        if R.shape == (3, 3) and np.array_equal(R, last):
            return R
        return _rotation(name, R)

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

    def _balanced_realization(self, u, r_R, r_L, s_R, s_L) -> np.ndarray:
        """Return f0 (12,) with K~ f0 = u and equal foot wrenches (double support) or the
        stance foot alone (single support); J(f0) = 0, the unconstrained optimum of Eqs 22-24
        unless sub_index_in_single_support is set.
        """
        f0 = self._f0
        f0[:] = 0.0
        F, N = u[:3], u[3:]
        if s_R and s_L:
            f = 0.5 * F
            n = 0.5 * (N - _cross(r_R + r_L, f))
            f0[0:3], f0[3:6], f0[6:9], f0[9:12] = f, n, f, n
        elif s_R:
            f0[0:3], f0[3:6] = F, N - _cross(r_R, F)
        else:
            f0[6:9], f0[9:12] = F, N - _cross(r_L, F)
        return f0

    def _finish(self, f_A, u, b, C2, status, *, success, fallback) -> np.ndarray:
        """Record diagnostics for f_A (C2: the sub-index matrix used, None if no support)."""
        wrench = self._K @ f_A
        e = wrench - u
        cost_main = 0.5 * float(e @ (self._weights * e))  # Eq 22
        cost_sub = 0.0 if C2 is None else 0.5 * float(f_A @ C2 @ f_A)  # Eq 23
        cost = cost_main + self._eps * cost_sub  # Eq 24
        self.last_info = FootWrenchInfo(
            wrench=wrench,
            cost=cost,
            cost_main=cost_main,
            max_violation=float(np.max(self._A @ f_A - b)),
            status=status,
            success=success,
            used_fallback=fallback,
        )
        return f_A
