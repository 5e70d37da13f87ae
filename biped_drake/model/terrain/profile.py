"""Terrains whose height varies along one horizontal direction: `Profile` and its kinds.

`Profile` is a piecewise-linear height profile with risers (vertical faces) along a
horizontal direction; `Ramp` (flat, then a slope), `Step` (one riser), `Steps` (a
staircase) and `Trench` (a hole across the path) are profiles. One implementation of the
geometry (phi, normals, boxes) for all of them.

Imports: numpy, biped_drake.model.terrain.base.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake.model.terrain.base import (
    ALL_FEATURES,
    BOX_DEPTH,
    EXTENT,
    PHI_EXACT,
    START_X,
    Terrain,
    TerrainBox,
    angle_deg,
    as_points,
    extent_bounds,
    finite,
    fmt,
    make_box,
    signed_distance,
    stack_xyz,
    unit_direction,
)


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
        self.direction = unit_direction("direction", direction)
        self._n = int(n)
        w = 1 if not math.isfinite(shortest) else max(1, math.ceil(PHI_EXACT / shortest))
        self._window = int(min(w, self._n + 1))
        self._seg_off = np.arange(-self._window, self._window + 1)
        self._riser_off = np.arange(-self._window - 1, self._window + 1)
        self._all = None
        if self._n <= ALL_FEATURES:  # exact everywhere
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
        p, lead = as_points("p_xy", p_xy, (2, 3))
        s = self._s(p)
        return self._z_at(self._segment_of(s), s).reshape(lead)

    def normal(self, p_xy) -> np.ndarray:
        """Return the height field's unit normal (-m d, 1) / |.| (..., 3) (W) at p_xy."""
        p, lead = as_points("p_xy", p_xy, (2, 3))
        _, m, _ = self._lines(self._segment_of(self._s(p)))
        m = np.broadcast_to(m, p.shape[:1])
        n = np.stack([-m * self.direction[0], -m * self.direction[1], np.ones_like(m)], axis=1)
        return (n / np.sqrt(1.0 + m * m)[:, None]).reshape(lead + (3,))

    def phi_and_normal(self, p_W) -> tuple[np.ndarray, np.ndarray]:
        """Return (signed distance [m], outward normal (..., 3) in W) to the profile."""
        p, lead = as_points("p_W", p_W, (3,))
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
        phi, (ns, nz), on = signed_distance([ds[rows, j], dz[rows, j]], d2[rows, j], sign)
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
        return phi.reshape(lead), stack_xyz(ns * d[0], ns * d[1], nz, lead)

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
        x0, x1, y0, y1 = extent_bounds(extent)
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
                out.append(make_box(yaw, place(0.5 * (a[i] + b[i]), 0.5 * (top_lo + z_bot)), size))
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
        return make_box(R, top - 0.5 * thick * z_ax, (math.hypot(b - a, zb - za), width, thick))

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
        self.angle = angle_deg("angle", angle, 0.25 * math.pi)
        self.start = finite("start", start)
        super().__init__([self.start], [0.0, 0.0], [0.0, math.tan(self.angle)], direction)

    @property
    def spec(self) -> str | None:
        """'slope:DEG,START_X' along +x, else None."""
        if not _along_x(self.direction):
            return None
        return f"slope:{fmt(math.degrees(self.angle))},{fmt(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'flat to x = 0.8 m, then a 10 deg slope up'."""
        deg = math.degrees(self.angle)
        way = "up" if deg > 0 else "down" if deg < 0 else "(level)"
        return f"flat to x = {fmt(self.start)} m, then a {fmt(abs(deg))} deg slope {way}"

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
        self.rise = finite("height", height)
        self.start = finite("start", start)
        super().__init__([self.start], [0.0, self.rise], None, direction)

    @property
    def spec(self) -> str | None:
        """'step:HEIGHT,START_X' along +x, else None."""
        return f"step:{fmt(self.rise)},{fmt(self.start)}" if _along_x(self.direction) else None

    def describe(self) -> str:
        """Return e.g. 'a 0.05 m step up at x = 0.8 m'."""
        way = "up" if self.rise > 0 else "down" if self.rise < 0 else "(level)"
        return f"a {fmt(abs(self.rise))} m step {way} at x = {fmt(self.start)} m"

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
        self.depth = finite("depth", depth)
        self.length = finite("length", length)
        if self.depth <= 0.0:
            raise ValueError(f"depth must be > 0 [m], got {self.depth}")
        if self.length <= 0.0:
            raise ValueError(f"length must be > 0 [m], got {self.length}")
        self.start = finite("start", start)
        knots = [self.start, self.start + self.length]
        super().__init__(knots, [0.0, -self.depth, 0.0], None, direction)

    @property
    def spec(self) -> str | None:
        """'hole:DEPTH,LENGTH,START_X' along +x, else None."""
        if not _along_x(self.direction):
            return None
        return f"hole:{fmt(self.depth)},{fmt(self.length)},{fmt(self.start)}"

    def describe(self) -> str:
        """Return e.g. 'a 0.05 m deep, 0.1 m long hole from x = 0.8 m'."""
        return (
            f"a {fmt(self.depth)} m deep, {fmt(self.length)} m long hole from "
            f"x = {fmt(self.start)} m"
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
        self.rise = finite("rise", rise)
        self.run = finite("run", run)
        if self.run <= 0.0:
            raise ValueError(f"run must be > 0 [m], got {self.run}")
        self.start = finite("start", start)
        if count is not None:
            if isinstance(count, bool) or not isinstance(count, (int, np.integer)):
                raise TypeError(f"count must be an int or None, got {type(count).__name__}")
            if count < 1:
                raise ValueError(f"count must be >= 1 (or None), got {count}")
        self.count = None if count is None else int(count)
        self.height0 = finite("height", height)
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
        return f"stairs:{fmt(self.rise)},{fmt(self.run)},{self.count},{fmt(self.start)}"

    def describe(self) -> str:
        """Return e.g. '5 stairs up (rise 0.05 m, run 0.3 m) from x = 0.8 m'."""
        way = "up" if self.rise > 0 else "down" if self.rise < 0 else "(level)"
        count = "endless" if self.count is None else str(self.count)
        return (
            f"{count} stairs {way} (rise {fmt(abs(self.rise))} m, run {fmt(self.run)} m) "
            f"from s = {fmt(self.start)} m along ({fmt(self.direction[0])}, "
            f"{fmt(self.direction[1])})"
        )

    def __repr__(self) -> str:
        return (
            f"Steps(rise={self.rise!r}, run={self.run!r}, "
            f"direction={tuple(self.direction.tolist())}, start={self.start!r}, "
            f"count={self.count!r}, height={self.height0!r})"
        )


# ---------------------------------------------------------------------------- side slope
