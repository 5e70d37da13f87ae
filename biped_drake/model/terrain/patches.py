"""Terrains that vary across the path or in patches: `SideSlope` and `Tiles`.

`SideSlope` tilts the ground about the x axis after a start line (two quarter-spaces);
`Tiles` is a patch of square flat-topped columns of seeded random heights.

Imports: numpy, biped_drake.model.terrain.base.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake.model.terrain.base import (
    BOX_DEPTH,
    EXTENT,
    MIN_TILE,
    ON_SURFACE,
    PHI_EXACT,
    START_X,
    TILES_HALF_WIDTH,
    TILES_LENGTH,
    Terrain,
    TerrainBox,
    angle_deg,
    as_points,
    extent_bounds,
    finite,
    fmt,
    integer,
    make_box,
    signed_distance,
    stack_xyz,
)


class SideSlope(Terrain):
    """Flat ground z = 0 for x < start [m], then the plane z = tan(angle) y tilted about x.

    angle [rad], |angle| < pi/4; angle > 0 raises the left side (+y). The transition is a
    vertical riser at x = start of height tan(angle) y: up on the higher side, down on the
    lower one (+-16 mm under feet at y = +-0.09 m for 10 deg). It is exact in boxes (no
    twisted surface), and a sole crossing it meets a small step. The spec
    ``side-slope:DEG[,START_X]``. phi is exact everywhere (two quarter-spaces).
    """

    def __init__(self, angle: float, start: float = START_X):
        self.angle = angle_deg("angle", angle, 0.25 * math.pi)
        self.start = finite("start", start)
        self._tan, self._sin, self._cos = (f(self.angle) for f in (math.tan, math.sin, math.cos))
        self._n = np.array([0.0, -self._sin, self._cos])

    def height(self, p_xy) -> np.ndarray:
        """Return z [m]: 0 for x < start, tan(angle) y from x = start on, at p_xy (..., 2 or 3)."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        return np.where(p[:, 0] >= self.start, self._tan * p[:, 1], 0.0).reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the height field's normal (..., 3) (W): +z, then (0, -sin a, cos a)."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        n = np.where((p[:, 0] >= self.start)[:, None], self._n, [0.0, 0.0, 1.0])
        return n.reshape(lead + (3,))

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance [m], outward normal (..., 3) in W): exact everywhere.

        The ground is {x <= start, z <= 0} U {x >= start, n . p <= 0} and the air the same
        with the inequalities on z and n . p reversed: each piece's two bounding normals
        are orthogonal, so its closest point clamps them one at a time.
        """
        p, lead = as_points("p_W", p_W, (3,))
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
        phi, n, on = signed_distance(off, np.where(first, d1, d2), outside * 2.0 - 1.0)
        if on.any():  # the top faces; on the riser, toward its lower side
            ty = self._tan * y
            at = x == x0
            tilted = (x > x0) | (at & (np.abs(z - ty) <= ON_SURFACE))
            riser = at & ~tilted & (np.abs(z) > ON_SURFACE) & on
            top = on & ~riser
            n[0] = np.where(riser, -np.sign(ty), np.where(top, 0.0, n[0]))
            n[1] = np.where(top, np.where(tilted, self._n[1], 0.0), np.where(riser, 0.0, n[1]))
            n[2] = np.where(top, np.where(tilted, self._n[2], 1.0), np.where(riser, 0.0, n[2]))
        return phi.reshape(lead), stack_xyz(*n, lead)

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return boxes (W): the flat ground before start, a box tilted about x after it.

        The tilted box's top face is the plane over the extent's y range, its x faces are
        vertical (the riser at x = start is exact), it reaches BOX_DEPTH below the lowest
        surface point under its higher side, and its side faces lie outside the y range.
        """
        x0, x1, y0, y1 = extent_bounds(extent)
        xs, t, sn, cs = self.start, self._tan, self._sin, self._cos
        z_bot = min(0.0, t * y0, t * y1) - BOX_DEPTH
        out = []
        if x0 < xs:
            xb = min(x1, xs)
            out.append(make_box(np.eye(3), (0.5 * (x0 + xb), 0.5 * (y0 + y1), 0.5 * z_bot),
                            (xb - x0, y1 - y0, -z_bot)))  # fmt: skip
        if x1 > xs:
            xa = max(x0, xs)
            thick = cs * (max(t * y0, t * y1) - z_bot)
            half = (0.5 * (y1 - y0) + thick * abs(sn)) / cs  # side faces clear of [y0, y1]
            R = np.array([[1.0, 0.0, 0.0], [0.0, cs, -sn], [0.0, sn, cs]])
            yc = 0.5 * (y0 + y1)
            top = np.array([0.5 * (xa + x1), yc, t * yc])
            out.append(make_box(R, top - 0.5 * thick * self._n, (x1 - xa, 2.0 * half, thick)))
        return out

    @property
    def spec(self) -> str | None:
        """'side-slope:DEG,START_X'."""
        return f"side-slope:{fmt(math.degrees(self.angle))},{fmt(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'flat to x = 0.8 m, then tilted 5 deg about x, left side higher'."""
        deg = math.degrees(self.angle)
        side = "left side higher" if deg > 0 else "right side higher" if deg < 0 else "level"
        return f"flat to x = {fmt(self.start)} m, then tilted {fmt(abs(deg))} deg about x, {side}"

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
        self.amplitude = finite("amplitude", amplitude)
        if self.amplitude < 0.0:
            raise ValueError(f"amplitude must be >= 0 [m], got {self.amplitude}")
        self.size = finite("size", size)
        if self.size < MIN_TILE:
            raise ValueError(f"size must be >= {MIN_TILE} [m], got {self.size}")
        self.seed = integer("seed", seed, 0)
        self.start = finite("start", start)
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
        p, lead = as_points("p_xy", p_xy, (2, 3))
        center, _, _ = self._lookup(p[:, 0], p[:, 1])
        return self._padded.ravel()[center].reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the height field's normal (0, 0, 1) (..., 3): tile tops are horizontal."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        return np.broadcast_to(np.array([0.0, 0.0, 1.0]), lead + (3,)).copy()

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance [m], outward normal (..., 3) in W) to the tiled surface.

        Above the surface, the distance to the nearest ground column (tile x (-inf, h]);
        below it, to the nearest air column (tile x [h, inf)): both unions of boxes, whose
        closest points clamp the point's coordinates.
        """
        p, lead = as_points("p_W", p_W, (3,))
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
        phi, n, on = signed_distance([dx[rows, k], dy[rows, k], dz[rows, k]], d2[rows, k], sign)
        if on.any():  # on a top: +z; on a side: out of the ground column / into the air one
            top = on & (z == hc[rows, k])
            side = on & ~top
            fx, fy = -self._sign_di[k] * sign, -self._sign_dj[k] * sign
            norm = np.sqrt(fx * fx + fy * fy)
            norm[norm == 0.0] = 1.0
            n[0] = np.where(top, 0.0, np.where(side, fx / norm, n[0]))
            n[1] = np.where(top, 0.0, np.where(side, fy / norm, n[1]))
            n[2] = np.where(top, 1.0, np.where(side, 0.0, n[2]))
        return phi.reshape(lead), stack_xyz(*n, lead)

    def boxes(self, extent=EXTENT) -> list[TerrainBox]:
        """Return boxes (W): a column per tile of the patch, up to 4 flat boxes around it.

        Over the extent; every box reaches down to BOX_DEPTH below the surface's lowest point.
        """
        x0, x1, y0, y1 = extent_bounds(extent)
        S = self.size
        (xa, xb), (ya, yb) = self.patch
        nx, ny = self.tile_heights.shape
        lo = min(0.0, float(self.tile_heights.min()) if self.tile_heights.size else 0.0)
        z_bot = lo - BOX_DEPTH
        eye = np.eye(3)

        def column(a, b, c, e, top):  # x in [a, b], y in [c, e], z in [z_bot, top]
            return make_box(eye, (0.5 * (a + b), 0.5 * (c + e), 0.5 * (top + z_bot)),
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
        return f"tiles:{fmt(self.amplitude)},{fmt(self.size)},{self.seed},{fmt(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'random tiles from x = 0.8 m: 0.1 m squares, heights +-0.02 m (seed 1)'."""
        return (
            f"random tiles from x = {fmt(self.start)} m: {fmt(self.size)} m squares, "
            f"heights +-{fmt(self.amplitude)} m (seed {self.seed})"
        )

    def __repr__(self) -> str:
        return (
            f"Tiles(amplitude={self.amplitude!r}, size={self.size!r}, seed={self.seed!r}, "
            f"start={self.start!r})"
        )


# ---------------------------------------------------------------------------------- specs
