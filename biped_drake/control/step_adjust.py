"""Step adjustment: the swing foot's landing point re-solved from the current state (capture point).

The paper's DIPM (Eq 39) places each foot once, at the step's touchdown, from the COM state
then; a push during the swing is answered one step later. Here the landing point is
re-solved at every control tick until touchdown. In the linear inverted pendulum about the
stance foot p_st (Eq 37's continuous form) the capture point xi = p_c + pdot_c / omega
diverges from it, xi(t_td) = p_st + (xi(t) - p_st) e^(omega tau), tau = t_td - t; the
posture controller's target (the LIPM from the touchdown state) obeys the same law. So a
COM disturbance since the touchdown shows at touchdown as the capture-point error

    delta = (xi(t) - xi_plan(t)) e^(omega tau)                                   (1)

and landing the foot at the DIPM's point u plus delta puts the capture point where the plan
had it relative to the new stance foot: the next step starts as planned, shifted by delta
(the capture-point rule; IHMC's ICP step adjustment with weight 1 on the footstep). Errors
within a deadband (`gait.adjust_deadband`, 1 mm: about the posture controller's tracking
error of an undisturbed step; the lateral capture point passes only ~8 mm inside the
stance foot, so a larger one leaves small pushes unanswered) are left to the DIPM.

The landing point is kept inside the swing leg's reach relative to the stance foot:
|x - x_st| <= max_step_length and sigma (y - y_st) in [w_min, w_max] (sigma: +1 when the
landing foot is the left one). w_min, the soles' width plus a clearance
(`walking.setup.min_step_width`), keeps the soles apart at the landing and along the swing
(whose y moves monotonically from lift-off to landing): a push toward the stance leg is
answered in two steps (this one as far inward as the soles allow, the next, by the other
leg, outward) rather than by a crossover step, which needs collision-free swing paths
around the stance leg and its foot. Its change per control period is bounded by the swing
foot's speed, so the swing trajectory (Eqs 43-44 toward the moving landing point) stays
continuous.

Frames: world W, horizontal (x, y) [m, m/s]. Imports: numpy, math.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped_drake.rotation import turn_xy

__all__ = [
    "PUSHED_STEP",
    "StepLimits",
    "answers_push",
    "adjusted_landing",
    "capture_point",
    "filtered_landing",
    "is_lateral",
    "landing_error",
]

PUSHED_STEP = 0.01  # [m] a step whose landing point moved by more than this answers a push


def answers_push(moved) -> bool:
    """Return True when the step adjustment's move of a landing point, moved (2,) [m] in W,
    answers a push (|moved| > PUSHED_STEP)."""
    return float(np.hypot(moved[0], moved[1])) > PUSHED_STEP


def is_lateral(d, heading: float) -> bool:
    """Return True when a horizontal vector d (2,+) in W points more sideways than along the
    heading [rad] (the walk's x axis turned by heading about z)."""
    c, s = math.cos(heading), math.sin(heading)
    return abs(-s * d[0] + c * d[1]) > abs(c * d[0] + s * d[1])


@dataclass(frozen=True)
class StepLimits:
    """The reach of the swing foot relative to the stance foot and its largest speed.

    max_step_length [m] > 0 bounds |x_land - x_st|; lateral_width (w_min, w_max) [m],
    0 <= w_min <= w_max, the signed lateral distance sigma (y_land - y_st);
    max_foot_speed [m/s] > 0 bounds the landing point's change per second.
    """

    max_step_length: float
    lateral_width: tuple[float, float]
    max_foot_speed: float

    def __post_init__(self):
        L, (lo, hi), v = self.max_step_length, self.lateral_width, self.max_foot_speed
        for name, value in (("max_step_length", L), ("max_foot_speed", v)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
            raise ValueError(f"lateral_width must be (w_min, w_max), 0 <= w_min <= w_max, got "
                             f"{self.lateral_width!r}")  # fmt: skip


def capture_point(p_c, pdot_c, omega: float) -> np.ndarray:
    """Return the capture point xi = p_c + pdot_c / omega (2,) [m] in W (xy)."""
    return np.asarray(p_c, float)[:2] + np.asarray(pdot_c, float)[:2] / float(omega)


def landing_error(xi, xi_plan, omega: float, tau: float, deadband: float = 0.0) -> np.ndarray:
    """Return delta (2,) [m] of Eq (1): the capture-point error e = xi - xi_plan (W, xy)
    carried to the touchdown tau >= 0 s ahead by the pendulum about the stance foot, through
    a radial deadband d [m] >= 0: zero for |e| <= d, else e (1 - d^2 / |e|^2) (continuous;
    within d^2 / |e| of e, so a push gets nearly all of Eq (1), not e minus d)."""
    tau = max(float(tau), 0.0)
    e = (np.asarray(xi, float) - np.asarray(xi_plan, float)) * math.exp(float(omega) * tau)
    n2 = float(e[0] * e[0] + e[1] * e[1])
    d2 = float(deadband) ** 2
    if n2 <= d2:
        return np.zeros(2)
    return e * (1.0 - d2 / n2)


def adjusted_landing(nominal, delta, stance, sigma: int, limits: StepLimits, previous, dt: float,
                     heading: float = 0.0):  # fmt: skip
    """Return the landing point (2,) [m] in W: nominal + delta, inside the reach of `limits`
    relative to the stance foot (xy; in the heading frame, W turned by heading [rad] about
    z), moved from previous by at most max_foot_speed * dt."""
    p = np.asarray(nominal, float)[:2] + np.asarray(delta, float)[:2]
    st = np.asarray(stance, float)[:2]
    x, y = turn_xy(p - st, -heading)  # the reach's frame
    L = limits.max_step_length
    x = min(max(x, -L), L)
    lo, hi = limits.lateral_width
    y = sigma * min(max(sigma * y, lo), hi)
    p = st + turn_xy((x, y), heading)
    prev = np.asarray(previous, float)[:2]
    step = p - prev
    norm = math.hypot(step[0], step[1])
    reach = limits.max_foot_speed * max(float(dt), 0.0)
    if norm > reach:
        p = prev + step * (reach / norm)
    return p


def filtered_landing(previous, target, dt: float, time_constant: float) -> np.ndarray:
    """Return the landing point (2,) [m] in W moved from previous toward target by a
    first-order low-pass of time constant tau [s] >= 0 sampled every dt [s]:
    previous + dt / (tau + dt) (target - previous); tau = 0 returns target.

    Why: Eq (1) carries the capture-point error to the touchdown by e^(omega tau), up to ~8x
    at mid-swing, so the COM velocity's tick-to-tick noise on uneven ground (impacts, a
    sliding sole) reaches the landing point amplified; unfiltered it jittered by +-8 mm per
    control period on a 5 deg side slope, at the foot's speed bound.
    """
    prev = np.asarray(previous, float)[:2]
    goal = np.asarray(target, float)[:2]
    if time_constant <= 0.0:
        return goal.copy()
    return prev + (dt / (time_constant + dt)) * (goal - prev)
