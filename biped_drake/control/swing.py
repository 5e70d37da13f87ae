"""The swing-foot trajectory (paper Eqs 43-44): one compiled kernel, validated front ends.

The free foot moves from its lift-off point p_0 to its landing point p_1 over the swing
phase m = t / T_sw in [0, 1] with a cosine blend, and rises by a cosine bump:

    p(m) = p_0 + s(m) (p_1 - p_0),  s(m) = (1 - cos(pi m)) / 2                     (Eq 43)
    p_z(m) += h (1 - cos(2 pi m)) / 2                                             (Eq 44)

(the OCR of Eq 44 writes p_gx for what is the swing height). Position, velocity (d/dt =
(d/dm) / T_sw) and acceleration are zero-velocity at both ends and continuous.

- `swing_kernel`: the arithmetic, compiled, for one phase (the leg controller's hot path
  through `swing_reference`, which also takes a moving landing point) or many;
- `swing_position`, `swing_velocity`, `swing_acceleration`: validated, vectorized over m.

Frames: world W [m]. Imports: numpy, math, biped_drake._jit.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel

__all__ = [
    "CLEARANCE_PHASES",
    "LANDING_PRESS",
    "PRESS_DROP",
    "clearance_phase",
    "clearance_swing",
    "cosine_blend",
    "swing_acceleration",
    "swing_kernel",
    "swing_position",
    "swing_reference",
    "swing_velocity",
]


@kernel
def swing_kernel(p0, p1, height, m, duration, out) -> None:  # pragma: no cover - compiled
    """Write [p [m], v [m/s], a [m/s^2]] (3, 3) of Eqs 43-44 at each phase m (n,) into out
    (n, 3, 3), world frame; duration T_sw [s] > 0. No argument checks."""
    for j in range(m.shape[0]):
        a, b = math.pi * m[j], 2.0 * math.pi * m[j]
        s, lift = (1.0 - math.cos(a)) / 2.0, height * (1.0 - math.cos(b)) / 2.0
        ds, dlift = math.pi / 2.0 * math.sin(a), height * math.pi * math.sin(b)
        dds, ddlift = math.pi**2 / 2.0 * math.cos(a), height * 2.0 * math.pi**2 * math.cos(b)
        for i in range(3):
            d = p1[i] - p0[i]
            out[j, 0, i] = p0[i] + s * d
            out[j, 1, i] = ds * d
            out[j, 2, i] = dds * d
        out[j, 0, 2] += lift
        out[j, 1, 2] += dlift
        out[j, 2, 2] += ddlift
        for i in range(3):
            out[j, 1, i] /= duration
            out[j, 2, i] /= duration * duration


def cosine_blend(m: float) -> tuple[float, float]:
    """Return (s, ds/dm) of Eq 43's blend s(m) = (1 - cos(pi m)) / 2 at the phase m."""
    a = math.pi * float(m)
    return 0.5 * (1.0 - math.cos(a)), 0.5 * math.pi * math.sin(a)


def swing_reference(p_start, p_end, height: float, m: float, duration: float, p_end_rate=None):
    """Return the swing foot's (position [m], velocity [m/s]) (3,) each in W at phase m.

    p_end_rate (2,) or (3,) [m/s], W: the landing point's velocity when a step adjustment
    moves it; the velocity is then the time derivative of Eq 43 with p_1 = p_1(t), i.e.
    plus s(m) dp_1/dt (the reference stays consistent with its own position, so the joint
    servo does not lag behind a moving target). The leg controller's per-tick call: no
    argument checks (the schedule gives m in [0, 1], the plan the end points).
    """
    out = np.empty((1, 3, 3))
    swing_kernel(p_start, p_end, float(height), np.array([float(m)]), float(duration), out)
    p, v = out[0, 0], out[0, 1]
    if p_end_rate is not None:
        r = np.asarray(p_end_rate, float)
        v[: r.shape[0]] += cosine_blend(m)[0] * r  # s(m) dp_1/dt
    return p, v


def _finite_vector(name: str, value) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector [m], got {value!r}")
    return a


def _swing(p_start, p_end, height, m, duration) -> tuple[np.ndarray, tuple]:
    """Validate and evaluate; return ((n, 3, 3) states, the leading shape of m)."""
    p0, p1 = _finite_vector("p_start", p_start), _finite_vector("p_end", p_end)
    h = float(height)
    if not (math.isfinite(h) and h >= 0.0):
        raise ValueError(f"height must be finite and >= 0 [m], got {height!r}")
    T = float(duration)
    if not (math.isfinite(T) and T > 0.0):
        raise ValueError(f"duration must be finite and > 0 [s], got {duration!r}")
    mm = np.asarray(m, dtype=float)
    if mm.ndim > 1:
        raise ValueError(f"phase m must be a scalar or a 1-D array, got shape {mm.shape}")
    if not np.all(np.isfinite(mm)) or np.any((mm < 0.0) | (mm > 1.0)):
        raise ValueError(f"phase m must lie in [0, 1], got {m!r}")
    flat = np.ascontiguousarray(mm.reshape(-1))
    out = np.empty((flat.shape[0], 3, 3))
    swing_kernel(p0, p1, h, flat, T, out)
    return out, mm.shape


def swing_position(p_start, p_end, height: float, m) -> np.ndarray:
    """Return the world swing-foot position [m] (3,) (or m.shape + (3,)) at phase m in [0, 1]."""
    out, shape = _swing(p_start, p_end, height, m, 1.0)
    return out[:, 0].reshape(shape + (3,))


def swing_velocity(p_start, p_end, height: float, m, duration: float) -> np.ndarray:
    """Return the world swing-foot velocity [m/s] (3,) at phase m = t / duration, duration [s]."""
    out, shape = _swing(p_start, p_end, height, m, duration)
    return out[:, 1].reshape(shape + (3,))


def swing_acceleration(p_start, p_end, height: float, m, duration: float) -> np.ndarray:
    """Return the world swing-foot acceleration [m/s^2] (3,) at phase m = t / duration [s]."""
    out, shape = _swing(p_start, p_end, height, m, duration)
    return out[:, 2].reshape(shape + (3,))


EXTENSION_RISE = 0.02  # [s] time constant of the extension's start (its speed from 0)


def swing_extension(late: float, speed: float) -> tuple[float, float]:
    """Return (depth [m], rate [m/s]) of the swing foot below its landing point `late` s
    after the swing's nominal end (touchdown by contact, the ground lower than expected):
    d = speed tau^2 / (tau + tau_r), starting at rest (d = d' = 0 at tau = 0) and tending to
    `speed` [m/s] (tau_r = EXTENSION_RISE)."""
    tau = max(float(late), 0.0)
    r = EXTENSION_RISE
    return speed * tau * tau / (tau + r), speed * tau * (tau + 2.0 * r) / (tau + r) ** 2


# Phases of the clearance swing (known terrain): the rise ends, the horizontal move starts
# and ends, the descent starts (fractions of the swing).
CLEARANCE_PHASES = (0.35, 0.1, 0.9, 0.65)
# [m] After a change of height of more than PRESS_DROP (a stair down or up), the clearance
# swing's descent ends LANDING_PRESS below the landing point, so that the sole is on the
# ground at the nominal touchdown, pressed there by the joint servo. Without it a sole that
# scuffed the tread early (a 14 cm descent in 0.16 s down a stair) hovered 2-3 mm above it
# when its force control began, turned in the air under the ankle torque and landed on a
# corner. On every landing it felled the walks into a 1 cm hole and over 1.5 cm tiles
# (docs/decisions.md, "Centre of pressure in the load transfer").
LANDING_PRESS = 0.004
PRESS_DROP = 0.05


def _quintic_step(r: float) -> tuple[float, float]:
    """Return (S, dS/dr) of S(r) = 10 r^3 - 15 r^4 + 6 r^5 for r clipped to [0, 1]."""
    r = min(max(r, 0.0), 1.0)
    return r * r * r * (10.0 + r * (-15.0 + 6.0 * r)), 30.0 * r * r * (1.0 - r) ** 2


def clearance_phase(m: float) -> tuple[float, float]:
    """Return (s, ds/dm) of the clearance swing's horizontal progress at phase m in [0, 1]
    (the sole turns onto its landing's slope along it)."""
    _, x0, x1, _ = CLEARANCE_PHASES
    s, ds = _quintic_step((m - x0) / (x1 - x0))
    return s, ds / (x1 - x0)


def clearance_swing(
    p_start, p_end, top: float, m: float, duration: float, p_end_rate=None, press=LANDING_PRESS
):
    """Return the swing foot's (position [m], velocity [m/s]) (3,) each in W at phase m of a
    swing over known ground (extension of Eqs 43-44): the foot rises to the height top [m]
    (the highest ground under its path plus the swing height), moves across while up, and
    descends onto p_end, or press [m] below it when p_end is more than PRESS_DROP below or
    above p_start; each part a quintic step (zero speed and acceleration at its ends) over
    CLEARANCE_PHASES. p_end_rate (2,) [m/s]: the landing point's velocity (a step
    adjustment), as in `swing_reference`."""
    up, x0, x1, down = CLEARANCE_PHASES
    p0, p1 = np.asarray(p_start, float), np.array(p_end, dtype=float)
    if abs(p0[2] - p1[2]) > PRESS_DROP:
        p1[2] -= press
    s, ds = _quintic_step((m - x0) / (x1 - x0))
    p = p0 + s * (p1 - p0)
    v = ds / (x1 - x0) * (p1 - p0)
    if m < down:
        r, dr = _quintic_step(m / up)
        p[2], v[2] = p0[2] + r * (top - p0[2]), dr / up * (top - p0[2])
    else:
        r, dr = _quintic_step((m - down) / (1.0 - down))
        p[2], v[2] = top + r * (p1[2] - top), dr / (1.0 - down) * (p1[2] - top)
    v /= duration
    if p_end_rate is not None:
        rate = np.asarray(p_end_rate, float)
        v[: rate.shape[0]] += s * rate
    return p, v
