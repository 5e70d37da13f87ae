"""Discrete inverted-pendulum model (DIPM) foot placement (paper Eqs 37-42), numpy only.

The COM of the robot, held at a constant height z_c by the posture controller, moves in each
horizontal plane like a linear inverted pendulum (LIPM) on the support foot p_g:

    pddot_c = omega^2 (p_c - p_g),  omega = sqrt(g / z_c)  [1/s].

Sampling once per step period T gives Eq 37; appending the support point as a state (the
landing point is chosen one step in advance) gives the augmented Eq 38,

    x(k+1) = A x(k) + B u(k),  x = [p_c, pdot_c, p_g],  u(k) = p_g(k+1) = p_g^ref,

and the landing point is chosen by the state feedback of Eq 39,

    u(k) = f . (x(k) - x^cmd(k)) + p_g^cmd(k+1),

so the tracking error obeys e(k+1) = (A + B f^T) e(k).

Erratum (checked in tests/test_pendulum.py): the gains printed as Eqs 40-42 are exactly -f, i.e.
they place the poles only with the feedback sign of Eq 39 flipped (u = -f_printed . e + ...);
with Eq 39 as printed they do not. Here f is derived by coefficient matching (see
``placement_gains``) for the sign of Eq 39 as printed.

Frames: all positions are horizontal coordinates of the world frame W (x forward, y left,
z up) [m]; the sagittal plane is x, the lateral plane is y. Step k is the support phase that
starts at the touchdown time t_k = t0 + k T; the support foot of step k is p_g(k).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_drake.model.dynamics import GRAVITY
from biped_drake.rotation import turn_xy

__all__ = [
    "FootPlacementPlanner",
    "PeriodicGait",
    "dipm_matrices",
    "dipm_step_matrices",
    "lipm_omega",
    "lipm_closed_form",
    "lipm_state",
    "placement_gains",
    "printed_gains",
]

# Reject pole placement when the (dimensionless) controllability matrix is this ill conditioned:
# the gains would then carry no significant digits in double precision.
_MAX_CONTROLLABILITY_COND = 1e12


# --------------------------------------------------------------------------------------------
# input validation
# --------------------------------------------------------------------------------------------


def _scalar(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """Return ``value`` as a finite float or raise ValueError naming ``name``."""
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be a real number, got a bool")
    if np.ndim(value) != 0:
        raise ValueError(f"{name} must be a scalar, got shape {np.shape(value)}")
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real number, got {value!r}") from exc
    if not np.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if positive and not x > 0.0:
        raise ValueError(f"{name} must be > 0, got {x}")
    if nonnegative and not x >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {x}")
    return x


def _array(name: str, value, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Return ``value`` as a finite float array (of ``shape`` if given) or raise ValueError."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real array, got {value!r}") from exc
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a}")
    return a


def _step_index(name: str, k) -> np.ndarray:
    """Return ``k`` as an int array of non-negative step indices or raise ValueError."""
    a = np.asarray(k)
    if a.dtype == bool or not np.issubdtype(a.dtype, np.integer):
        if not (np.issubdtype(a.dtype, np.floating) and np.all(np.isfinite(a))):
            raise ValueError(f"{name} must be an integer step index, got {k!r}")
        if not np.all(a == np.round(a)):
            raise ValueError(f"{name} must be an integer step index, got {k!r}")
    a = a.astype(np.int64)
    if np.any(a < 0):
        raise ValueError(f"{name} must be >= 0, got {k!r}")
    return a


# --------------------------------------------------------------------------------------------
# pendulum model
# --------------------------------------------------------------------------------------------


def lipm_omega(com_height: float, g: float = GRAVITY) -> float:
    """Return the LIPM natural frequency omega = sqrt(g / z_c) [1/s] for COM height z_c [m]."""
    z_c = _scalar("com_height", com_height, positive=True)
    g = _scalar("g", g, positive=True)
    return float(np.sqrt(g / z_c))


def _cosh_sinh(omega: float, T: float) -> tuple[float, float]:
    """Return (cosh(omega T), sinh(omega T)) after validating omega > 0, T > 0."""
    omega = _scalar("omega", omega, positive=True)
    T = _scalar("T", T, positive=True)
    with np.errstate(over="ignore"):
        c, s = float(np.cosh(omega * T)), float(np.sinh(omega * T))
    if not (np.isfinite(c) and np.isfinite(s)):
        raise ValueError(f"omega*T = {omega * T} overflows cosh/sinh")
    return c, s


def dipm_step_matrices(omega: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (A (2,2), B (2,)) of Eq 37, [p_c, pdot_c](k+1) = A [p_c, pdot_c](k) + B p_g(k)."""
    c, s = _cosh_sinh(omega, T)
    A = np.array([[c, s / omega], [omega * s, c]])  # Eq 37
    B = np.array([1.0 - c, -omega * s])
    return A, B


def dipm_matrices(omega: float, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (A (3,3), B (3,)) of Eq 38: state [p_c [m], pdot_c [m/s], p_g [m]], input p_g^ref."""
    A2, B2 = dipm_step_matrices(omega, T)
    A = np.zeros((3, 3))
    A[:2, :2] = A2  # Eq 38: the pendulum block of Eq 37 ...
    A[:2, 2] = B2  # ... driven by the current support point p_g(k)
    B = np.array([0.0, 0.0, 1.0])  # p_g(k+1) = p_g^ref(k): one step delay
    return A, B


def _characteristic_coefficients(poles) -> np.ndarray:
    """Return real [alpha2, alpha1, alpha0] of prod(z - pole) = z^3 + a2 z^2 + a1 z + a0."""
    try:
        p = np.asarray(poles, dtype=complex)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"poles must be 3 numbers, got {poles!r}") from exc
    if p.shape != (3,):
        raise ValueError(f"poles must have shape (3,), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"poles must be finite, got {poles!r}")
    # Complex poles must come in conjugate pairs: match each pole with a conjugate partner.
    scale = max(1.0, float(np.max(np.abs(p))))
    unmatched = list(p)
    while unmatched:
        z = unmatched.pop(0)
        if abs(z.imag) <= 1e-12 * scale:
            continue
        partner = [abs(w - np.conj(z)) for w in unmatched]
        if not partner or min(partner) > 1e-9 * scale:
            raise ValueError(f"poles must be real or complex-conjugate pairs, got {poles!r}")
        unmatched.pop(int(np.argmin(partner)))
    coefficients = np.poly(p)
    return np.real(coefficients[1:])


def _check_controllable(omega: float, T: float) -> None:
    """Raise ValueError when Eq 38 is (numerically) not controllable for this omega, T."""
    c, s = _cosh_sinh(omega, T)
    # Controllability matrix [B, AB, A^2 B] with the velocity row scaled by 1/omega
    # (dimensionless); det = 2 s (1 - c), zero only for omega T = 0.
    C = np.array(
        [
            [0.0, 1.0 - c, c - c * c - s * s],
            [0.0, -s, s * (1.0 - 2.0 * c)],
            [1.0, 0.0, 0.0],
        ]
    )
    cond = np.linalg.cond(C)
    if not np.isfinite(cond) or cond > _MAX_CONTROLLABILITY_COND:
        raise ValueError(
            f"Eq 38 is numerically uncontrollable for omega*T = {omega * T:g} "
            f"(controllability condition number {cond:.3g}); choose omega, T with "
            f"omega*T in a moderate range"
        )


def placement_gains(omega: float, T: float, poles=(0.3, 0.3, 0.3)) -> np.ndarray:
    """Return f (3,) [1, s, 1] so that A + B f^T of Eq 38 has characteristic poly prod(z - pole)."""
    omega = _scalar("omega", omega, positive=True)
    T = _scalar("T", T, positive=True)
    _check_controllable(omega, T)
    a2, a1, a0 = _characteristic_coefficients(poles)
    c, s = _cosh_sinh(omega, T)
    # det(zI - A - B f^T) = (z - f2)(z^2 - 2cz + 1) + omega s f1 (z - 1) + (c - 1) f0 (z + 1)
    #   = z^3 - (2c + f2) z^2 + (1 + 2c f2 + omega s f1 + (c-1) f0) z
    #     + (-f2 - omega s f1 + (c-1) f0).
    # Matching with z^3 + a2 z^2 + a1 z + a0 (replaces the printed Eqs 40-42, which are -f):
    f2 = -a2 - 2.0 * c
    f0 = (a0 + a1 - 1.0 - a2 - 2.0 * (1.0 - a2) * c + 4.0 * c * c) / (2.0 * (c - 1.0))
    f1 = (a1 - a0 - 1.0 + a2 + 2.0 * (1.0 + a2) * c + 4.0 * c * c) / (2.0 * omega * s)
    return np.array([f0, f1, f2])


def printed_gains(omega: float, T: float, poles=(0.3, 0.3, 0.3)) -> np.ndarray:
    """Return the gains (3,) [1, s, 1] as printed in Eqs 40-42 (erratum: they equal -f)."""
    omega = _scalar("omega", omega, positive=True)
    T = _scalar("T", T, positive=True)
    a2, a1, a0 = _characteristic_coefficients(poles)
    c, s = _cosh_sinh(omega, T)
    f0 = (1.0 - a0 - a1 + a2 + 2.0 * (1.0 - a2) * c - 4.0 * c * c) / (2.0 * (c - 1.0))  # Eq 40
    f1 = (1.0 + a0 - a1 - a2 - 2.0 * (1.0 + a2) * c - 4.0 * c * c) / (2.0 * omega * s)  # Eq 41
    f2 = a2 + 2.0 * c  # Eq 42
    return np.array([f0, f1, f2])


def lipm_state(p0, v0, p_g, omega: float, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return LIPM (p [m], pdot [m/s], pddot [m/s^2]) at times t [s] from p0, v0 on foot p_g."""
    p0 = _array("p0", p0)
    v0 = _array("v0", v0)
    p_g = _array("p_g", p_g)
    omega = _scalar("omega", omega, positive=True)
    t = _array("t", t)
    try:
        shape = np.broadcast_shapes(p0.shape, v0.shape, p_g.shape)
    except ValueError as exc:
        raise ValueError(
            f"p0 {p0.shape}, v0 {v0.shape}, p_g {p_g.shape} must broadcast together"
        ) from exc
    tt = t.reshape(t.shape + (1,) * len(shape))  # result shape: t.shape + shape
    return lipm_closed_form(p0, v0, p_g, omega, tt)


def lipm_closed_form(p0, v0, p_g, omega, t):
    """Return the LIPM (p [m], pdot [m/s], pddot [m/s^2]) at t [s] from p0, v0 on foot p_g,
    elementwise-broadcast numpy (no argument checks: the validated front end is lipm_state)."""
    ch, sh = np.cosh(omega * t), np.sinh(omega * t)
    e0 = p0 - p_g
    # Closed form of pddot = omega^2 (p - p_g) with constant p_g (the continuous Eq 37).
    e = e0 * ch + (v0 / omega) * sh
    return p_g + e, e0 * omega * sh + v0 * ch, omega * omega * e


# --------------------------------------------------------------------------------------------
# commanded periodic gait
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PeriodicGait:
    """Commanded periodic LIPM gait (the p^cmd of Eq 39) walking along world x.

    Sagittal orbit: each step the support foot advances by L = v T and the COM passes it
    symmetrically, from p_g - L/2 to p_g + L/2, with the same speed at both touchdowns,
    pdot_cx^cmd = (omega L / 2) coth(omega T / 2); so p_cx^cmd(k) = x0 + k L and
    p_gx^cmd(k) = x0 + k L + L/2 (average speed L / T = v).

    Lateral orbit (period 2T): the support foot alternates at y_center + sigma_k w/2
    (sigma = +1 left, -1 right); at each touchdown the COM crosses the center line,
    p_cy^cmd(k) = y_center, moving toward the new support foot with
    pdot_cy^cmd(k) = sigma_k (w/2) omega tanh(omega T / 2), and returns to the center line at
    the next touchdown with the mirrored velocity.

    Both orbits satisfy Eq 37 exactly with p_g = p_g^cmd.  Step k starts at t_k = t0 + k T.
    Units: omega [1/s], T [s], velocity [m/s], step_width, x0, y_center [m], t0 [s].
    """

    omega: float
    T: float
    velocity: float = 0.0
    step_width: float = 0.0
    first_support: str = "right"
    x0: float = 0.0
    y_center: float = 0.0
    t0: float = 0.0
    _sigma0: int = field(init=False, repr=False)

    def __post_init__(self):
        for name, kwargs in (
            ("omega", {"positive": True}),
            ("T", {"positive": True}),
            ("velocity", {}),
            ("step_width", {"nonnegative": True}),
            ("x0", {}),
            ("y_center", {}),
            ("t0", {}),
        ):
            object.__setattr__(self, name, _scalar(name, getattr(self, name), **kwargs))
        _cosh_sinh(self.omega, self.T)
        if self.first_support not in ("right", "left"):
            raise ValueError(f"first_support must be 'right' or 'left', got {self.first_support!r}")
        object.__setattr__(self, "_sigma0", 1 if self.first_support == "left" else -1)

    @property
    def step_length(self) -> float:
        """Return the commanded step length L = v T [m] along world x."""
        return self.velocity * self.T

    def support_sign(self, k) -> np.ndarray:
        """Return sigma_k (ints shaped like k): +1 if the left foot supports step k, -1 if right."""
        k = _step_index("k", k)
        return self._sigma0 * (1 - 2 * (k % 2))

    def sagittal(self, k) -> np.ndarray:
        """Return [p_cx [m], pdot_cx [m/s], p_gx [m]] (k.shape + (3,)) commanded at t_k, world x."""
        k = _step_index("k", k)
        L = self.step_length
        half = 0.5 * self.omega * self.T
        v_touch = 0.5 * self.omega * L / np.tanh(half)  # periodic-orbit touchdown speed
        p_c = self.x0 + k * L
        return np.stack([p_c, np.full(k.shape, v_touch), p_c + 0.5 * L], axis=-1)

    def lateral(self, k) -> np.ndarray:
        """Return [p_cy [m], pdot_cy [m/s], p_gy [m]] (k.shape + (3,)) commanded at t_k, world y."""
        sigma = self.support_sign(k)
        w2 = 0.5 * self.step_width
        v_touch = sigma * w2 * self.omega * np.tanh(0.5 * self.omega * self.T)
        p_c = np.full(sigma.shape, self.y_center)
        return np.stack([p_c, v_touch, self.y_center + sigma * w2], axis=-1).astype(float)

    def touchdown_time(self, k) -> np.ndarray:
        """Return t_k = t0 + k T [s], the start of step k."""
        return self.t0 + _step_index("k", k) * self.T

    def reference(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the commanded world-xy COM (p [m], pdot [m/s], pddot [m/s^2]) (..., 2).

        Defined for t >= t0 - T (step -1 is the orbit extended one step back).
        """
        t = _array("t", t)
        if np.any(t < self.t0 - self.T):
            raise ValueError(f"t must be >= t0 - T = {self.t0 - self.T}, got {t}")
        k = np.floor((t - self.t0) / self.T).astype(np.int64)
        tau = t - self.t0 - k * self.T
        # Step -1 (the orbit extended one step back, for joining it before walking): the
        # lateral orbit has period 2 steps, the sagittal one advances L per step.
        sx, sy = self.sagittal(k + 2), self.lateral(k + 2)
        sx = sx - np.array([2.0 * self.step_length, 0.0, 2.0 * self.step_length])
        p0 = np.stack([sx[..., 0], sy[..., 0]], axis=-1)
        v0 = np.stack([sx[..., 1], sy[..., 1]], axis=-1)
        pg = np.stack([sx[..., 2], sy[..., 2]], axis=-1)
        return lipm_closed_form(p0, v0, pg, self.omega, tau[..., None])


@dataclass(frozen=True)
class RampedGait(PeriodicGait):
    """PeriodicGait whose speed ramps up over the first steps, as an exact DIPM trajectory.

    The touchdown speed of step k (k >= -1) is u_k = r_k u* with r_k = min(1, (k + 2) /
    (ramp_steps + 1)) and u* = (omega L / 2) coth(omega T / 2) the periodic orbit's (L = v T).
    Each foothold is chosen so that Eq 37 carries step k's touchdown state exactly to step
    k+1's: with c = cosh(omega T), s = sinh(omega T), the pendulum gives
    u_{k+1} = c u_k - omega s (p_g - p_c), so p_g(k) = p_c(k) + (c u_k - u_{k+1}) / (omega s).
    Once r = 1 this is the periodic orbit (foothold L/2 ahead). So the command sequence never
    disturbs the DIPM feedback, which reacts strongly to inconsistent commands. p_cx(0) = x0.
    The lateral orbit is PeriodicGait's. ramp_steps = 0 gives PeriodicGait.
    """

    ramp_steps: int = 0

    def __post_init__(self):
        super().__post_init__()
        n = self.ramp_steps
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"ramp_steps must be an integer >= 0, got {n!r}")
        c, s = _cosh_sinh(self.omega, self.T)
        L = self.velocity * self.T
        u_star = 0.5 * self.omega * L / np.tanh(0.5 * self.omega * self.T)
        ks = np.arange(-1, n + 1)
        u = u_star * np.minimum(1.0, (ks + 2.0) / (n + 1.0))
        rows = np.zeros((ks.size, 3))  # [p_c, u, p_g] for k = -1 .. n
        p_c = 0.0
        for i in range(ks.size):
            u_next = u[i + 1] if i + 1 < ks.size else u_star
            p_g = p_c + (c * u[i] - u_next) / (self.omega * s)
            rows[i] = (p_c, u[i], p_g)
            p_c = c * p_c + s / self.omega * u[i] + (1.0 - c) * p_g  # Eq 37
        rows[:, [0, 2]] += self.x0 - rows[1, 0]  # p_c(0) = x0
        object.__setattr__(self, "_table", rows)

    def _sagittal_any(self, k) -> np.ndarray:
        k = np.asarray(k, dtype=np.int64)
        n = self.ramp_steps
        table = self._table
        L = self.velocity * self.T
        inside = table[np.clip(k, -1, n) + 1]
        beyond = np.maximum(k - n, 0)[..., None] * np.array([L, 0.0, L])
        return inside + beyond

    def sagittal(self, k) -> np.ndarray:
        """Return [p_cx [m], pdot_cx [m/s], p_gx [m]] (k.shape + (3,)) commanded at t_k, world x."""
        return self._sagittal_any(_step_index("k", k))

    def reference(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the commanded world-xy COM (p, pdot, pddot) (..., 2) at t >= t0 - T."""
        t = _array("t", t)
        if np.any(t < self.t0 - self.T):
            raise ValueError(f"t must be >= t0 - T = {self.t0 - self.T}, got {t}")
        k = np.floor((t - self.t0) / self.T).astype(np.int64)
        tau = t - self.t0 - k * self.T
        sx, sy = self._sagittal_any(k), self.lateral(k + 2)
        p0 = np.stack([sx[..., 0], sy[..., 0]], axis=-1)
        v0 = np.stack([sx[..., 1], sy[..., 1]], axis=-1)
        pg = np.stack([sx[..., 2], sy[..., 2]], axis=-1)
        return lipm_closed_form(p0, v0, pg, self.omega, tau[..., None])


# --------------------------------------------------------------------------------------------
# foot placement planner
# --------------------------------------------------------------------------------------------


class FootPlacementPlanner:
    """DIPM landing-point planner (Eq 39) in both horizontal planes of the world frame.

    At the start of step k (touchdown time t_k) ``next_landing`` takes the measured COM
    position/velocity and the current support foot and returns the landing point of the
    swing foot, which becomes the support point of step k+1 at t_k + T (Eq 38's one step
    delay: the swing foot moves during step k toward this point).

    Optional clamp, applied after the feedback, relative to the current support foot p_g:
    ``max_step_length`` [m] bounds |x_land - p_gx|; ``lateral_width`` = (min, max) [m] bounds
    the signed lateral distance sigma_{k+1} (y_land - p_gy) from the support foot toward the
    landing foot's own side (min > 0 keeps the feet from crossing).  ``None`` = no clamp.  A
    clamp makes the loop nonlinear; the pole placement holds only while it is inactive.
    """

    def __init__(
        self,
        gait: PeriodicGait,
        poles=(0.3, 0.3, 0.3),
        lateral_poles=None,
        max_step_length: float | None = None,
        lateral_width: tuple[float, float] | None = None,
    ):
        # a PeriodicGait (the paper's straight walk) or a steered one (control.steering:
        # its clamps act in the heading frame of the landing step)
        self._steered = not isinstance(gait, PeriodicGait)
        if self._steered and not hasattr(gait, "step_heading"):
            raise ValueError(
                f"gait must be a PeriodicGait or SteeredGait, got {type(gait).__name__}"
            )
        self.gait = gait
        self.omega = gait.omega  # [1/s]
        self.T = gait.T  # [s]
        self.A, self.B = dipm_matrices(self.omega, self.T)
        gx = placement_gains(self.omega, self.T, poles)
        gy = placement_gains(self.omega, self.T, poles if lateral_poles is None else lateral_poles)
        self.gains = np.stack([gx, gy])  # (2, 3): rows sagittal x, lateral y; [1, s, 1]
        if max_step_length is not None:
            max_step_length = _scalar("max_step_length", max_step_length, positive=True)
        self.max_step_length = max_step_length
        if lateral_width is not None:
            lw = _array("lateral_width", lateral_width, (2,))
            if not lw[0] <= lw[1]:
                raise ValueError(f"lateral_width must be (min, max) with min <= max, got {lw}")
            lateral_width = (float(lw[0]), float(lw[1]))
        self.lateral_width = lateral_width

    def command(self, k) -> np.ndarray:
        """Return the commanded DIPM states (2, 3) at t_k: rows x, y of [p_c, pdot_c, p_g]."""
        return np.stack([self.gait.sagittal(k), self.gait.lateral(k)])

    def predict(self, p_c, pdot_c, p_g, u) -> np.ndarray:
        """Return Eq 38's next DIPM state (2, 3) [p_c, pdot_c, p_g] per plane (rows x, y)."""
        x = np.stack([_array("p_c", p_c, (2,)), _array("pdot_c", pdot_c, (2,)),
                      _array("p_g", p_g, (2,))], axis=-1)  # fmt: skip
        return x @ self.A.T + np.outer(_array("u", u, (2,)), self.B)

    def compensation(self, w_hat) -> np.ndarray:
        """Return input offsets (2,) [m] that cancel a constant step disturbance's COM error.

        With x(k+1) = A x(k) + B u(k) + w and the Eq 39 feedback, a constant w leaves the
        steady error e = (I - A_cl)^-1 (B u_d + w); u_d = -(M w)_0 / (M B)_0 with
        M = (I - A_cl)^-1 makes its COM-position component zero (per plane). Extension of
        the paper (its DIPM has no integral action): w_hat is estimated by the caller from
        the one-step prediction residuals (`predict`).
        """
        w_hat = _array("w_hat", w_hat, (2, 3))
        out = np.zeros(2)
        for i in range(2):
            A_cl = self.A + np.outer(self.B, self.gains[i])
            M = np.linalg.inv(np.eye(3) - A_cl)
            out[i] = -(M @ w_hat[i])[0] / (M @ self.B)[0]
        return out

    def next_landing(self, k, p_c, pdot_c, p_g, offset=(0.0, 0.0)) -> np.ndarray:
        """Return the world-xy landing point (2,) [m] that becomes the support point of step k+1.

        offset (2,) [m] is added before the clamp (e.g. `compensation`'s u_d).
        """
        k = int(_step_index("k", k))
        p_c = _array("p_c", p_c, (2,))
        pdot_c = _array("pdot_c", pdot_c, (2,))
        p_g = _array("p_g", p_g, (2,))
        x = np.stack([p_c, pdot_c, p_g], axis=-1)  # (2, 3): rows x, y
        # Eq 39: p_g^ref = f . (x(k) - x^cmd(k)) + p_g^cmd(k+1), in each plane.
        u = np.sum(self.gains * (x - self.command(k)), axis=-1) + self.command(k + 1)[:, 2]
        u = u + _array("offset", offset, (2,))
        if self._steered:  # the clamps in the heading frame at the landing
            return self._clamp_heading(k, u, p_g)
        if self.max_step_length is not None:
            u[0] = p_g[0] + np.clip(u[0] - p_g[0], -self.max_step_length, self.max_step_length)
        if self.lateral_width is not None:
            sigma = int(self.gait.support_sign(k + 1))
            d = np.clip(sigma * (u[1] - p_g[1]), *self.lateral_width)
            u[1] = p_g[1] + sigma * d
        return u

    def _clamp_heading(self, k: int, u: np.ndarray, p_g: np.ndarray) -> np.ndarray:
        """Return the landing point u (2,) [m], W, with next_landing's clamps applied in the
        heading frame of step k + 1 (a steered gait: `control.steering`)."""
        psi = self.gait.step_heading(k + 1)
        dx, dy = turn_xy(u - p_g, -psi)  # the landing's heading frame
        if self.max_step_length is not None:
            dx = float(np.clip(dx, -self.max_step_length, self.max_step_length))
        if self.lateral_width is not None:
            sigma = int(self.gait.support_sign(k + 1))
            dy = sigma * float(np.clip(sigma * dy, *self.lateral_width))
        return p_g + turn_xy((dx, dy), psi)
