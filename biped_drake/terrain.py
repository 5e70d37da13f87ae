"""Terrain: flat ground, inclined planes and staircases (numpy only).

Each terrain is the region below a surface. It answers, vectorized over points:

- ``height(p_xy)``: the surface height z [m] above the horizontal position (x, y);
- ``normal(p_xy)``: the unit surface normal (W) of the height field at (x, y);
- ``phi(p_W)``: the signed distance [m] of world points to the surface, positive above
  (outside the ground), negative inside;
- ``phi_and_normal(p_W)``: phi and the contact normal n_W (m,3), the unit direction from
  the closest surface point to the point (outward), the direction in which the contact
  impulse pushes and about which the friction cone of Eq 69 is taken.

Points are arrays (..., 3) (``height``/``normal`` also accept (..., 2)); results have the
leading shape of the input.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

__all__ = ["Terrain", "Flat", "Slope", "Steps"]


def _finite(name: str, value) -> float:
    """Return value as a finite float, or raise TypeError/ValueError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def _unit_direction(name: str, value) -> np.ndarray:
    """Return a horizontal direction (2,) normalized to unit length, or raise ValueError."""
    d = np.asarray(value, dtype=float)
    if d.shape != (2,):
        raise ValueError(f"{name} must be a horizontal 2-vector (x, y), got shape {d.shape}")
    norm = float(np.hypot(d[0], d[1]))
    if not np.all(np.isfinite(d)) or norm < 1e-12:
        raise ValueError(f"{name} must be finite and nonzero, got {d.tolist()}")
    return d / norm


def _points(name: str, p, dims: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
    """Return (points (m, k), leading shape) for an array (..., k) with k in dims."""
    p = np.asarray(p, dtype=float)
    if p.ndim == 0 or p.shape[-1] not in dims:
        last = " or ".join(map(str, dims))
        raise ValueError(f"{name} must have shape (..., {last}), got {p.shape}")
    return p.reshape(-1, p.shape[-1]), p.shape[:-1]


class Terrain(ABC):
    """The ground: the region below a surface; see the module docstring for the queries."""

    @abstractmethod
    def height(self, p_xy) -> np.ndarray:
        """Return the surface height z [m] at horizontal positions p_xy (..., 2 or 3)."""

    @abstractmethod
    def normal(self, p_xy) -> np.ndarray:
        """Return the unit surface normal (..., 3) in W at horizontal positions p_xy."""

    @abstractmethod
    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance (...,) [m], outward contact normal (..., 3) in W) of p_W."""

    def phi(self, p_W) -> np.ndarray:
        """Return the signed distance (...,) [m] of world points p_W (..., 3), > 0 above."""
        return self.phi_and_normal(p_W)[0]


class Flat(Terrain):
    """Horizontal ground z = height [m]."""

    def __init__(self, height: float = 0.0):
        self.height0 = _finite("height", height)

    def height(self, p_xy) -> np.ndarray:
        """Return the ground height z [m] (constant) at p_xy (..., 2 or 3)."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        return np.full(lead, self.height0)

    def normal(self, p_xy) -> np.ndarray:
        """Return the ground normal (0, 0, 1) (..., 3) at p_xy."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), lead + (3,)).copy()

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (z - height [m], (0, 0, 1)) for world points p_W (..., 3)."""
        p, lead = _points("p_W", p_W, (3,))
        n = np.zeros_like(p)
        n[:, 2] = 1.0
        return (p[:, 2] - self.height0).reshape(lead), n.reshape(lead + (3,))

    def __repr__(self) -> str:
        return f"Flat(height={self.height0!r})"


class Slope(Terrain):
    """An infinite inclined plane through ``origin`` rising at ``angle`` along ``direction``.

    angle [rad], |angle| < pi/2 (negative: descending along direction); direction (2,) the
    horizontal uphill direction (normalized here); origin (3,) [m] a point on the plane.
    height(x, y) = origin_z + tan(angle) * ((x, y) - origin_xy) . direction.
    """

    def __init__(self, angle: float, direction=(1.0, 0.0), origin=(0.0, 0.0, 0.0)):
        self.angle = _finite("angle", angle)
        if abs(self.angle) >= 0.5 * math.pi - 1e-9:
            raise ValueError(f"angle must satisfy |angle| < pi/2 [rad], got {self.angle}")
        self.direction = _unit_direction("direction", direction)
        o = np.asarray(origin, dtype=float)
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise ValueError(f"origin must be a finite 3-vector [m], got {origin!r}")
        self.origin = o
        s, c = math.sin(self.angle), math.cos(self.angle)
        self._n = np.array([-s * self.direction[0], -s * self.direction[1], c])
        self._tan = math.tan(self.angle)

    def height(self, p_xy) -> np.ndarray:
        """Return the plane's height z [m] at horizontal positions p_xy (..., 2 or 3)."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        s = (p[:, :2] - self.origin[:2]) @ self.direction
        return (self.origin[2] + self._tan * s).reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the plane's unit normal (-sin a d, cos a) (..., 3) at p_xy."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        return np.broadcast_to(self._n, lead + (3,)).copy()

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return ((p - origin) . n [m], n) for world points p_W (..., 3): exact distance."""
        p, lead = _points("p_W", p_W, (3,))
        phi = (p - self.origin) @ self._n
        return phi.reshape(lead), np.broadcast_to(self._n, lead + (3,)).copy()

    def __repr__(self) -> str:
        return (
            f"Slope(angle={self.angle!r}, direction={tuple(self.direction.tolist())}, "
            f"origin={tuple(self.origin.tolist())})"
        )


class Steps(Terrain):
    """A staircase of vertical risers along a horizontal direction.

    With s = (x, y) . direction [m]: the ground is z = height for s < start; tread k
    (k = 1, ..., count) has z = height + k * rise on start + (k-1) run <= s, and the last
    tread extends to infinity (count=None: an endless staircase). rise [m] may be negative
    (stairs down); run > 0 [m] is the tread depth.

    phi is the exact Euclidean signed distance to the profile (treads and risers, edges
    rounded) for points within one run of the surface; farther away only its sign is exact
    (it is then an upper bound of |phi|), which is all contact detection needs.
    """

    def __init__(
        self,
        rise: float,
        run: float,
        direction=(1.0, 0.0),
        start: float = 0.0,
        count: int | None = None,
        height: float = 0.0,
    ):
        self.rise = _finite("rise", rise)
        self.run = _finite("run", run)
        if self.run <= 0.0:
            raise ValueError(f"run must be > 0 [m], got {self.run}")
        self.direction = _unit_direction("direction", direction)
        self.start = _finite("start", start)
        if count is not None:
            if isinstance(count, bool) or not isinstance(count, (int, np.integer)):
                raise TypeError(f"count must be an int or None, got {type(count).__name__}")
            if count < 1:
                raise ValueError(f"count must be >= 1 (or None), got {count}")
        self.count = None if count is None else int(count)
        self.height0 = _finite("height", height)
        self._kmax = 2**40 if self.count is None else self.count

    # tread k spans s in [a_k, b_k) at z_k; riser k (1..count) is at s = a_k, from z_{k-1} to z_k
    def _tread_index(self, s: np.ndarray) -> np.ndarray:
        k = np.floor((s - self.start) / self.run) + 1.0
        return np.clip(k, 0, self._kmax).astype(np.int64)

    def height(self, p_xy) -> np.ndarray:
        """Return the staircase height z [m] at horizontal positions p_xy (..., 2 or 3)."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        k = self._tread_index(p[:, :2] @ self.direction)
        return (self.height0 + k * self.rise).reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the height field's normal (0, 0, 1) (..., 3): treads are horizontal."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), lead + (3,)).copy()

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance [m], outward normal (..., 3)) to the stair profile."""
        p, lead = _points("p_W", p_W, (3,))
        s = p[:, :2] @ self.direction
        z = p[:, 2]
        k0 = self._tread_index(s)
        kmax = self._kmax
        # Candidate features near the point, in the (s, z) plane: treads k0-1..k0+1 (segment
        # [a_k, b_k) at z_k) and risers k0-1..k0+2 (riser k at s = a_k, from z_{k-1} to z_k).
        kt = k0[:, None] + np.arange(-1, 2)[None, :]
        ok_t = (kt >= 0) & (kt <= kmax)
        kt = np.clip(kt, 0, kmax)
        a = np.where(kt == 0, -np.inf, self.start + (kt - 1) * self.run)
        b = np.where(kt == kmax, np.inf, self.start + kt * self.run)
        cs_t = np.clip(s[:, None], a, b)
        cz_t = self.height0 + kt * self.rise
        kr = k0[:, None] + np.arange(-1, 3)[None, :]
        ok_r = (kr >= 1) & (kr <= kmax)
        kr = np.clip(kr, 1, kmax)
        cs_r = self.start + (kr - 1) * self.run
        z_a, z_b = self.height0 + (kr - 1) * self.rise, self.height0 + kr * self.rise
        cz_r = np.clip(z[:, None], np.minimum(z_a, z_b), np.maximum(z_a, z_b))
        cs = np.concatenate([cs_t, cs_r], axis=1)
        cz = np.concatenate([np.broadcast_to(cz_t, cs_t.shape), cz_r], axis=1)
        ok = np.concatenate([ok_t, ok_r], axis=1)
        off_s, off_z = s[:, None] - cs, z[:, None] - cz
        d = np.where(ok, np.hypot(off_s, off_z), np.inf)
        j = np.argmin(d, axis=1)
        rows = np.arange(p.shape[0])
        dist, off_s, off_z = d[rows, j], off_s[rows, j], off_z[rows, j]
        sign = np.where(z >= self.height0 + k0 * self.rise, 1.0, -1.0)  # height field
        # Outward normal: from the closest point toward p (flipped inside); on the surface
        # itself the feature's own normal: up for treads, down the stairs for risers.
        on_surface = dist <= 1e-12
        safe = np.where(on_surface, 1.0, dist)
        ns, nz = sign * off_s / safe, sign * off_z / safe
        riser = j >= kt.shape[1]
        ns = np.where(on_surface, np.where(riser, -np.sign(self.rise), 0.0), ns)
        nz = np.where(on_surface, np.where(riser, 0.0, 1.0), nz)
        n = np.empty_like(p)
        n[:, 0] = ns * self.direction[0]
        n[:, 1] = ns * self.direction[1]
        n[:, 2] = nz
        return (sign * dist).reshape(lead), n.reshape(lead + (3,))

    def __repr__(self) -> str:
        return (
            f"Steps(rise={self.rise!r}, run={self.run!r}, "
            f"direction={tuple(self.direction.tolist())}, start={self.start!r}, "
            f"count={self.count!r}, height={self.height0!r})"
        )
