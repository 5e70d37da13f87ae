"""The ground's interface (`Terrain`), its boxes, and the planar terrains `Flat` and `Slope`.

Each terrain is the region below a surface (a height field; where it jumps, a vertical face
joins the two heights: a riser, a tile side). It answers, vectorized over points:

- ``height(p_xy)``: the surface height z [m] above the horizontal position (x, y);
- ``normal(p_xy)``: the unit surface normal (W) of the height field at (x, y);
- ``phi(p_W)``: the signed distance [m] of world points to the surface, positive above
  (outside the ground), negative inside;
- ``phi_and_normal(p_W)``: phi and the contact normal n_W (m,3), the unit direction from
  the closest surface point to the point (outward), the direction in which the contact
  impulse pushes and about which the friction cone of Eq 69 is taken;
- ``boxes(extent)``: boxes (`TerrainBox`, world poses) whose union is the ground from its
  surface down to at least `BOX_DEPTH` below the surface's lowest point over ``extent``
  (default `EXTENT`: x in [-2, 12] m, y in [-3, 3] m): DrakePlant's collision geometry and
  the Meshcat drawing;
- ``spec`` / ``describe()``: the terrain's spec string (`terrain_from_spec` builds it again;
  None when the grammar cannot say it) and a one-line summary.

Points are arrays (..., 3) (``height``/``normal`` also accept (..., 2)); results have the
leading shape of the input. phi is the Euclidean distance to the surface with risers and tile
sides as faces (edges sharp) for points within `PHI_EXACT` of it; farther away its sign stays
exact and |phi| is an upper bound, which is all contact detection needs.

Imports: numpy.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

EXTENT = ((-2.0, 12.0), (-3.0, 3.0))  # [m] default (x, y) area of boxes(): DrakePlant, Meshcat
BOX_DEPTH = 1.0  # [m] boxes() reach this far below the surface's lowest point over the extent
PHI_EXACT = 0.05  # [m] phi is exact at least this far from the surface
START_X = 0.8  # [m] default x at which a spec's feature starts
MIN_TILE = 0.05  # [m] smallest tile side of `Tiles` (finer tiles make too many boxes)
TILES_LENGTH = 6.0  # [m] length along x of the tiled patch of `Tiles`, from its start
TILES_HALF_WIDTH = 0.6  # [m] the tiled patch covers |y| < this (whole tiles)
PLANE_BOX = (200.0, 200.0, 1.0)  # [m] the box of Flat and Slope (its top face is the plane)
ON_SURFACE = 1e-12  # [m] closer than this a point is on the surface: the face normal is used
ALL_FEATURES = 64  # a profile with at most this many knots tests all its faces at every query


class TerrainBox(NamedTuple):
    """A solid box of the ground: pose = (R_WB (3,3), p_WBo (3,) [m], its center), size (3,) [m].

    size holds the full edge lengths along the box's own axes (the columns of R_WB).
    """

    pose: tuple[np.ndarray, np.ndarray]
    size: np.ndarray


def make_box(R, p, size) -> TerrainBox:
    """Return a TerrainBox of float copies of R (3,3), p (3,) [m] and size (3,) [m]."""
    R = np.array(R, dtype=float)
    return TerrainBox((R, np.array(p, dtype=float)), np.array(size, dtype=float))


def finite(name: str, value) -> float:
    """Return value as a finite float, or raise TypeError/ValueError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def integer(name: str, value, minimum: int) -> int:
    """Return value as an int >= minimum, or raise TypeError/ValueError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def angle_deg(name: str, value, limit: float) -> float:
    """Return a finite angle [rad] with |angle| < limit [rad], or raise naming the argument."""
    a = finite(name, value)
    if abs(a) >= limit:
        raise ValueError(f"{name} must satisfy |{name}| < {limit:.6g} [rad], got {a}")
    return a


def unit_direction(name: str, value) -> np.ndarray:
    """Return a horizontal direction (2,) normalized to unit length, or raise ValueError."""
    d = np.asarray(value, dtype=float)
    if d.shape != (2,):
        raise ValueError(f"{name} must be a horizontal 2-vector (x, y), got shape {d.shape}")
    norm = float(np.hypot(d[0], d[1]))
    if not np.all(np.isfinite(d)) or norm < 1e-12:
        raise ValueError(f"{name} must be finite and nonzero, got {d.tolist()}")
    return d / norm


def as_points(name: str, p, dims: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
    """Return (points (m, k), leading shape) for an array (..., k) with k in dims."""
    p = np.asarray(p, dtype=float)
    if p.ndim == 0 or p.shape[-1] not in dims:
        last = " or ".join(map(str, dims))
        raise ValueError(f"{name} must have shape (..., {last}), got {p.shape}")
    return p.reshape(-1, p.shape[-1]), p.shape[:-1]


def extent_bounds(extent) -> tuple[float, float, float, float]:
    """Return (x_min, x_max, y_min, y_max) [m] of ((x_min, x_max), (y_min, y_max)), checked."""
    e = np.asarray(extent, dtype=float)
    if e.shape != (2, 2) or not np.all(np.isfinite(e)) or not np.all(e[:, 1] > e[:, 0]):
        raise ValueError(f"extent must be ((x_min, x_max), (y_min, y_max)) [m], got {extent!r}")
    return float(e[0, 0]), float(e[0, 1]), float(e[1, 0]), float(e[1, 1])


def fmt(x: float) -> str:
    """Return x [m or deg] as a spec field: 12 significant digits, no trailing zeros."""
    return f"{x:.12g}"


def signed_distance(off: list, d2: np.ndarray, sign: np.ndarray):
    """Return (phi, n, on) from the offsets p - q to the closest surface points q.

    off: the offsets' components (each (m,)) and d2 (m,) their squared length; sign (m,) +1
    outside (above), -1 inside. phi = sign |p - q|, n = sign (p - q) / |p - q| (outward
    either way), on: points on the surface, whose n the caller replaces by the face normal.
    """
    dist = np.sqrt(d2)
    scale = sign / np.maximum(dist, ON_SURFACE)
    return sign * dist, [c * scale for c in off], dist <= ON_SURFACE


def stack_xyz(nx: np.ndarray, ny: np.ndarray, nz: np.ndarray, lead: tuple) -> np.ndarray:
    """Return the components (m,) stacked into an array of shape lead + (3,)."""
    out = np.empty((nx.shape[0], 3))
    out[:, 0], out[:, 1], out[:, 2] = nx, ny, nz
    return out.reshape(lead + (3,))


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

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return boxes (W) whose union is the ground over extent ((x0, x1), (y0, y1)) [m]."""
        raise NotImplementedError(f"{type(self).__name__} does not provide boxes()")

    @property
    def spec(self) -> str | None:
        """The terrain spec that `terrain_from_spec` turns into this terrain, or None."""
        return None

    def describe(self) -> str:
        """Return a one-line human description of the terrain (units m, deg)."""
        return repr(self)


class Flat(Terrain):
    """Horizontal ground z = height [m]."""

    def __init__(self, height: float = 0.0):
        self.height0 = finite("height", height)

    def height(self, p_xy) -> np.ndarray:
        """Return the ground height z [m] (constant) at p_xy (..., 2 or 3)."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        return np.full(lead, self.height0)

    def normal(self, p_xy) -> np.ndarray:
        """Return the ground normal (0, 0, 1) (..., 3) at p_xy."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), lead + (3,)).copy()

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (z - height [m], (0, 0, 1)) for world points p_W (..., 3)."""
        p, lead = as_points("p_W", p_W, (3,))
        n = np.zeros_like(p)
        n[:, 2] = 1.0
        return (p[:, 2] - self.height0).reshape(lead), n.reshape(lead + (3,))

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return one box (W): PLANE_BOX (wider if the extent needs) centered below the origin."""
        x0, x1, y0, y1 = extent_bounds(extent)
        side = max(PLANE_BOX[0], 2.0 * max(abs(x0), abs(x1), abs(y0), abs(y1)))
        thick = PLANE_BOX[2]
        return [make_box(np.eye(3), (0.0, 0.0, self.height0 - 0.5 * thick), (side, side, thick))]

    @property
    def spec(self) -> str | None:
        """'flat' for the ground z = 0 (the grammar has no other flat ground), else None."""
        return "flat" if self.height0 == 0.0 else None

    def describe(self) -> str:
        """Return 'flat ground at z = <height> m'."""
        return f"flat ground at z = {fmt(self.height0)} m"

    def __repr__(self) -> str:
        return f"Flat(height={self.height0!r})"


class Slope(Terrain):
    """An infinite inclined plane through ``origin`` rising at ``angle`` along ``direction``.

    angle [rad], |angle| < pi/2 (negative: descending along direction); direction (2,) the
    horizontal uphill direction (normalized here); origin (3,) [m] a point on the plane.
    height(x, y) = origin_z + tan(angle) * ((x, y) - origin_xy) . direction. (The spec
    ``slope:DEG`` is a `Ramp`: flat ground, then this plane.)
    """

    def __init__(self, angle: float, direction=(1.0, 0.0), origin=(0.0, 0.0, 0.0)):
        self.angle = angle_deg("angle", angle, 0.5 * math.pi - 1e-9)
        self.direction = unit_direction("direction", direction)
        o = np.asarray(origin, dtype=float)
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise ValueError(f"origin must be a finite 3-vector [m], got {origin!r}")
        self.origin = o
        s, c = math.sin(self.angle), math.cos(self.angle)
        self._n = np.array([-s * self.direction[0], -s * self.direction[1], c])
        self._tan = math.tan(self.angle)

    def height(self, p_xy) -> np.ndarray:
        """Return the plane's height z [m] at horizontal positions p_xy (..., 2 or 3)."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        s = (p[:, :2] - self.origin[:2]) @ self.direction
        return (self.origin[2] + self._tan * s).reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the plane's unit normal (-sin a d, cos a) (..., 3) at p_xy."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        return np.broadcast_to(self._n, lead + (3,)).copy()

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return ((p - origin) . n [m], n) for world points p_W (..., 3): exact distance."""
        p, lead = as_points("p_W", p_W, (3,))
        phi = (p - self.origin) @ self._n
        return phi.reshape(lead), np.broadcast_to(self._n, lead + (3,)).copy()

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return one square box (W) whose top face, centered on origin, is the plane.

        Its side is PLANE_BOX's 200 m, or more when the extent's corners need it.
        """
        x0, x1, y0, y1 = extent_bounds(extent)
        corners = np.array([[x0, y0], [x0, y1], [x1, y0], [x1, y1]]) - self.origin[:2]
        reach = float(np.linalg.norm(corners, axis=1).max())
        side = max(PLANE_BOX[0], 2.0 * reach / math.cos(self.angle))
        thick = PLANE_BOX[2]
        n = self._n
        d = np.r_[self.direction, 0.0]
        x_ax = d - n * (d @ n)
        x_ax /= np.linalg.norm(x_ax)
        R = np.column_stack([x_ax, np.cross(n, x_ax), n])
        return [make_box(R, self.origin - 0.5 * thick * n, (side, side, thick))]

    def describe(self) -> str:
        """Return 'plane inclined <deg> deg along (dx, dy) through (x, y, z) m'."""
        d, o = self.direction, self.origin
        return (
            f"plane inclined {fmt(math.degrees(self.angle))} deg along "
            f"({fmt(d[0])}, {fmt(d[1])}) through ({fmt(o[0])}, {fmt(o[1])}, {fmt(o[2])}) m"
        )

    def __repr__(self) -> str:
        return (
            f"Slope(angle={self.angle!r}, direction={tuple(self.direction.tolist())}, "
            f"origin={tuple(self.origin.tolist())})"
        )


# ------------------------------------------------------------------------------ profiles
