"""Terrain: the ground under both plants, its collision boxes and its command-line specs.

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
sides as faces (edges sharp) for points within `PHI_EXACT` of it (profiles and tiles: within
their search window, at least that); farther away its sign stays exact and |phi| is an upper
bound, which is all contact detection needs.

Terrain specs (`terrain_from_spec`, the ``--terrain`` flag; `TERRAIN_SPEC_HELP`): units m
and deg, x forward, y left, z up; the robot starts near x = 0 walking +x and every feature
starts at START_X (default `START_X` = 0.8 m) with flat ground z = 0 before it:

  flat                                  `Flat`
  slope:DEG[,START_X]                   `Ramp`: a plane rising at DEG along +x (< 0: down)
  side-slope:DEG[,START_X]              `SideSlope`: z = tan(DEG) y (DEG > 0: left higher)
  step:HEIGHT[,START_X]                 `Step`: one riser (HEIGHT < 0: down)
  stairs:RISE,RUN[,COUNT[,START_X]]     `Steps`: COUNT (default 5) risers RUN apart
  hole:DEPTH,LENGTH[,START_X]           `Trench`: DEPTH deep from START_X to START_X + LENGTH
  tiles:AMPLITUDE,SIZE,SEED[,START_X]   `Tiles`: square tiles, heights uniform in +-AMPLITUDE

One implementation per geometric idea: `Profile` (height varying along one horizontal
direction, piecewise linear with risers) behind `Ramp`, `Step`, `Steps` and `Trench`;
`Tiles` (a grid of flat-topped columns); `SideSlope` (two quarter-spaces); `Flat` and
`Slope` (one plane each).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

__all__ = [
    "BOX_DEPTH",
    "EXTENT",
    "PHI_EXACT",
    "START_X",
    "TERRAIN_SPEC_HELP",
    "TILES_HALF_WIDTH",
    "TILES_LENGTH",
    "Flat",
    "Profile",
    "Ramp",
    "SideSlope",
    "Slope",
    "Step",
    "Steps",
    "Terrain",
    "TerrainBox",
    "Tiles",
    "Trench",
    "terrain_from_spec",
]

EXTENT = ((-2.0, 12.0), (-3.0, 3.0))  # [m] default (x, y) area of boxes(): DrakePlant, Meshcat
BOX_DEPTH = 1.0  # [m] boxes() reach this far below the surface's lowest point over the extent
PHI_EXACT = 0.05  # [m] phi is exact at least this far from the surface
START_X = 0.8  # [m] default x at which a spec's feature starts
MIN_TILE = 0.05  # [m] smallest tile side of `Tiles` (finer tiles make too many boxes)
TILES_LENGTH = 6.0  # [m] length along x of the tiled patch of `Tiles`, from its start
TILES_HALF_WIDTH = 0.6  # [m] the tiled patch covers |y| < this (whole tiles)
PLANE_BOX = (200.0, 200.0, 1.0)  # [m] the box of Flat and Slope (its top face is the plane)
_ON_SURFACE = 1e-12  # [m] closer than this a point is on the surface: the face normal is used
_ALL_FEATURES = 64  # a profile with at most this many knots tests all its faces at every query

TERRAIN_SPEC_HELP = (
    "the ground (m, deg; x forward, y left; flat z = 0 before START_X, default 0.8 m): "
    "flat | slope:DEG[,START_X] (then a plane rising at DEG along +x, < 0 down) | "
    "side-slope:DEG[,START_X] (then z = tan(DEG) y, DEG > 0 left side higher, joined by a "
    "vertical riser at START_X) | step:HEIGHT[,START_X] (one riser, < 0 down) | "
    "stairs:RISE,RUN[,COUNT[,START_X]] (COUNT risers RUN apart, default 5) | "
    "hole:DEPTH,LENGTH[,START_X] (a trench across the path) | "
    "tiles:AMPLITUDE,SIZE,SEED[,START_X] (square tiles of side SIZE >= 0.05, heights uniform "
    "in +-AMPLITUDE from numpy's default_rng(SEED), over 6 m from START_X and |y| < 0.6 m)"
)


class TerrainBox(NamedTuple):
    """A solid box of the ground: pose = (R_WB (3,3), p_WBo (3,) [m], its center), size (3,) [m].

    size holds the full edge lengths along the box's own axes (the columns of R_WB).
    """

    pose: tuple[np.ndarray, np.ndarray]
    size: np.ndarray


def _box(R, p, size) -> TerrainBox:
    """Return a TerrainBox of float copies of R (3,3), p (3,) [m] and size (3,) [m]."""
    R = np.array(R, dtype=float)
    return TerrainBox((R, np.array(p, dtype=float)), np.array(size, dtype=float))


def _finite(name: str, value) -> float:
    """Return value as a finite float, or raise TypeError/ValueError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def _integer(name: str, value, minimum: int) -> int:
    """Return value as an int >= minimum, or raise TypeError/ValueError naming the argument."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def _angle(name: str, value, limit: float) -> float:
    """Return a finite angle [rad] with |angle| < limit [rad], or raise naming the argument."""
    a = _finite(name, value)
    if abs(a) >= limit:
        raise ValueError(f"{name} must satisfy |{name}| < {limit:.6g} [rad], got {a}")
    return a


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


def _extent(extent) -> tuple[float, float, float, float]:
    """Return (x_min, x_max, y_min, y_max) [m] of ((x_min, x_max), (y_min, y_max)), checked."""
    e = np.asarray(extent, dtype=float)
    if e.shape != (2, 2) or not np.all(np.isfinite(e)) or not np.all(e[:, 1] > e[:, 0]):
        raise ValueError(f"extent must be ((x_min, x_max), (y_min, y_max)) [m], got {extent!r}")
    return float(e[0, 0]), float(e[0, 1]), float(e[1, 0]), float(e[1, 1])


def _num(x: float) -> str:
    """Return x [m or deg] as a spec field: 12 significant digits, no trailing zeros."""
    return f"{x:.12g}"


def _signed(off: list, d2: np.ndarray, sign: np.ndarray):
    """Return (phi, n, on) from the offsets p - q to the closest surface points q.

    off: the offsets' components (each (m,)) and d2 (m,) their squared length; sign (m,) +1
    outside (above), -1 inside. phi = sign |p - q|, n = sign (p - q) / |p - q| (outward
    either way), on: points on the surface, whose n the caller replaces by the face normal.
    """
    dist = np.sqrt(d2)
    scale = sign / np.maximum(dist, _ON_SURFACE)
    return sign * dist, [c * scale for c in off], dist <= _ON_SURFACE


def _xyz(nx: np.ndarray, ny: np.ndarray, nz: np.ndarray, lead: tuple) -> np.ndarray:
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

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return one box (W): PLANE_BOX (wider if the extent needs) centered below the origin."""
        x0, x1, y0, y1 = _extent(extent)
        side = max(PLANE_BOX[0], 2.0 * max(abs(x0), abs(x1), abs(y0), abs(y1)))
        thick = PLANE_BOX[2]
        return [_box(np.eye(3), (0.0, 0.0, self.height0 - 0.5 * thick), (side, side, thick))]

    @property
    def spec(self) -> str | None:
        """'flat' for the ground z = 0 (the grammar has no other flat ground), else None."""
        return "flat" if self.height0 == 0.0 else None

    def describe(self) -> str:
        """Return 'flat ground at z = <height> m'."""
        return f"flat ground at z = {_num(self.height0)} m"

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
        self.angle = _angle("angle", angle, 0.5 * math.pi - 1e-9)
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

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return one square box (W) whose top face, centered on origin, is the plane.

        Its side is PLANE_BOX's 200 m, or more when the extent's corners need it.
        """
        x0, x1, y0, y1 = _extent(extent)
        corners = np.array([[x0, y0], [x0, y1], [x1, y0], [x1, y1]]) - self.origin[:2]
        reach = float(np.linalg.norm(corners, axis=1).max())
        side = max(PLANE_BOX[0], 2.0 * reach / math.cos(self.angle))
        thick = PLANE_BOX[2]
        n = self._n
        d = np.r_[self.direction, 0.0]
        x_ax = d - n * (d @ n)
        x_ax /= np.linalg.norm(x_ax)
        R = np.column_stack([x_ax, np.cross(n, x_ax), n])
        return [_box(R, self.origin - 0.5 * thick * n, (side, side, thick))]

    def describe(self) -> str:
        """Return 'plane inclined <deg> deg along (dx, dy) through (x, y, z) m'."""
        d, o = self.direction, self.origin
        return (
            f"plane inclined {_num(math.degrees(self.angle))} deg along "
            f"({_num(d[0])}, {_num(d[1])}) through ({_num(o[0])}, {_num(o[1])}, {_num(o[2])}) m"
        )

    def __repr__(self) -> str:
        return (
            f"Slope(angle={self.angle!r}, direction={tuple(self.direction.tolist())}, "
            f"origin={tuple(self.origin.tolist())})"
        )


# ------------------------------------------------------------------------------ profiles
class Profile(Terrain):
    """Ground whose height varies along one horizontal direction only: a 1-D profile.

    With s = (x, y) . direction [m] (direction (2,), normalized here): knots s_0 < ... <
    s_{n-1} [m] cut the s axis into n + 1 segments, segment i spanning [s_{i-1}, s_i)
    (s_{-1} = -inf, s_n = +inf) with height z = heights[i] + slopes[i] (s - r_i) [m], r_i =
    s_{i-1} its start (r_0 = s_0, its end; 0 without knots). Where neighbouring segments
    differ at a knot a vertical riser joins them, and the height there is the right one's.
    heights (n+1,) [m]; slopes (n+1,) dz/ds [-], default 0 (flat treads).

    phi is the Euclidean signed distance in the (s, z) plane (segments and risers as faces,
    edges sharp). With at most 64 knots every face is tested: exact everywhere; with more,
    the W segments on either side of the point's own, W chosen from the shortest segment so
    that phi is exact within `exact_distance` [m] (>= PHI_EXACT) of the surface.
    """

    def __init__(self, knots, heights, slopes=None, direction=(1.0, 0.0)):
        s = np.asarray(knots, dtype=float).reshape(-1)
        z = np.asarray(heights, dtype=float).reshape(-1)
        m = np.zeros(s.size + 1) if slopes is None else np.asarray(slopes, dtype=float).ravel()
        if not np.all(np.isfinite(s)) or np.any(np.diff(s) <= 0.0):
            raise ValueError(f"knots must be finite and strictly increasing [m], got {knots!r}")
        for name, arr in (("heights", z), ("slopes", m)):
            if arr.shape != (s.size + 1,) or not np.all(np.isfinite(arr)):
                raise ValueError(
                    f"{name} must hold {s.size + 1} finite values (one per segment), got {arr!r}"
                )
        self.knots, self.heights, self.slopes = s, z, m
        self._ref = np.r_[s[:1] if s.size else [0.0], s]  # r_i
        shortest = float(np.diff(s).min()) if s.size > 1 else math.inf
        self._setup(direction, s.size, shortest)

    # -- the profile's segments and knots, by index (Steps computes them instead) ----------
    def _setup(self, direction, n: int, shortest: float) -> None:
        """Set the direction, the number of knots n and the search window from the shortest
        finite segment [m]; with few knots, every feature is a candidate (precomputed)."""  # noqa: D205
        self.direction = _unit_direction("direction", direction)
        self._n = int(n)
        w = 1 if not math.isfinite(shortest) else max(1, math.ceil(PHI_EXACT / shortest))
        self._window = int(min(w, self._n + 1))
        self._seg_off = np.arange(-self._window, self._window + 1)
        self._riser_off = np.arange(-self._window - 1, self._window + 1)
        self._all = None
        if self._n <= _ALL_FEATURES:  # exact everywhere
            self._all = (
                self._segment_features(np.arange(self._n + 1)[None, :]),
                self._riser_features(np.arange(self._n)[None, :]) if self._n else None,
            )
            self.exact_distance = math.inf
        else:
            self.exact_distance = self._window * shortest

    def _segment_of(self, s: np.ndarray) -> np.ndarray:
        """Return the index (int64) of the segment holding each s [m]: the knots <= s."""
        return np.searchsorted(self.knots, s, side="right")

    def _segment_of_one(self, s: float) -> int:
        """Return the index of the segment holding one s [m]."""
        return int(self._segment_of(np.array([float(s)]))[0])

    def _knot(self, i: np.ndarray) -> np.ndarray:
        """Return the positions s [m] of knots i (0 <= i < n)."""
        return self.knots[i]

    def _lines(self, i: np.ndarray):
        """Return (height at r [m], slope [-], r [m]) of segments i (0 <= i <= n)."""
        return self.heights[i], self.slopes[i], self._ref[i]

    def _z_at(self, i: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Return the height [m] of segment i's line at s [m]."""
        c, m, r = self._lines(i)
        return c + m * (s - r)

    def _bounds(self, i: np.ndarray):
        """Return segment i's ends (a, b) [m] (-inf / +inf for the end segments)."""
        n = self._n
        if n == 0:
            return np.full(i.shape, -np.inf), np.full(i.shape, np.inf)
        a = np.where(i > 0, self._knot(np.clip(i - 1, 0, n - 1)), -np.inf)
        b = np.where(i < n, self._knot(np.clip(i, 0, n - 1)), np.inf)
        return a, b

    def _segment_features(self, i: np.ndarray):
        """Return segments i's (a, b, m, e, 1 / (1 + m^2)): span [m], line z = m s + e."""
        c, m, r = self._lines(i)
        m = np.broadcast_to(np.asarray(m, dtype=float), i.shape)
        a, b = self._bounds(i)
        return a, b, m, c - m * r, 1.0 / (1.0 + m * m)

    def _riser_features(self, i: np.ndarray):
        """Return risers i's (s, z_low, z_high, sign of the jump) [m]: vertical segments."""
        sk = self._knot(i)
        z_left, z_right = self._z_at(i, sk), self._z_at(i + 1, sk)
        return (
            sk,
            np.minimum(z_left, z_right),
            np.maximum(z_left, z_right),
            np.sign(z_right - z_left),
        )

    # -- queries ------------------------------------------------------------------------
    def _s(self, p: np.ndarray) -> np.ndarray:
        return p[:, 0] * self.direction[0] + p[:, 1] * self.direction[1]

    def height(self, p_xy) -> np.ndarray:
        """Return the profile's height z [m] at horizontal positions p_xy (..., 2 or 3)."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        s = self._s(p)
        return self._z_at(self._segment_of(s), s).reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the height field's unit normal (-m d, 1) / |.| (..., 3) (W) at p_xy."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        _, m, _ = self._lines(self._segment_of(self._s(p)))
        m = np.broadcast_to(m, p.shape[:1])
        n = np.stack([-m * self.direction[0], -m * self.direction[1], np.ones_like(m)], axis=1)
        return (n / np.sqrt(1.0 + m * m)[:, None]).reshape(lead + (3,))

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance [m], outward normal (..., 3) in W) to the profile."""
        p, lead = _points("p_W", p_W, (3,))
        s, z = self._s(p), p[:, 2]
        n, rows = self._n, np.arange(p.shape[0])
        k = self._segment_of(s)
        if self._all is None:  # the segments k-W..k+W and the risers at knots k-W-1..k+W
            seg = self._segment_features(np.clip(k[:, None] + self._seg_off, 0, n))
            ris = self._riser_features(np.clip(k[:, None] + self._riser_off, 0, n - 1))
            own = (rows, self._window)
        else:
            seg, ris = self._all
            own = (0, k)
        a, b, m, e, inv = seg
        sc, zc = s[:, None], z[:, None]
        # the closest point of each segment: its line's foot point clamped to the span
        sig = np.minimum(np.maximum((sc + m * (zc - e)) * inv, a), b)
        ds, dz = sc - sig, zc - (m * sig + e)
        if ris is not None:  # the closest point of each riser clamps z to its span
            ds = np.concatenate([ds, sc - ris[0]], axis=1)
            dz = np.concatenate([dz, zc - np.minimum(np.maximum(zc, ris[1]), ris[2])], axis=1)
        d2 = ds * ds + dz * dz
        j = np.argmin(d2, axis=1)
        sign = (z >= m[own] * s + e[own]) * 2.0 - 1.0
        phi, (ns, nz), on = _signed([ds[rows, j], dz[rows, j]], d2[rows, j], sign)
        if on.any():  # the face's own normal: up a segment, toward the lower side of a riser
            nseg = m.shape[1]
            mj = np.broadcast_to(m, (p.shape[0], nseg))[rows, np.minimum(j, nseg - 1)]
            fs, fz = -mj / np.sqrt(1.0 + mj * mj), 1.0 / np.sqrt(1.0 + mj * mj)
            if ris is not None:
                jump = np.broadcast_to(ris[3], (p.shape[0], ris[3].shape[1]))
                jump = jump[rows, np.clip(j - nseg, 0, jump.shape[1] - 1)]
                riser = (j >= nseg) & (jump != 0.0)
                fs, fz = np.where(riser, -jump, fs), np.where(riser, 0.0, fz)
            ns, nz = np.where(on, fs, ns), np.where(on, fz, nz)
        d = self.direction
        return phi.reshape(lead), _xyz(ns * d[0], ns * d[1], nz, lead)

    # -- boxes --------------------------------------------------------------------------
    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return boxes (W): one per segment over the extent, two for a sloped one.

        A flat segment is a box from its height down to the common bottom (BOX_DEPTH below the
        lowest height over the extent); a sloped one a box tilted with it (its top face the
        segment, reaching the bottom under its higher end) on a box up to its lower end's
        height, which fills the wedge under the tilted box's end face. The tilted box's other
        end face leans out under the neighbouring ground; boxes() raises ValueError when that
        ground is lower than the face there (e.g. a drop right after an uphill segment) or a
        slope is 45 deg or steeper.
        """
        x0, x1, y0, y1 = _extent(extent)
        d = self.direction
        perp = np.array([-d[1], d[0]])
        corners = np.array([[x0, y0], [x0, y1], [x1, y0], [x1, y1]])
        s_c, w_c = corners @ d, corners @ perp
        s_lo, s_hi, w_lo, w_hi = s_c.min(), s_c.max(), w_c.min(), w_c.max()
        k = np.arange(self._segment_of_one(s_lo), self._segment_of_one(s_hi) + 1)
        a, b = self._bounds(k)
        a, b = np.maximum(a, s_lo), np.minimum(b, s_hi)
        keep = b > a
        k, a, b = k[keep], a[keep], b[keep]
        za, zb = self._z_at(k, a), self._z_at(k, b)
        _, m, _ = self._lines(k)
        m = np.broadcast_to(m, k.shape)
        z_bot = float(min(za.min(), zb.min())) - BOX_DEPTH
        width, w_mid = w_hi - w_lo, 0.5 * (w_lo + w_hi)
        yaw = np.array([[d[0], -d[1], 0.0], [d[1], d[0], 0.0], [0.0, 0.0, 1.0]])

        def place(s_mid, z_mid):
            return np.r_[s_mid * d + w_mid * perp, z_mid]

        out = []
        for i in range(k.size):
            top_lo = min(za[i], zb[i])
            if m[i] != 0.0:
                out.append(self._tilted_box(a[i], b[i], za[i], zb[i], z_bot, width, place))
            if top_lo > z_bot:  # the flat segment, or the support under a sloped one
                size = (b[i] - a[i], width, top_lo - z_bot)
                out.append(_box(yaw, place(0.5 * (a[i] + b[i]), 0.5 * (top_lo + z_bot)), size))
        return out

    def _tilted_box(self, a, b, za, zb, z_bot, width, place) -> TerrainBox:
        """Return the box whose top face is the sloped segment (a, za)-(b, zb) [m]."""
        alpha = math.atan2(zb - za, b - a)
        if abs(alpha) >= 0.25 * math.pi:
            raise ValueError(f"{self!r}: boxes() needs slopes below 45 deg, got {alpha} rad")
        ca, sa = math.cos(alpha), math.sin(alpha)
        thick = ca * (max(za, zb) - z_bot)  # reaches z_bot under the higher end
        # The end face at the higher end leans out by thick * |sin a| over the neighbour.
        s_end, z_end, out_dir = (b, zb, 1.0) if alpha > 0 else (a, za, -1.0)
        self._check_ground_above(s_end, z_end, out_dir, thick * abs(sa), 1.0 / math.tan(abs(alpha)))
        d = self.direction
        x_ax = np.r_[ca * d, sa]
        z_ax = np.r_[-sa * d, ca]
        R = np.column_stack([x_ax, np.cross(z_ax, x_ax), z_ax])
        top = place(0.5 * (a + b), 0.5 * (za + zb))
        return _box(R, top - 0.5 * thick * z_ax, (math.hypot(b - a, zb - za), width, thick))

    def _check_ground_above(self, s0, z0, out_dir, reach, cot) -> None:
        """Raise ValueError unless the ground beyond s0 (toward out_dir) over reach [m] stays
        above the line z = z0 - cot |s - s0| (a tilted box's end face)."""  # noqa: D205
        lo, hi = sorted((s0, s0 + out_dir * reach))
        n = self._n
        ends = np.array([lo, hi])
        s, z = [lo, hi], list(self._z_at(self._segment_of(ends), ends))
        if n:
            i = np.arange(max(self._segment_of_one(lo) - 1, 0), min(self._segment_of_one(hi), n))
            sk = self._knot(i)
            inside = (sk >= lo) & (sk <= hi)
            i, sk = i[inside], sk[inside]
            s += [*sk, *sk]
            z += [*self._z_at(i, sk), *self._z_at(i + 1, sk)]
        s, z = np.array(s), np.array(z)
        line = z0 - cot * np.abs(s - s0)
        bad = z < line - 1e-9
        if bad.any():
            raise ValueError(
                f"{self!r}: boxes() cannot represent the ground at s = {s[bad][0]:.6g} m: the "
                "tilted box of the sloped segment before it would stick out"
            )

    def __repr__(self) -> str:
        return (
            f"Profile(knots={self.knots.tolist()}, heights={self.heights.tolist()}, "
            f"slopes={self.slopes.tolist()}, direction={tuple(self.direction.tolist())})"
        )


def _along_x(direction: np.ndarray) -> bool:
    return bool(direction[0] == 1.0 and direction[1] == 0.0)


class Ramp(Profile):
    """Flat ground z = 0 up to s = start [m], then a plane rising at angle [rad] (< 0: down).

    |angle| < pi/4; s = (x, y) . direction. The spec ``slope:DEG[,START_X]``.
    """

    def __init__(self, angle: float, start: float = START_X, direction=(1.0, 0.0)):
        self.angle = _angle("angle", angle, 0.25 * math.pi)
        self.start = _finite("start", start)
        super().__init__([self.start], [0.0, 0.0], [0.0, math.tan(self.angle)], direction)

    @property
    def spec(self) -> str | None:
        """'slope:DEG,START_X' along +x, else None."""
        if not _along_x(self.direction):
            return None
        return f"slope:{_num(math.degrees(self.angle))},{_num(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'flat to x = 0.8 m, then a 10 deg slope up'."""
        deg = math.degrees(self.angle)
        way = "up" if deg > 0 else "down" if deg < 0 else "(level)"
        return f"flat to x = {_num(self.start)} m, then a {_num(abs(deg))} deg slope {way}"

    def __repr__(self) -> str:
        return (
            f"Ramp(angle={self.angle!r}, start={self.start!r}, "
            f"direction={tuple(self.direction.tolist())})"
        )


class Step(Profile):
    """Flat ground z = 0 up to s = start [m], then z = height [m] (< 0: a step down).

    s = (x, y) . direction. The spec ``step:HEIGHT[,START_X]``.
    """

    def __init__(self, height: float, start: float = START_X, direction=(1.0, 0.0)):
        self.rise = _finite("height", height)
        self.start = _finite("start", start)
        super().__init__([self.start], [0.0, self.rise], None, direction)

    @property
    def spec(self) -> str | None:
        """'step:HEIGHT,START_X' along +x, else None."""
        return f"step:{_num(self.rise)},{_num(self.start)}" if _along_x(self.direction) else None

    def describe(self) -> str:
        """Return e.g. 'a 0.05 m step up at x = 0.8 m'."""
        way = "up" if self.rise > 0 else "down" if self.rise < 0 else "(level)"
        return f"a {_num(abs(self.rise))} m step {way} at x = {_num(self.start)} m"

    def __repr__(self) -> str:
        return (
            f"Step(height={self.rise!r}, start={self.start!r}, "
            f"direction={tuple(self.direction.tolist())})"
        )


class Trench(Profile):
    """A trench depth [m] > 0 deep across the path, from s = start to start + length [m].

    Flat ground z = 0 elsewhere; s = (x, y) . direction. The spec ``hole:DEPTH,LENGTH``.
    """

    def __init__(self, depth: float, length: float, start: float = START_X, direction=(1.0, 0.0)):
        self.depth = _finite("depth", depth)
        self.length = _finite("length", length)
        if self.depth <= 0.0:
            raise ValueError(f"depth must be > 0 [m], got {self.depth}")
        if self.length <= 0.0:
            raise ValueError(f"length must be > 0 [m], got {self.length}")
        self.start = _finite("start", start)
        knots = [self.start, self.start + self.length]
        super().__init__(knots, [0.0, -self.depth, 0.0], None, direction)

    @property
    def spec(self) -> str | None:
        """'hole:DEPTH,LENGTH,START_X' along +x, else None."""
        if not _along_x(self.direction):
            return None
        return f"hole:{_num(self.depth)},{_num(self.length)},{_num(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'a 0.05 m deep, 0.1 m long hole from x = 0.8 m'."""
        return (
            f"a {_num(self.depth)} m deep, {_num(self.length)} m long hole from "
            f"x = {_num(self.start)} m"
        )

    def __repr__(self) -> str:
        return (
            f"Trench(depth={self.depth!r}, length={self.length!r}, start={self.start!r}, "
            f"direction={tuple(self.direction.tolist())})"
        )


class Steps(Profile):
    """A staircase of vertical risers along a horizontal direction.

    With s = (x, y) . direction [m]: the ground is z = height for s < start; tread k
    (k = 1, ..., count) has z = height + k * rise on start + (k-1) run <= s, and the last
    tread extends to infinity (count=None: an endless staircase). rise [m] may be negative
    (stairs down); run > 0 [m] is the tread depth. A `Profile` whose knots are computed (so
    it can be endless); phi is exact everywhere for count <= 64, else within
    max(PHI_EXACT, run) of the surface. The spec ``stairs:RISE,RUN[,COUNT[,START_X]]``.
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
        self.start = _finite("start", start)
        if count is not None:
            if isinstance(count, bool) or not isinstance(count, (int, np.integer)):
                raise TypeError(f"count must be an int or None, got {type(count).__name__}")
            if count < 1:
                raise ValueError(f"count must be >= 1 (or None), got {count}")
        self.count = None if count is None else int(count)
        self.height0 = _finite("height", height)
        self._setup(direction, 2**40 if self.count is None else self.count, self.run)

    # tread k spans [start + (k-1) run, start + k run) at height0 + k rise; riser i at knot i
    def _segment_of(self, s: np.ndarray) -> np.ndarray:
        k = np.floor((np.asarray(s) - self.start) / self.run) + 1.0
        return np.clip(k, 0, self._n).astype(np.int64)

    def _knot(self, i: np.ndarray) -> np.ndarray:
        return self.start + i * self.run

    def _lines(self, i: np.ndarray):
        return self.height0 + i * self.rise, 0.0, 0.0

    @property
    def spec(self) -> str | None:
        """'stairs:RISE,RUN,COUNT,START_X' (along +x from z = 0, finite count), else None."""
        if not _along_x(self.direction) or self.height0 != 0.0 or self.count is None:
            return None
        return f"stairs:{_num(self.rise)},{_num(self.run)},{self.count},{_num(self.start)}"

    def describe(self) -> str:
        """Return e.g. '5 stairs up (rise 0.05 m, run 0.3 m) from x = 0.8 m'."""
        way = "up" if self.rise > 0 else "down" if self.rise < 0 else "(level)"
        count = "endless" if self.count is None else str(self.count)
        return (
            f"{count} stairs {way} (rise {_num(abs(self.rise))} m, run {_num(self.run)} m) "
            f"from s = {_num(self.start)} m along ({_num(self.direction[0])}, "
            f"{_num(self.direction[1])})"
        )

    def __repr__(self) -> str:
        return (
            f"Steps(rise={self.rise!r}, run={self.run!r}, "
            f"direction={tuple(self.direction.tolist())}, start={self.start!r}, "
            f"count={self.count!r}, height={self.height0!r})"
        )


# ---------------------------------------------------------------------------- side slope
class SideSlope(Terrain):
    """Flat ground z = 0 for x < start [m], then the plane z = tan(angle) y tilted about x.

    angle [rad], |angle| < pi/4; angle > 0 raises the left side (+y). The transition is a
    vertical riser at x = start of height tan(angle) y: up on the higher side, down on the
    lower one (+-16 mm under feet at y = +-0.09 m for 10 deg). It is exact in boxes (no
    twisted surface), and a sole crossing it meets a small step. The spec
    ``side-slope:DEG[,START_X]``. phi is exact everywhere (two quarter-spaces).
    """

    def __init__(self, angle: float, start: float = START_X):
        self.angle = _angle("angle", angle, 0.25 * math.pi)
        self.start = _finite("start", start)
        self._tan, self._sin, self._cos = (f(self.angle) for f in (math.tan, math.sin, math.cos))
        self._n = np.array([0.0, -self._sin, self._cos])

    def height(self, p_xy) -> np.ndarray:
        """Return z [m]: 0 for x < start, tan(angle) y from x = start on, at p_xy (..., 2 or 3)."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        return np.where(p[:, 0] >= self.start, self._tan * p[:, 1], 0.0).reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the height field's normal (..., 3) (W): +z, then (0, -sin a, cos a)."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        n = np.where((p[:, 0] >= self.start)[:, None], self._n, [0.0, 0.0, 1.0])
        return n.reshape(lead + (3,))

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance [m], outward normal (..., 3) in W): exact everywhere.

        The ground is {x <= start, z <= 0} U {x >= start, n . p <= 0} and the air the same
        with the inequalities on z and n . p reversed: each piece's two bounding normals
        are orthogonal, so its closest point clamps them one at a time.
        """
        p, lead = _points("p_W", p_W, (3,))
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        x0, sn, cs = self.start, self._sin, self._cos
        npz = cs * z - sn * y  # n . p: height above the tilted plane along n
        outside = z >= np.where(x >= x0, self._tan * y, 0.0)
        # flat piece: clamp x to <= x0 and z to the ground (outside) / air (inside) side
        dx1 = np.maximum(x - x0, 0.0)
        dz1 = np.where(outside, np.maximum(z, 0.0), np.minimum(z, 0.0))
        # tilted piece: clamp x to >= x0 and move along n onto the plane's correct side
        dx2 = np.minimum(x - x0, 0.0)
        dn2 = np.where(outside, np.maximum(npz, 0.0), np.minimum(npz, 0.0))
        d1, d2 = dx1 * dx1 + dz1 * dz1, dx2 * dx2 + dn2 * dn2
        first = d1 <= d2
        off = [np.where(first, dx1, dx2), np.where(first, 0.0, -sn * dn2),
               np.where(first, dz1, cs * dn2)]  # fmt: skip
        phi, n, on = _signed(off, np.where(first, d1, d2), outside * 2.0 - 1.0)
        if on.any():  # the top faces; on the riser, toward its lower side
            ty = self._tan * y
            at = x == x0
            tilted = (x > x0) | (at & (np.abs(z - ty) <= _ON_SURFACE))
            riser = at & ~tilted & (np.abs(z) > _ON_SURFACE) & on
            top = on & ~riser
            n[0] = np.where(riser, -np.sign(ty), np.where(top, 0.0, n[0]))
            n[1] = np.where(top, np.where(tilted, self._n[1], 0.0), np.where(riser, 0.0, n[1]))
            n[2] = np.where(top, np.where(tilted, self._n[2], 1.0), np.where(riser, 0.0, n[2]))
        return phi.reshape(lead), _xyz(*n, lead)

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return boxes (W): the flat ground before start, a box tilted about x after it.

        The tilted box's top face is the plane over the extent's y range, its x faces are
        vertical (the riser at x = start is exact), it reaches BOX_DEPTH below the lowest
        surface point under its higher side, and its side faces lie outside the y range.
        """
        x0, x1, y0, y1 = _extent(extent)
        xs, t, sn, cs = self.start, self._tan, self._sin, self._cos
        z_bot = min(0.0, t * y0, t * y1) - BOX_DEPTH
        out = []
        if x0 < xs:
            xb = min(x1, xs)
            out.append(_box(np.eye(3), (0.5 * (x0 + xb), 0.5 * (y0 + y1), 0.5 * z_bot),
                            (xb - x0, y1 - y0, -z_bot)))  # fmt: skip
        if x1 > xs:
            xa = max(x0, xs)
            thick = cs * (max(t * y0, t * y1) - z_bot)
            half = (0.5 * (y1 - y0) + thick * abs(sn)) / cs  # side faces clear of [y0, y1]
            R = np.array([[1.0, 0.0, 0.0], [0.0, cs, -sn], [0.0, sn, cs]])
            yc = 0.5 * (y0 + y1)
            top = np.array([0.5 * (xa + x1), yc, t * yc])
            out.append(_box(R, top - 0.5 * thick * self._n, (x1 - xa, 2.0 * half, thick)))
        return out

    @property
    def spec(self) -> str | None:
        """'side-slope:DEG,START_X'."""
        return f"side-slope:{_num(math.degrees(self.angle))},{_num(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'flat to x = 0.8 m, then tilted 5 deg about x, left side higher'."""
        deg = math.degrees(self.angle)
        side = "left side higher" if deg > 0 else "right side higher" if deg < 0 else "level"
        return f"flat to x = {_num(self.start)} m, then tilted {_num(abs(deg))} deg about x, {side}"

    def __repr__(self) -> str:
        return f"SideSlope(angle={self.angle!r}, start={self.start!r})"


# ---------------------------------------------------------------------------------- tiles
class Tiles(Terrain):
    """Flat ground z = 0 with a patch of square tiles of random heights from x = start [m].

    Tile (i, j) covers x in [start + i size, start + (i+1) size), y in [j size, (j+1) size);
    the patch holds the whole tiles over x in [start, start + TILES_LENGTH) and |y| <
    TILES_HALF_WIDTH (6 m along the path, 1.2 m wide: DrakePlant registers one box per tile
    and SceneGraph's registration time grows with the square of their number). A tile's
    height is uniform in [-amplitude, amplitude] [m], drawn as ``default_rng(seed).uniform(
    -amplitude, amplitude, (n_x, n_y))`` (i then j: the same in every process); z = 0
    around the patch. Each tile is a column with vertical sides; phi is exact within
    max(PHI_EXACT, size) of the surface (the search looks at the columns within
    ceil(PHI_EXACT / size) tiles). amplitude >= 0 [m], size >= MIN_TILE [m], seed >= 0 (int).
    The spec ``tiles:AMPLITUDE,SIZE,SEED[,START_X]``.
    """

    def __init__(self, amplitude: float, size: float, seed: int, start: float = START_X):
        self.amplitude = _finite("amplitude", amplitude)
        if self.amplitude < 0.0:
            raise ValueError(f"amplitude must be >= 0 [m], got {self.amplitude}")
        self.size = _finite("size", size)
        if self.size < MIN_TILE:
            raise ValueError(f"size must be >= {MIN_TILE} [m], got {self.size}")
        self.seed = _integer("seed", seed, 0)
        self.start = _finite("start", start)
        S = self.size
        nx = math.ceil(TILES_LENGTH / S - 1e-9)
        self._j0 = math.floor(-TILES_HALF_WIDTH / S + 1e-9)
        ny = math.ceil(TILES_HALF_WIDTH / S - 1e-9) - self._j0
        # the patch [x_a, x_b) x [y_a, y_b) [m]
        self.patch = ((self.start, self.start + nx * S), (self._j0 * S, (self._j0 + ny) * S))
        rng = np.random.default_rng(self.seed)
        self.tile_heights = rng.uniform(-self.amplitude, self.amplitude, size=(nx, ny))
        self.tile_heights.setflags(write=False)
        # Search window: the (2w+1)^2 tiles around the point's own. The heights are looked up
        # in a copy padded with 2w+1 rings of zero tiles: a window whose center is clamped
        # into it sees only the zero ground, as it should off the tiled area.
        w = max(1, math.ceil(PHI_EXACT / S))
        self.exact_distance = w * S
        q = 2 * w + 1
        self._padded = np.zeros((nx + 2 * q, ny + 2 * q))
        self._padded[q : q + nx, q : q + ny] = self.tile_heights
        self._pad, self._w = q, w
        di, dj = (a.ravel() for a in np.meshgrid(np.arange(-w, w + 1), np.arange(-w, w + 1),
                                                 indexing="ij"))  # fmt: skip
        self._flat_off = di * self._padded.shape[1] + dj
        # offset of the point from tile (i + di)'s nearest x: e_x [di != 0] + c(di), e_x the
        # point's offset in its own tile (likewise in y)
        self._dx_mask, self._dx_const = (di != 0).astype(float), S * np.where(di < 0, -di - 1, -di)
        self._dy_mask, self._dy_const = (dj != 0).astype(float), S * np.where(dj < 0, -dj - 1, -dj)
        self._sign_di, self._sign_dj = np.sign(di).astype(float), np.sign(dj).astype(float)

    def _lookup(self, x: np.ndarray, y: np.ndarray):
        """Return (flat index of each point's tile in the padded heights, e_x, e_y [m])."""
        S = self.size
        fi = np.floor((x - self.start) / S)
        fj = np.floor(y / S)
        lim = np.array(self._padded.shape) - 1 - self._w
        ic = np.minimum(np.maximum(fi + self._pad, self._w), lim[0]).astype(np.int64)
        jc = np.minimum(np.maximum(fj - self._j0 + self._pad, self._w), lim[1]).astype(np.int64)
        return ic * self._padded.shape[1] + jc, x - self.start - fi * S, y - fj * S

    def height(self, p_xy) -> np.ndarray:
        """Return the tile height z [m] at horizontal positions p_xy (..., 2 or 3)."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        center, _, _ = self._lookup(p[:, 0], p[:, 1])
        return self._padded.ravel()[center].reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the height field's normal (0, 0, 1) (..., 3): tile tops are horizontal."""
        p, lead = _points("p_xy", p_xy, (2, 3))
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), lead + (3,)).copy()

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance [m], outward normal (..., 3) in W) to the tiled surface.

        Above the surface, the distance to the nearest ground column (tile x (-inf, h]);
        below it, to the nearest air column (tile x [h, inf)): both unions of boxes, whose
        closest points clamp the point's coordinates.
        """
        p, lead = _points("p_W", p_W, (3,))
        z = p[:, 2]
        center, ex, ey = self._lookup(p[:, 0], p[:, 1])
        heights = self._padded.ravel()
        outside = z >= heights[center]
        hc = heights[center[:, None] + self._flat_off]
        dx = ex[:, None] * self._dx_mask + self._dx_const
        dy = ey[:, None] * self._dy_mask + self._dy_const
        sign = outside * 2.0 - 1.0
        dz = z[:, None] - hc
        dz = np.maximum(dz * sign[:, None], 0.0) * sign[:, None]  # to the top, if beyond it
        d2 = dx * dx + dy * dy + dz * dz
        k = np.argmin(d2, axis=1)
        rows = np.arange(p.shape[0])
        phi, n, on = _signed([dx[rows, k], dy[rows, k], dz[rows, k]], d2[rows, k], sign)
        if on.any():  # on a top: +z; on a side: out of the ground column / into the air one
            top = on & (z == hc[rows, k])
            side = on & ~top
            fx, fy = -self._sign_di[k] * sign, -self._sign_dj[k] * sign
            norm = np.sqrt(fx * fx + fy * fy)
            norm[norm == 0.0] = 1.0
            n[0] = np.where(top, 0.0, np.where(side, fx / norm, n[0]))
            n[1] = np.where(top, 0.0, np.where(side, fy / norm, n[1]))
            n[2] = np.where(top, 1.0, np.where(side, 0.0, n[2]))
        return phi.reshape(lead), _xyz(*n, lead)

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return boxes (W): a column per tile of the patch, up to 4 flat boxes around it.

        Over the extent; every box reaches down to BOX_DEPTH below the surface's lowest point.
        """
        x0, x1, y0, y1 = _extent(extent)
        S = self.size
        (xa, xb), (ya, yb) = self.patch
        nx, ny = self.tile_heights.shape
        lo = min(0.0, float(self.tile_heights.min()) if self.tile_heights.size else 0.0)
        z_bot = lo - BOX_DEPTH
        eye = np.eye(3)

        def column(a, b, c, e, top):  # x in [a, b], y in [c, e], z in [z_bot, top]
            return _box(eye, (0.5 * (a + b), 0.5 * (c + e), 0.5 * (top + z_bot)),
                        (b - a, e - c, top - z_bot))  # fmt: skip

        out = []
        mx0, mx1 = max(x0, xa), min(x1, xb)  # the patch's x range within the extent
        for a, b, c, e in (
            (x0, min(x1, xa), y0, y1),  # before the patch
            (max(x0, xb), x1, y0, y1),  # after it
            (mx0, mx1, y0, min(y1, ya)),  # on its right (-y)
            (mx0, mx1, max(y0, yb), y1),  # on its left (+y)
        ):
            if b > a and e > c:
                out.append(column(a, b, c, e, 0.0))
        i = np.arange(nx)
        j = np.arange(ny)
        ax, bx = np.maximum(xa + i * S, x0), np.minimum(xa + (i + 1) * S, x1)
        ay, by = np.maximum(ya + j * S, y0), np.minimum(ya + (j + 1) * S, y1)
        for ii in np.flatnonzero(bx > ax):
            for jj in np.flatnonzero(by > ay):
                out.append(column(ax[ii], bx[ii], ay[jj], by[jj], self.tile_heights[ii, jj]))
        return out

    @property
    def spec(self) -> str | None:
        """'tiles:AMPLITUDE,SIZE,SEED,START_X'."""
        return f"tiles:{_num(self.amplitude)},{_num(self.size)},{self.seed},{_num(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'random tiles from x = 0.8 m: 0.1 m squares, heights +-0.02 m (seed 1)'."""
        return (
            f"random tiles from x = {_num(self.start)} m: {_num(self.size)} m squares, "
            f"heights +-{_num(self.amplitude)} m (seed {self.seed})"
        )

    def __repr__(self) -> str:
        return (
            f"Tiles(amplitude={self.amplitude!r}, size={self.size!r}, seed={self.seed!r}, "
            f"start={self.start!r})"
        )


# ---------------------------------------------------------------------------------- specs
def _spec_error(spec: str, message: str) -> ValueError:
    return ValueError(f"terrain spec {spec!r}: {message}")


def _field(spec: str, name: str, text: str, kind: str = "number") -> float | int:
    """Return a spec field as a finite float (kind "number") or an int (kind "integer")."""
    try:
        value = int(text) if kind == "integer" else float(text)
    except ValueError:
        raise _spec_error(spec, f"{name} must be {'an' if kind == 'integer' else 'a'} {kind}, "
                          f"got {text!r}") from None  # fmt: skip
    if not math.isfinite(value):
        raise _spec_error(spec, f"{name} must be finite, got {text!r}")
    return value


# kind: (required fields, optional fields with their defaults, integer fields)
_GRAMMAR = {
    "flat": ((), (), ()),
    "slope": (("DEG",), (("START_X", START_X),), ()),
    "side-slope": (("DEG",), (("START_X", START_X),), ()),
    "step": (("HEIGHT",), (("START_X", START_X),), ()),
    "stairs": (("RISE", "RUN"), (("COUNT", 5), ("START_X", START_X)), ("COUNT",)),
    "hole": (("DEPTH", "LENGTH"), (("START_X", START_X),), ()),
    "tiles": (("AMPLITUDE", "SIZE", "SEED"), (("START_X", START_X),), ("SEED",)),
}
_CHECKS = {  # name: (condition, what it must be)
    "DEG": (lambda v: abs(v) < 45.0, "in (-45, 45) [deg]"),
    "RUN": (lambda v: v > 0.0, "> 0 [m]"),
    "COUNT": (lambda v: v >= 1, ">= 1"),
    "DEPTH": (lambda v: v > 0.0, "> 0 [m]"),
    "LENGTH": (lambda v: v > 0.0, "> 0 [m]"),
    "AMPLITUDE": (lambda v: v >= 0.0, ">= 0 [m]"),
    "SIZE": (lambda v: v >= MIN_TILE, f">= {MIN_TILE} [m]"),
    "SEED": (lambda v: v >= 0, ">= 0"),
}


def terrain_from_spec(spec: str) -> Terrain:
    """Return the Terrain (W) a spec string describes (grammar: module docstring, units m, deg).

    Raises ValueError with a one-line message naming the problem: an unknown kind, a wrong
    number of fields, a field that is not a (finite) number or an integer where one is
    needed, or a value out of range.
    """
    if not isinstance(spec, str):
        raise TypeError(f"terrain spec must be a string, got {type(spec).__name__}")
    text = spec.strip()
    kind, colon, rest = text.partition(":")
    kind = kind.strip().lower()
    if kind not in _GRAMMAR:
        raise _spec_error(spec, f"unknown kind {kind!r} (one of {', '.join(_GRAMMAR)})")
    required, optional, integers = _GRAMMAR[kind]
    fields = [f.strip() for f in rest.split(",")] if colon else []
    names = [*required, *(name for name, _ in optional)]
    if not required and not optional and fields:
        raise _spec_error(spec, f"{kind} takes no fields, got {len(fields)}")
    if not len(required) <= len(fields) <= len(names):
        usage = kind + ":" + ",".join(required) + "".join(f"[,{n}" for n, _ in optional)
        usage += "]" * len(optional)
        raise _spec_error(spec, f"expected {usage} ({len(required)} to {len(names)} fields), "
                          f"got {len(fields)}")  # fmt: skip
    values = dict(optional)
    for name, field in zip(names, fields, strict=False):
        values[name] = _field(spec, name, field, "integer" if name in integers else "number")
    for name, value in values.items():
        if name in _CHECKS and not _CHECKS[name][0](value):
            raise _spec_error(spec, f"{name} must be {_CHECKS[name][1]}, got {value:g}")
    v, x0 = values, values.get("START_X")
    if kind == "flat":
        return Flat()
    if kind == "slope":
        return Ramp(math.radians(v["DEG"]), x0)
    if kind == "side-slope":
        return SideSlope(math.radians(v["DEG"]), x0)
    if kind == "step":
        return Step(v["HEIGHT"], x0)
    if kind == "stairs":
        return Steps(v["RISE"], v["RUN"], start=x0, count=v["COUNT"])
    if kind == "hole":
        return Trench(v["DEPTH"], v["LENGTH"], x0)
    return Tiles(v["AMPLITUDE"], v["SIZE"], v["SEED"], x0)
