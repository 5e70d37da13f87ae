"""Gait timing on the plant's tick grid, and the initial COM movement before walking.

All timing is counted in plant ticks (time_step each), so that the step period, the double
support and the control period never drift against each other (DESIGN, drake#15021).

Step k (k = 0, 1, ...) occupies ticks [start + k n_T, start + (k+1) n_T). Its first n_ds
ticks are double support (the foot that landed at its start takes over the weight); the rest
is single support on the stance foot while the other foot swings from its previous landing
point to the next one, landing exactly at the start of step k + 1 (Eqs 43-44). The stance
foot of step 0 is `first_support`; stance feet alternate. Before the start tick the robot
stands in double support and the COM makes its initial movement (paper: t in [0, 1] s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DOUBLE, RIGHT, LEFT, NONE = 0, 1, 2, 3  # support codes of the log (DESIGN)


@dataclass(frozen=True)
class Phase:
    """Where the gait is at one tick."""

    step: int  # step index k; -1 during the initial movement
    support: int  # DOUBLE, RIGHT or LEFT
    stance: int  # RIGHT or LEFT: stance foot of step k (of step 0 before the start)
    swing_phase: float  # m in [0, 1] of the swing foot; -1 when no foot swings
    step_start: bool  # True on the first tick of a step (touchdown of the new stance foot)


@dataclass(frozen=True)
class GaitSchedule:
    """Step timing in ticks of the plant's time step."""

    time_step: float  # h [s]
    start_ticks: int  # first tick of step 0
    step_ticks: int  # n_T ticks per step
    ds_ticks: int  # n_ds ticks of double support at the start of each step
    first_support: int = RIGHT

    @classmethod
    def from_seconds(
        cls, time_step, start_time, step_period, double_support, first_support="right"
    ) -> GaitSchedule:
        """Return the schedule with each duration rounded to whole ticks of time_step [s]."""
        if not time_step > 0:
            raise ValueError(f"time_step must be > 0, got {time_step}")
        n_T = int(round(step_period / time_step))
        n_ds = int(round(double_support / time_step))
        if n_T < 2:
            raise ValueError(f"step_period {step_period} s is shorter than two ticks")
        if not 0 <= n_ds < n_T:
            raise ValueError(f"double_support {double_support} s must be in [0, step_period)")
        if start_time < 0:
            raise ValueError(f"start_time must be >= 0, got {start_time}")
        side = {"right": RIGHT, "left": LEFT}.get(first_support)
        if side is None:
            raise ValueError(f"first_support must be 'right' or 'left', got {first_support!r}")
        return cls(time_step, int(round(start_time / time_step)), n_T, n_ds, side)

    @property
    def step_period(self) -> float:
        """Step period T on the tick grid [s]."""
        return self.step_ticks * self.time_step

    @property
    def double_support(self) -> float:
        """Double-support duration on the tick grid [s]."""
        return self.ds_ticks * self.time_step

    @property
    def swing_duration(self) -> float:
        """Swing duration T - T_ds [s]."""
        return (self.step_ticks - self.ds_ticks) * self.time_step

    @property
    def start_time(self) -> float:
        """Time of the first touchdown t_0 [s]."""
        return self.start_ticks * self.time_step

    def tick(self, t: float) -> int:
        """Return the tick index of time t [s]."""
        return int(round(t / self.time_step))

    def stance_of(self, k: int) -> int:
        """Return the stance foot (RIGHT/LEFT) of step k."""
        other = LEFT if self.first_support == RIGHT else RIGHT
        return self.first_support if k % 2 == 0 else other

    def step_start_tick(self, k: int) -> int:
        """Return the first tick of step k."""
        return self.start_ticks + k * self.step_ticks

    def phase(self, tick: int) -> Phase:
        """Return the gait phase at a tick."""
        if tick < self.start_ticks:
            return Phase(-1, DOUBLE, self.first_support, -1.0, False)
        k, local = divmod(tick - self.start_ticks, self.step_ticks)
        stance = self.stance_of(k)
        if local < self.ds_ticks:
            return Phase(k, DOUBLE, stance, -1.0, local == 0)
        m = (local - self.ds_ticks) / (self.step_ticks - self.ds_ticks)
        return Phase(k, stance, stance, m, local == 0)


class TickPhases:
    """Per-tick gait lookups without building a `Phase`: the schedule's support code and
    step starts repeat every two steps from the start tick (the stance feet alternate)."""

    def __init__(self, schedule: GaitSchedule):
        self.time_step = schedule.time_step
        self.start = schedule.start_ticks
        self.step_ticks = schedule.step_ticks
        self.cycle = 2 * schedule.step_ticks
        self.support_before = schedule.phase(self.start - 1).support
        self.support_cycle = [schedule.phase(self.start + i).support for i in range(self.cycle)]

    def tick(self, t: float) -> int:
        """Return the tick index of time t [s] (as `GaitSchedule.tick`)."""
        return int(round(t / self.time_step))

    def support(self, n: int) -> int:
        """Return `GaitSchedule.phase(n).support`."""
        if n < self.start:
            return self.support_before
        return self.support_cycle[(n - self.start) % self.cycle]

    def step_start(self, n: int) -> bool:
        """Return `GaitSchedule.phase(n).step_start`."""
        return n >= self.start and (n - self.start) % self.step_ticks == 0

    def due(self, n: int, control_ticks: int) -> bool:
        """Return True if an upper-layer update at tick n is due: n is a control tick (a
        multiple of control_ticks) or the support changes at tick n + 1."""
        return n % control_ticks == 0 or self.support(n + 1) != self.support(n)

    def binary_exact(self) -> bool:
        """Return True if the time step is a power of 2 [s], so that event times offset +
        k period of whole ticks are exact tick times (DESIGN, drake#15021)."""
        h = self.time_step
        return h > 0.0 and h == 2.0 ** round(math.log2(h))

    def due_events(self, control_ticks: int) -> list[tuple[int, int]]:
        """Return [(period, offset)] in ticks of periodic events whose times are exactly the
        ticks where `due` holds: the control ticks, and the ticks before each support
        change (they repeat every two steps). A change event may fall on a control tick
        (when the cycle is not a multiple of control_ticks): callers skip a second update
        in one tick."""
        c, C, start = int(control_ticks), self.cycle, self.start

        def needed(n: int) -> bool:  # a change at n + 1 not always on a control tick
            on_control = n % c == 0 and C % c == 0  # then on one in every cycle
            return self.support(n + 1) != self.support(n) and not on_control

        events = [(c, 0)]
        for r in range(C):  # the change from tick n to n + 1, n = start + r (each cycle)
            if needed(start + r):
                events.append((C, start + r))
        n = start - 1  # the change into the first cycle (if any): later ones are r = C - 1
        if n >= 0 and needed(n):
            events.append((C, n))
        return events

    def step_events(self) -> list[tuple[int, int]]:
        """Return [(period, offset)] in ticks of the event at the tick before each step start
        (the footstep planner's decision)."""
        first = self.start - 1 if self.start >= 1 else self.start - 1 + self.step_ticks
        return [(self.step_ticks, first)]


def smoothstep(r: float) -> tuple[float, float, float]:
    """Return (s, ds/dr, d2s/dr2) of the smoothstep s = r^2 (3 - 2 r), r clipped to [0, 1]
    (s = 0 before, 1 after, both derivatives 0 outside the open interval)."""
    r = min(max(float(r), 0.0), 1.0)
    if not 0.0 < r < 1.0:
        return r, 0.0, 0.0
    return r * r * (3.0 - 2.0 * r), 6.0 * r * (1.0 - r), 6.0 * (1.0 - 2.0 * r)


def quintic(p0, v0, a0, p1, v1, a1, duration, t):
    """Return (p, v, a) at t [s] of the quintic from (p0, v0, a0) at 0 to (p1, v1, a1)."""
    T = float(duration)
    s = np.clip(np.asarray(t, dtype=float), 0.0, T)
    p0, v0, a0, p1, v1, a1 = (np.asarray(z, dtype=float) for z in (p0, v0, a0, p1, v1, a1))
    # Coefficients of p(s) = c0 + c1 s + ... + c5 s^5 matching both end states.
    d = p1 - p0 - v0 * T - 0.5 * a0 * T**2
    e = v1 - v0 - a0 * T
    f = a1 - a0
    c3 = (10 * d - 4 * e * T + 0.5 * f * T**2) / T**3
    c4 = (-15 * d + 7 * e * T - f * T**2) / T**4
    c5 = (6 * d - 3 * e * T + 0.5 * f * T**2) / T**5
    p = p0 + v0 * s + 0.5 * a0 * s**2 + c3 * s**3 + c4 * s**4 + c5 * s**5
    v = v0 + a0 * s + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4
    a = a0 + 6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3
    return p, v, a
