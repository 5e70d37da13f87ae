"""Posture feedback of Fujimoto & Kawamura (1998), Eq 16: the ideal external wrench u_E*.

``posture_feedback`` turns the COM and body-attitude errors into u_E* = [force on the COM;
moment about the COM], both in world, with the nominal inertia H_n
(``nominal_inertia_matrix``) and the gravity bias b_n (``gravity_bias``). The foot-wrench QP
that distributes u_E* to the feet (Eqs 17-36) is `biped_drake.control.foot_wrench_qp`.
``yield_to_step`` moves the COM target toward the measured COM along the walk's sagittal
axis while a step answers a push (extension, `posture.push_yield`).

It runs once per control period of the walk, so its arithmetic is one compiled kernel
(``biped_drake._jit.kernel``) behind cheap input checks. The input checks here
(``_vector``, ``_scalar``, ``_fast_array``, ``_all_finite``) are shared with the QP.

Imports: numpy, math, biped_drake (`_jit`, `rotation`, `model.dynamics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped_drake._jit import kernel
from biped_drake.model.dynamics import GRAVITY
from biped_drake.rotation import ROTATION_TOL, check_rotation, is_rotation, rotation_log_into

__all__ = [
    "GRAVITY_W",
    "PostureGains",
    "gravity_bias",
    "nominal_inertia_matrix",
    "posture_feedback",
    "yield_to_step",
]

GRAVITY_W = (0.0, 0.0, -GRAVITY)  # [m/s^2], gravity in world

_ZERO3 = (0.0, 0.0, 0.0)  # the default reference velocities/accelerations (one shared object)
_ZERO3_ARRAY = np.zeros(3)
_GRAVITY_ARRAY = np.array(GRAVITY_W)
for _a in (_ZERO3_ARRAY, _GRAVITY_ARRAY):
    _a.setflags(write=False)

# Names that moved to foot_wrench_qp; ``from biped_drake.control.posture import X`` still works.
_MOVED = frozenset(
    ("FOOT_HALF_LENGTH", "FOOT_HALF_WIDTH", "FootWrenchInfo", "FootWrenchQP",
     "foot_constraint_matrix", "wrench_about_com", "wrench_map")
)  # fmt: skip


def __getattr__(name: str):
    """Return a name that moved to `biped_drake.control.foot_wrench_qp` (PEP 562)."""
    if name in _MOVED:
        from biped_drake.control import foot_wrench_qp

        return getattr(foot_wrench_qp, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# ----------------------------------------------------------------------------------------------
# Input checking (shared with foot_wrench_qp)
# ----------------------------------------------------------------------------------------------


def _vector(name: str, value, n: int) -> np.ndarray:
    """Return value as a finite float (n,) array or raise ValueError naming the argument."""
    a = np.asarray(value, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} must be finite, got {a}")
    return a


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
def _all_finite(a) -> bool:  # pragma: no cover - compiled
    """Return True if every entry of the array a is finite."""
    for x in a.flat:
        if not math.isfinite(x):
            return False
    return True


# ----------------------------------------------------------------------------------------------
# Eq 16: state feedback for the ideal external wrench
# ----------------------------------------------------------------------------------------------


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
        if not (is_rotation(R, ROTATION_TOL) and is_rotation(R_ref, ROTATION_TOL)):
            return False
    E = np.empty((3, 3))  # R_ref R^T
    for i in range(3):
        for j in range(3):
            E[i, j] = R_ref[i, 0] * R[j, 0] + R_ref[i, 1] * R[j, 1] + R_ref[i, 2] * R[j, 2]
    e_R = np.empty(3)  # [rad], world frame
    rotation_log_into(E, e_R)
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
    R = np.ascontiguousarray(check_rotation("R_WB", R_WB))
    p_ref = np.ascontiguousarray(_vector("p_WCm_ref", p_WCm_ref, 3))
    v_ref = np.ascontiguousarray(_vector("v_WCm_ref", v_WCm_ref, 3))
    a_ref = np.ascontiguousarray(_vector("a_WCm_ref", a_WCm_ref, 3))
    R_ref = np.ascontiguousarray(check_rotation("R_WB_ref", R_WB_ref))
    w_ref = np.ascontiguousarray(_vector("w_WB_ref", w_WB_ref, 3))
    alpha_ref = np.ascontiguousarray(_vector("alpha_WB_ref", alpha_WB_ref, 3))
    inertia_a = np.ascontiguousarray(_vector("inertia", inertia, 3))
    g_a = np.ascontiguousarray(_vector("g_W", g_W, 3))
    _posture_kernel(
        p, v, R, w, p_ref, v_ref, a_ref, R_ref, w_ref, alpha_ref, gains.kp_com, gains.kd_com,
        gains.kp_rot, gains.kd_rot, float(mass), inertia_a, g_a, False, out,
    )  # fmt: skip
    return out


def yield_to_step(p_ref, v_ref, p_c, v_c, heading: float, fraction: float):
    """Return the COM target (p [m], v [m/s]) (3,) each in W moved toward the measured COM
    (p_c, v_c) by `fraction` in [0, 1] of the error along the horizontal axis at yaw
    `heading` [rad] about world z: Eq 16's COM feedback along that axis scaled by
    1 - fraction, the other axes unchanged.

    Why (extension, `posture.push_yield`): after a push the target is still the pendulum
    from the step's touchdown, and in single support the COM force that would bring the COM
    back onto it acts at the sole, ~0.46 m below the COM: its moment tips the body (a 14 N s
    push backward at mid-swing leant it back past 30 deg while the COM was 2.7 cm behind the
    target). The step adjustment answers the push by the landing point; the posture
    controller then gives up part of the sagittal error instead of the body's attitude.
    """
    a = np.array([math.cos(heading), math.sin(heading), 0.0])
    f = float(fraction)
    p = np.array(p_ref, dtype=float)
    v = np.array(v_ref, dtype=float)
    p += f * float(a @ (np.asarray(p_c, float) - p)) * a
    v += f * float(a @ (np.asarray(v_c, float) - v)) * a
    return p, v
