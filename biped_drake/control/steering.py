"""Steering: a command timeline turned into the DIPM's commanded gait (extension of Eq 39's
p^cmd to walks that turn and walk sideways), numpy only.

The paper's command is a straight periodic gait along world x (`dipm.RampedGait`). Here the
command is a timeline of (forward velocity v [m/s], lateral velocity v_y [m/s], yaw rate
w [rad/s]) in the heading frame H (x forward, y left), each entry in force from the first
step that starts at or after its time. Per step k (start t_k = t0 + k T):

- heading psi_{k+1} = psi_k + w_k T (psi_0 = 0; no turn before step 0), the step's foot yaw
  phi_k = psi_k + w_k T / 2 (the heading at mid step);
- the centre path C_{k+1} = C_k + r_k T R(phi_k) [v_k, v_y,k] (C_0 = 0), with r_k =
  min(1, (k + 2) / (ramp_steps + 1)) the start-up ramp of `RampedGait` (0 before step -1:
  the robot steps in place);
- the foothold g_k = (C_k + C_{k+1}) / 2 + R(phi_k) [0, sigma_k (w/2 + |r_k v_y,k T| / 2)]:
  half a step ahead of the COM as in the periodic orbit, the stance widened by the sideways
  step so that the trailing foot closes to the nominal width w rather than crossing in.

The commanded COM is the LIPM trajectory through these footholds that stays bounded both
ways (Eq 37 exact, per world axis): with a = e^(-omega T), the divergent component xi = p +
pdot / omega runs backward, xi_k = g_k + a (xi_{k+1} - g_k), the convergent one s = p -
pdot / omega forward, s_{k+1} = g_k + a (s_k - g_k), from ends `MARGIN` steps away (their
effect is a^MARGIN ~ 1e-30 of a step); p_c = (xi + s) / 2, pdot_c = omega (xi - s) / 2. A
straight constant command gives `PeriodicGait`'s orbit; a change of command is previewed
(the COM leans into it before the foothold moves). With equal gains in both planes Eq 39
is rotation invariant, so the DIPM feeds back in W; its clamps act in the heading frame
(`dipm.FootPlacementPlanner`). Frames: positions in W [m], yaw about world z [rad].

Imports: numpy, biped_drake.control (dipm, footholds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped_drake.control import dipm, footholds

__all__ = ["MARGIN", "Command", "SteeredGait", "step_commands"]

MARGIN = 30  # steps planned past each end of the queried range (a^30 < 1e-30 of a step)
MIN_STRIDE = 0.01  # [m] a nominal stride below this (stepping in place) needs no progress
# Known terrain: each foot advances at least MIN_ADVANCE of its nominal stride, and a snapped
# foothold shifts the later ones by at most SNAP_SHIFT [m] (the plan re-based, within a cap).
# Uncapped, the shifts added up over the treads of a staircase into a step-to gait faster
# than commanded (0.30 m/s at 0.25 on 0.30 m treads); a half-stride advance then ruled out
# the short steps that keep the commanded pace (docs/decisions.md, "Known terrain").
MIN_ADVANCE = 0.2
SNAP_SHIFT = 0.03


@dataclass(frozen=True)
class Command:
    """One entry of a command timeline: from time t [s] on, v [m/s] forward, v_y [m/s] to the
    left in the heading frame, w [rad/s] yaw rate (counterclockwise)."""

    t: float
    velocity: float = 0.0
    lateral_velocity: float = 0.0
    yaw_rate: float = 0.0


def step_commands(commands, t0: float, T: float, n_steps: int) -> np.ndarray:
    """Return (n_steps, 3) [v, v_y, w] in force at each step start t_k = t0 + k T (k >= 0):
    the last command whose time is at or before t_k (the first one before all of them)."""
    if not commands:
        raise ValueError("commands must hold at least one Command")
    times = np.array([c.t for c in commands], float)
    if np.any(np.diff(times) < 0.0):
        raise ValueError(f"command times must be nondecreasing, got {times.tolist()}")
    values = np.array([[c.velocity, c.lateral_velocity, c.yaw_rate] for c in commands], float)
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
        raise ValueError("command times and values must be finite")
    t_k = t0 + np.arange(int(n_steps)) * T
    # 1e-9 T: a command given at a step's start time (in floating point) applies to it
    idx = np.searchsorted(times, t_k + 1e-9 * T, side="right") - 1
    return values[np.maximum(idx, 0)]


class SteeredGait:
    """The commanded gait (Eq 39's p^cmd) of a command timeline: footholds, headings and the
    bounded LIPM orbit through them (module docstring). Same interface as `PeriodicGait`
    (`sagittal`, `lateral`, `support_sign`, `reference`) plus the heading of each step.

    omega [1/s], T [s], t0 [s] (start of step 0), step_width w [m], first_support "right" or
    "left", ramp_steps (the start-up ramp), commands (K, 3) [v, v_y, w] of steps 0..K-1
    (`step_commands`; later steps keep the last), terrain: a known Terrain (None: flat
    ground) on which each foothold is moved to where a sole of half sizes sole (d_x, d_y)
    [m] stands (`footholds.snap_foothold`). Steps -MARGIN/2 .. K + MARGIN/2 may be queried.
    """

    def __init__(
        self, omega, T, t0, step_width, first_support, ramp_steps, commands, terrain=None,
        sole=(0.1, 0.05),
    ):  # fmt: skip
        self.omega = dipm._scalar("omega", omega, positive=True)
        self.T = dipm._scalar("T", T, positive=True)
        self.t0 = dipm._scalar("t0", t0)
        self.step_width = dipm._scalar("step_width", step_width, positive=True)
        if first_support not in ("right", "left"):
            raise ValueError(f"first_support must be 'right' or 'left', got {first_support!r}")
        self._sigma0 = 1 if first_support == "left" else -1
        n = ramp_steps
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"ramp_steps must be an integer >= 0, got {n!r}")
        cmd = dipm._array("commands", commands)
        if cmd.ndim != 2 or cmd.shape[1] != 3 or cmd.shape[0] < 1:
            raise ValueError(f"commands must have shape (K >= 1, 3), got {cmd.shape}")
        K = cmd.shape[0]
        self.k_lo, self.k_hi = -MARGIN, K + MARGIN
        ks = np.arange(self.k_lo, self.k_hi + 1)
        rows = np.clip(ks, 0, K - 1)
        r = np.clip((ks + 2.0) / (n + 1.0), 0.0, 1.0)  # the ramp: 0 before step -1
        v, vy = r * cmd[rows, 0], r * cmd[rows, 1]
        w = np.where(ks >= 0, cmd[rows, 2], 0.0)  # the turn from step 0 on, not ramped
        psi = np.concatenate([[0.0], np.cumsum(w * self.T)])[:-1]
        i0 = -self.k_lo  # the index of step 0
        psi -= psi[i0]  # psi_0 = 0
        phi = psi + 0.5 * w * self.T
        c, s = np.cos(phi), np.sin(phi)
        D = self.T * np.stack([c * v - s * vy, s * v + c * vy], axis=-1)  # C_{k+1} - C_k
        C = np.concatenate([np.zeros((1, 2)), np.cumsum(D, axis=0)])
        C -= C[i0]  # C_0 = 0
        sigma = self._sigma0 * (1 - 2 * (ks % 2))
        half = 0.5 * self.step_width + 0.5 * np.abs(vy * self.T)
        g = 0.5 * (C[:-1] + C[1:]) + (sigma * half)[:, None] * np.stack([-s, c], axis=-1)
        # Known terrain: each foothold moved along its sole's x to where the sole stands on
        # one plane (footholds.snap_foothold); its height and normal kept for the plan.
        self.terrain = terrain
        self._z, self._normal = np.zeros(len(ks)), np.tile([0.0, 0.0, 1.0], (len(ks), 1))
        if terrain is not None:  # in order: a moved foothold moves the later ones with it
            shift, nominal = np.zeros(2), g.copy()
            for i in range(len(ks)):
                want = g[i] + shift
                ahead = None
                if i >= 2:  # the same foot goes at least MIN_ADVANCE of its stride on
                    stride = float(np.linalg.norm(nominal[i] - nominal[i - 2]))
                    ahead = (g[i - 2], MIN_ADVANCE * stride) if stride > MIN_STRIDE else None
                stand = footholds.snap_foothold(terrain, want, phi[i], *sole, ahead_of=ahead)
                g[i], self._z[i], self._normal[i] = stand.p[:2], stand.p[2], stand.normal
                shift += g[i] - want
                size = float(np.linalg.norm(shift))
                if size > SNAP_SHIFT:
                    shift *= SNAP_SHIFT / size
        a = math.exp(-self.omega * self.T)
        xi = np.empty_like(g)  # divergent component at each step start, backward
        xi[-1] = g[-1]
        for i in range(len(ks) - 2, -1, -1):
            xi[i] = g[i] + a * (xi[i + 1] - g[i])
        cv = np.empty_like(g)  # convergent component, forward
        cv[0] = C[0]
        for i in range(len(ks) - 1):
            cv[i + 1] = g[i] + a * (cv[i] - g[i])
        self._p, self._v = 0.5 * (xi + cv), 0.5 * self.omega * (xi - cv)
        self._g, self._psi, self._phi, self._rate = g, psi, phi, w

    def _index(self, k) -> np.ndarray:
        k = np.asarray(k, dtype=np.int64)
        lo, hi = self.k_lo + MARGIN // 2, self.k_hi - MARGIN // 2
        if np.any((k < lo) | (k > hi)):
            raise ValueError(f"step index must be in [{lo}, {hi}] (the planned steps), got {k}")
        return k - self.k_lo

    def support_sign(self, k) -> np.ndarray:
        """Return sigma_k (ints shaped like k): +1 if the left foot supports step k, -1 if right."""
        k = np.asarray(k, dtype=np.int64)
        return self._sigma0 * (1 - 2 * (k % 2))

    def sagittal(self, k) -> np.ndarray:
        """Return [p_cx [m], pdot_cx [m/s], g_x [m]] (k.shape + (3,)) commanded at t_k, world x."""
        i = self._index(k)
        return np.stack([self._p[i, 0], self._v[i, 0], self._g[i, 0]], axis=-1)

    def lateral(self, k) -> np.ndarray:
        """Return [p_cy [m], pdot_cy [m/s], g_y [m]] (k.shape + (3,)) commanded at t_k, world y."""
        i = self._index(k)
        return np.stack([self._p[i, 1], self._v[i, 1], self._g[i, 1]], axis=-1)

    def foothold(self, k) -> np.ndarray:
        """Return the commanded support point g_k (2,) of step k in W [m]."""
        return self._g[self._index(k)].copy()

    def stand(self, k) -> tuple[np.ndarray, np.ndarray]:
        """Return step k's commanded sole centre (3,) [m] on the ground and the ground's
        unit normal there (3,), W (z = 0 and vertical without a known terrain)."""
        i = self._index(k)
        return np.r_[self._g[i], self._z[i]], self._normal[i].copy()

    def foot_yaw(self, k) -> float:
        """Return phi_k [rad]: the yaw of step k's stance sole (the heading at mid step)."""
        return float(self._phi[self._index(k)])

    def step_heading(self, k) -> float:
        """Return psi_k [rad]: the commanded heading at the start of step k."""
        return float(self._psi[self._index(k)])

    def heading(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Return the commanded body heading (psi [rad], psi_dot [rad/s]) at times t [s]:
        zero before t0, then linear within each step."""
        t = np.asarray(t, dtype=float)
        k = np.floor((t - self.t0) / self.T).astype(np.int64)
        i = self._index(np.maximum(k, 0))
        rate = np.where(t >= self.t0, self._rate[i], 0.0)
        psi = np.where(t >= self.t0, self._psi[i] + rate * (t - self.t0 - k * self.T), 0.0)
        return psi, rate

    def reference(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the commanded world-xy COM (p [m], pdot [m/s], pddot [m/s^2]) (..., 2) at
        t >= t0 - T: the LIPM of each step from its commanded touchdown state (Eq 37)."""
        t = dipm._array("t", t)
        if np.any(t < self.t0 - self.T):
            raise ValueError(f"t must be >= t0 - T = {self.t0 - self.T}, got {t}")
        k = np.floor((t - self.t0) / self.T).astype(np.int64)
        i = self._index(k)
        tau = (t - self.t0 - k * self.T)[..., None]
        return dipm.lipm_closed_form(self._p[i], self._v[i], self._g[i], self.omega, tau)
