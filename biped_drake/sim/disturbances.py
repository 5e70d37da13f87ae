"""Disturbances of the world, apart from what the controller believes: pushes.

A `Push` is a constant force [N] in W applied at a body's origin from ``time`` [s] for
``duration`` [s] (its impulse is force x duration [N s]). `PushSource` is a LeafSystem whose
output "external_force" [torque (3), force (3)] (W, about the body origin) is the sum of the
pushes active at the context time: connect it to a plant's "external_force" input (both
plants have one). The output is a function of time only (no state, no input), so the plant's
discrete update at tick t_n applies the pushes active at t_n over [t_n, t_n + h): a push's
applied impulse is its force times h times the number of ticks in [time, time + duration).

Imports: numpy, pydrake.systems.framework.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = ["Push", "PushSource", "parse_push"]


@dataclass(frozen=True)
class Push:
    """A constant force [N] (3,) in W on a body's origin over [time, time + duration) [s]."""

    time: float  # [s] start
    force: tuple[float, float, float]  # [N] in W
    duration: float  # [s] > 0
    body: str = ""  # link name; "" = the robot's base (torso)

    def __post_init__(self):
        f = tuple(float(a) for a in self.force)
        if len(f) != 3 or not all(math.isfinite(a) for a in f):
            raise ValueError(f"push force must be 3 finite numbers [N], got {self.force!r}")
        object.__setattr__(self, "force", f)
        t, d = float(self.time), float(self.duration)
        if not (math.isfinite(t) and t >= 0.0):
            raise ValueError(f"push time must be finite and >= 0 [s], got {self.time!r}")
        if not (math.isfinite(d) and d > 0.0):
            raise ValueError(f"push duration must be finite and > 0 [s], got {self.duration!r}")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "duration", d)
        if not isinstance(self.body, str):
            raise TypeError(f"push body must be a link name, got {self.body!r}")

    @property
    def impulse(self) -> np.ndarray:
        """Return the nominal impulse force x duration [N s] (3,) in W."""
        return np.asarray(self.force) * self.duration

    def describe(self) -> str:
        """Return e.g. 'push (0, 30, 0) N for 0.1 s at t = 3.2 s on the base (3.0 N s)'."""
        f = ", ".join(f"{a:g}" for a in self.force)
        body = repr(self.body) if self.body else "the base"
        J = float(np.linalg.norm(self.impulse))
        return (
            f"push ({f}) N for {self.duration:g} s at t = {self.time:g} s on {body} ({J:.3g} N s)"
        )


def parse_push(text: str) -> Push:
    """Return the Push of 'T,FX,FY,FZ,DURATION[,BODY]' [s, N, N, N, s]; ValueError if bad."""
    fields = [f.strip() for f in str(text).split(",")]
    if len(fields) not in (5, 6):
        raise ValueError(
            f"push {text!r}: want T,FX,FY,FZ,DURATION[,BODY] (5 or 6 fields), got {len(fields)}"
        )
    try:
        numbers = [float(f) for f in fields[:5]]
    except ValueError:
        raise ValueError(f"push {text!r}: T, FX, FY, FZ, DURATION must be numbers") from None
    t, fx, fy, fz, d = numbers
    body = fields[5] if len(fields) == 6 else ""
    try:
        return Push(t, (fx, fy, fz), d, body)
    except ValueError as err:
        raise ValueError(f"push {text!r}: {err}") from None


class PushSource(LeafSystem):
    """Output "external_force" (6): [0 (3), the sum of the active pushes' forces (3)] [N]."""

    def __init__(self, pushes):
        super().__init__()
        self.pushes = tuple(pushes)
        for p in self.pushes:
            if not isinstance(p, Push):
                raise TypeError(f"pushes must be Push objects, got {p!r}")
        self._t0 = np.array([p.time for p in self.pushes])
        self._t1 = np.array([p.time + p.duration for p in self.pushes])
        self._f = np.array([p.force for p in self.pushes]).reshape(-1, 3)
        self.DeclareVectorOutputPort("external_force", BasicVector(6), self._calc, {
            self.time_ticket()
        })  # fmt: skip

    def force_at(self, t: float) -> np.ndarray:
        """Return [torque (3), force (3)] of the pushes active at time t [s] (W)."""
        out = np.zeros(6)
        on = (self._t0 <= t) & (t < self._t1)
        if on.any():
            out[3:] = self._f[on].sum(axis=0)
        return out

    def _calc(self, context, output) -> None:
        output.SetFromVector(self.force_at(context.get_time()))
