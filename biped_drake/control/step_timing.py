"""Step timing adaptation: the swing in progress shortened or lengthened when its landing
point is out of the swing foot's reach (issue "Recover", item 2).

The step adjustment (`control.step_adjust`) lands the swing foot at the DIPM's point u plus
the capture-point error carried to the nominal touchdown, tau_0 ahead. When that point lies
outside the reach (the soles' bound toward the stance leg, the step length, or farther than
the foot can travel in the time left) the capture point ends the step off its plan by the
part out of reach, and the next steps must absorb it, amplified e^(omega T) ~ 10x per step.
The touchdown time is the other input: in the pendulum about the step's pivot q (the stance
sole's centre moved by the ankle strategy's offset) the measured capture point goes on
diverging, xi(t + tau) = q + (xi - q) e^(omega tau), so landing tau from now, with the
capture point offset from the new foot that the plan had at its nominal touchdown,
xi_plan(t + tau_0) - u, asks for the landing point

    u(tau) = u + (xi - q) e^(omega tau) - (xi_plan - q) e^(omega tau_0)
           = u + (xi - xi_plan) e^(omega tau) + (xi_plan - q) (e^(omega tau) - e^(omega tau_0))

(Eq (1) of `control.step_adjust` at tau = tau_0, where the second term vanishes). A push
that runs the capture point away from the stance foot asks for less the sooner the foot
lands; one that leaves it short of where the plan needs it, for less the later. The timing
chosen every control period minimizes the part out of reach plus a regularization of the
change (IHMC's ICP step adjustment with the swing's remaining time free, its "swing speed
up" when the error grows; here a one-dimensional search over the control ticks):

    J(tau) = |u(tau) - reach(u(tau), tau)|^2 + (c (tau - tau_cur))^2                (2)

with reach(., tau) the point the foot can reach by then (the step's bounds and the foot's
speed over tau: `step_adjust.adjusted_landing`), tau_cur the remaining time planned now and
c [m/s] the weight of the timing's change (`gait.timing_weight`). A landing within reach at
tau_cur keeps its timing; the swing lasts between `gait.min_swing` and the nominal swing
plus `gait.max_swing_stretch` (0 by default: shortened only; docs/decisions.md).

Frames: world W, horizontal (x, y) [m, m/s]. Imports: numpy, math, biped_drake.control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped_drake.control.step_adjust import StepLimits, adjusted_landing, landing_error

__all__ = ["StepTiming", "choose_touchdown", "retimed_delta"]

# [m] a landing this close to its reach keeps the planned timing (the residual of Eq (2) is
# then rounding and the speed bound's discretization, not a push)
REACH_TOLERANCE = 1e-3


@dataclass(frozen=True)
class StepTiming:
    """Limits of the step timing adaptation, in plant ticks: the swing's duration from
    lift-off in [min_swing_ticks, max_swing_ticks], at least min_remaining_ticks left after a
    change, end ticks searched every stride ticks (the control period); weight c [m/s] of
    Eq (2)."""

    min_swing_ticks: int
    max_swing_ticks: int
    min_remaining_ticks: int
    stride: int
    weight: float

    def __post_init__(self):
        lo, hi = self.min_swing_ticks, self.max_swing_ticks
        if not 1 <= lo <= hi:
            raise ValueError(f"swing ticks must satisfy 1 <= min <= max, got {lo}, {hi}")
        if self.min_remaining_ticks < 1 or self.stride < 1:
            raise ValueError(
                f"min_remaining_ticks and stride must be >= 1, got {self.min_remaining_ticks}, "
                f"{self.stride}"
            )
        if not (math.isfinite(self.weight) and self.weight >= 0.0):
            raise ValueError(f"weight must be finite and >= 0 [m/s], got {self.weight!r}")

    def end_ticks(self, lift_off: int, now: int, current: int, nominal: int) -> list[int]:
        """Return the candidate end ticks of a swing that lifted off (or lifts off) at tick
        lift_off, from tick now on: the current one, and the nominal one and every stride-th
        tick from the nominal one within the limits, ascending."""
        lo = max(lift_off + self.min_swing_ticks, now + self.min_remaining_ticks)
        hi = lift_off + self.max_swing_ticks
        first = nominal - ((nominal - lo) // self.stride) * self.stride  # >= lo, on the grid
        ends = set(range(first, hi + 1, self.stride)) | {current}
        return sorted(e for e in ends if e == current or lo <= e <= hi)


def retimed_delta(xi, xi_plan, pivot, omega: float, tau_nominal: float, tau: float,
                  deadband: float = 0.0) -> np.ndarray:  # fmt: skip
    """Return u(tau) - u (2,) [m], W: the landing point's move that puts the capture point
    at a touchdown tau [s] ahead where the plan had it relative to the landing at its
    nominal touchdown tau_nominal [s] ahead (the module's u(tau); the capture-point error's
    part through `step_adjust.landing_error`'s deadband)."""
    delta = landing_error(xi, xi_plan, omega, tau, deadband)
    if tau != tau_nominal:
        gain = math.exp(omega * max(tau, 0.0)) - math.exp(omega * max(tau_nominal, 0.0))
        delta = delta + (np.asarray(xi_plan, float)[:2] - np.asarray(pivot, float)[:2]) * gain
    return delta


def choose_touchdown(
    timing: StepTiming,
    times: tuple[float, float, int, int, int],
    u,
    xi,
    xi_plan,
    pivot,
    omega: float,
    stance,
    sigma: int,
    limits: StepLimits,
    previous,
    heading: float = 0.0,
    deadband: float = 0.0,
) -> tuple[int, np.ndarray]:
    """Return (end tick, u(tau) - u (2,) [m] in W) of Eq (2)'s minimum.

    times = (t [s] of tick now, time step h [s], lift-off tick, current end tick, nominal end
    tick); u: the DIPM landing point; xi, xi_plan: the measured and planned capture points;
    pivot: the step's pendulum pivot; stance, sigma, limits, previous, heading as in
    `step_adjust.adjusted_landing` (previous: the landing point now). The current end
    tick is kept while its landing is within REACH_TOLERANCE of the reach.
    """
    t, h, lift_off, current, nominal = times
    tau_0 = nominal * h - t

    def cost(end: int) -> tuple[float, np.ndarray]:
        tau = end * h - t
        delta = retimed_delta(xi, xi_plan, pivot, omega, tau_0, tau, deadband)
        want = np.asarray(u, float)[:2] + delta
        got = adjusted_landing(u, delta, stance, sigma, limits, previous, tau, heading)
        r = want - got
        return float(r @ r), delta

    r2, delta = cost(current)
    if r2 <= REACH_TOLERANCE**2:
        return current, delta
    best, best_J, best_delta = current, r2, delta
    now = int(round(t / h))
    for end in timing.end_ticks(lift_off, now, current, nominal):
        if end == current:
            continue
        r2, delta = cost(end)
        J = r2 + (timing.weight * (end - current) * h) ** 2
        if J < best_J:
            best, best_J, best_delta = end, J, delta
    return best, best_delta
