"""When a simulated state has diverged, and why (DESIGN "How a run ends"): both plants' checks.

A plant never returns garbage: a step whose base or joint speeds leave the physical range
(or are not finite) raises `SimulationDiverged`, naming the time, the speed and the likely
cause (`likely_cause`: joint torques far over their effort limits, a time step too coarse
for explicit Euler, else the contact or the controller).

Imports: numpy, biped_drake._jit.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel

__all__ = [
    "MAX_ANGULAR_SPEED",
    "MAX_LINEAR_SPEED",
    "SimulationDiverged",
    "first_excess",
    "likely_cause",
    "torque_excess",
]

# Default speeds no robot of this size reaches (DESIGN "How a run ends"): a state beyond them
# has diverged (explicit Euler's divergence grows geometrically, so it crosses them within a
# few steps). The default walk peaks at 0.5 m/s and 5.6 rad/s, a tumbling fall (0.6 m/s at
# 0.3 s/step) at 1.3 m/s and 13 rad/s; a motor shaft modelled as a joint may spin at a few
# hundred rad/s. ImpulsePlant's max_linear_speed / max_angular_speed override them.
MAX_LINEAR_SPEED = 100.0  # [m/s] of the base origin
MAX_ANGULAR_SPEED = 2000.0  # [rad/s] of the base and of every joint


class SimulationDiverged(RuntimeError):
    """The simulated state left the physical range (non-finite, or impossible speeds)."""


@kernel
def first_excess(v, max_linear, max_angular):  # pragma: no cover - compiled
    """Return the first index of v = [v_B, omega_B, omega] beyond its bound (or nan), else -1."""
    for i in range(v.shape[0]):
        bound = max_linear if i < 3 else max_angular
        if not abs(v[i]) <= bound:  # also true for nan
            return i
    return -1


@kernel
def all_finite(a) -> bool:  # pragma: no cover - compiled
    """Return True if every entry of the vector a is finite (no nan, no inf)."""
    for i in range(a.shape[0]):
        if not math.isfinite(a[i]):
            return False
    return True


def torque_excess(tau, effort, names=None, factor: float = 10.0) -> str | None:
    """Return a phrase naming a joint torque over factor x its effort limit (1e3 N m when the
    model gives none), or None when every torque is in range; names: the joints' names."""
    tau = np.asarray(tau, dtype=float)
    if tau.size == 0:
        return None
    limit = np.asarray(effort, dtype=float)
    limit = np.where(np.isfinite(limit) & (limit > 0.0), limit, 1e3)
    ratio = np.abs(tau) / limit
    k = int(np.argmax(np.where(np.isnan(ratio), np.inf, ratio)))
    if ratio[k] <= factor:
        return None
    joint = repr(names[k]) if names is not None else str(k)
    return f"joint torques too large (|tau| = {abs(tau[k]):.3g} N m on joint {joint})"


def likely_cause(time_step: float, tau, effort, names=None) -> str:
    """Return the likely cause of a diverging step, one phrase: torques, time step or contact."""
    torque = torque_excess(tau, effort, names)
    if torque is not None:
        return torque
    if time_step > 2.0**-9:
        return f"time step {time_step:g} s too coarse for explicit Euler (the walk needs <= 2^-9 s)"
    return "unstable contact or controller (torques and time step in range)"
