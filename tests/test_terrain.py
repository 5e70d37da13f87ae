"""Terrain: heights, normals and signed distances against independent constructions."""

import hashlib
import math
import subprocess
import sys

import numpy as np
import pytest

from biped_drake.model.terrain import (
    BOX_DEPTH,
    TERRAIN_SPEC_HELP,
    Flat,
    Profile,
    Ramp,
    SideSlope,
    Slope,
    Step,
    Steps,
    Terrain,
    Tiles,
    Trench,
    terrain_from_spec,
)


def _brute_profile_distance(steps: Steps, s: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Unsigned distance in the (s, z) plane to a densely sampled staircase polyline."""
    s_lo, s_hi = s.min() - 0.3, s.max() + 0.3
    grid = np.arange(s_lo, s_hi, 1e-4)  # treads sampled 1e-4 m apart ...
    pts = [np.stack([grid, steps.height(np.stack([grid, 0 * grid], 1))], 1)]
    count = steps.count if steps.count is not None else 200
    for k in range(1, count + 1):  # riser k at s = start + (k-1) run, from z_{k-1} to z_k
        e = steps.start + (k - 1) * steps.run
        if not s_lo < e < s_hi:
            continue
        z_a, z_b = steps.height0 + (k - 1) * steps.rise, steps.height0 + k * steps.rise
        zz = np.linspace(min(z_a, z_b), max(z_a, z_b), 2001)  # ... and risers densely
        pts.append(np.stack([np.full_like(zz, e), zz], 1))
    P = np.concatenate(pts)
    q = np.stack([s, z], 1)
    return np.min(np.linalg.norm(q[:, None, :] - P[None, :, :], axis=2), axis=1)


def test_flat_phi_height_normal():
    """Flat(h): phi = z - h, height h, normal +z, shapes follow the input's leading dims."""
    t = Flat(0.3)
    p = np.array([[0.0, 1.0, 0.5], [2.0, -1.0, 0.1]])
    np.testing.assert_array_equal(t.phi(p), [0.5 - 0.3, 0.1 - 0.3])
    np.testing.assert_array_equal(t.height(p[:, :2]), [0.3, 0.3])
    np.testing.assert_array_equal(t.normal(p), [[0, 0, 1.0]] * 2)
    phi, n = t.phi_and_normal(p[0])
    assert phi.shape == () and n.shape == (3,)
    assert t.phi(np.zeros((2, 4, 3))).shape == (2, 4)


@pytest.mark.parametrize("angle", [0.3, -0.2])
def test_slope_phi_is_distance_to_plane(angle):
    """Slope: p - phi n lies on the surface, and n is the normalized height-field gradient."""
    rng = np.random.default_rng(1)
    t = Slope(angle, direction=(1.0, 2.0), origin=(0.5, -0.2, 0.1))
    p = rng.uniform(-1.0, 1.0, size=(50, 3))
    phi, n = t.phi_and_normal(p)
    foot = p - phi[:, None] * n
    # exact arithmetic: tolerance = rounding of O(1) quantities
    np.testing.assert_allclose(foot[:, 2], t.height(foot), atol=1e-12)
    eps = 1e-6  # central differences of a linear function: exact up to rounding / eps
    dx = (t.height(p[:, :2] + [eps, 0]) - t.height(p[:, :2] - [eps, 0])) / (2 * eps)
    dy = (t.height(p[:, :2] + [0, eps]) - t.height(p[:, :2] - [0, eps])) / (2 * eps)
    g = np.stack([-dx, -dy, np.ones_like(dx)], 1)
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    np.testing.assert_allclose(n, g, atol=1e-9)
    np.testing.assert_allclose(t.normal(p), n, atol=0)
    assert math.isclose(np.arccos(n[0, 2]), abs(angle), abs_tol=1e-12)


def test_steps_heights():
    """Steps: height is `height` before start, then rises by `rise` per `run`, capped at count."""
    t = Steps(rise=0.05, run=0.3, direction=(0.0, 1.0), start=1.0, count=3, height=0.1)
    y = np.array([-5.0, 0.999, 1.0, 1.29, 1.3, 1.6, 1.9, 100.0])
    p = np.stack([np.zeros_like(y), y], 1)
    np.testing.assert_allclose(
        t.height(p), [0.1, 0.1, 0.15, 0.15, 0.2, 0.25, 0.25, 0.25], atol=1e-15
    )
    endless = Steps(rise=-0.1, run=0.5)
    np.testing.assert_allclose(endless.height(np.array([[10.2, 0.0]])), [-2.1], atol=1e-12)


@pytest.mark.parametrize("rise", [0.08, -0.06])
def test_steps_phi_matches_brute_force(rise):
    """Steps: |phi| equals the distance to a densely sampled profile; its sign is z - h(s)."""
    rng = np.random.default_rng(2)
    t = Steps(rise=rise, run=0.25, direction=(1.0, 0.0), start=0.2, count=4)
    s = rng.uniform(-0.3, 1.6, 200)
    z = t.height(np.stack([s, 0 * s], 1)) + rng.uniform(-0.1, 0.1, 200)
    p = np.stack([s, rng.uniform(-1, 1, 200), z], 1)
    phi = t.phi(p)
    ref = _brute_profile_distance(t, s, z)
    # the sampled profile is 1e-4 m apart on treads, <= 0.08/2000 on risers: error <= 5e-5
    np.testing.assert_allclose(np.abs(phi), ref, atol=6e-5)
    h = t.height(p)
    assert np.all(np.sign(phi[np.abs(z - h) > 1e-9]) == np.sign((z - h)[np.abs(z - h) > 1e-9]))


def test_steps_normal_is_gradient_of_phi():
    """Steps: the contact normal equals the finite-difference gradient of phi off the edges."""
    rng = np.random.default_rng(3)
    t = Steps(rise=0.1, run=0.3, direction=(1.0, 1.0), start=0.0, count=5)
    p = rng.uniform([-0.2, -0.2, -0.05], [1.0, 1.0, 0.5], size=(300, 3))
    phi, n = t.phi_and_normal(p)
    eps = 1e-7
    grad = np.stack(
        [(t.phi(p + eps * e) - t.phi(p - eps * e)) / (2 * eps) for e in np.eye(3)], axis=1
    )
    # phi is smooth except on the medial axis (ties between features) and on the surface;
    # keep points whose gradient is unit length (smooth region); error O(eps) + rounding/eps
    ok = np.abs(np.linalg.norm(grad, axis=1) - 1.0) < 1e-5
    assert ok.sum() > 250
    np.testing.assert_allclose(n[ok], grad[ok], atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)


def test_steps_normal_on_treads_and_near_riser():
    """Steps: a point above a tread gets normal +z; one just before a riser faces the riser."""
    t = Steps(rise=0.1, run=0.3, start=1.0)
    phi, n = t.phi_and_normal(np.array([[0.5, 0.0, 0.02], [0.99, 0.0, 0.05]]))
    np.testing.assert_allclose(phi, [0.02, 0.01], atol=1e-15)
    np.testing.assert_allclose(n, [[0, 0, 1.0], [-1.0, 0, 0]], atol=1e-15)


@pytest.mark.parametrize(
    "make, exc, match",
    [
        (lambda: Flat("0"), TypeError, "height"),
        (lambda: Flat(float("nan")), ValueError, "height"),
        (lambda: Slope(math.pi / 2), ValueError, "angle"),
        (lambda: Slope(0.1, direction=(0.0, 0.0)), ValueError, "direction"),
        (lambda: Slope(0.1, direction=(1.0, 0.0, 0.0)), ValueError, "direction"),
        (lambda: Slope(0.1, origin=(0.0, float("inf"), 0.0)), ValueError, "origin"),
        (lambda: Steps(0.1, 0.0), ValueError, "run"),
        (lambda: Steps(0.1, 0.3, count=0), ValueError, "count"),
        (lambda: Steps(0.1, 0.3, count=2.5), TypeError, "count"),
        (lambda: Steps(float("inf"), 0.3), ValueError, "rise"),
    ],
)
def test_bad_arguments(make, exc, match):
    """Bad terrain arguments raise a clear exception naming the argument."""
    with pytest.raises(exc, match=match):
        make()


def test_bad_point_shape():
    """Querying with points of the wrong shape raises ValueError naming the argument."""
    with pytest.raises(ValueError, match="p_W"):
        Flat().phi(np.zeros((4, 2)))


# ================================================================ terrain specs
SPECS = [
    # spec, class, attributes, canonical spec
    ("flat", Flat, dict(height0=0.0), "flat"),
    (" Flat ", Flat, dict(height0=0.0), "flat"),
    ("slope:10", Ramp, dict(angle=math.radians(10), start=0.8), "slope:10,0.8"),
    ("slope:-7.5,0", Ramp, dict(angle=math.radians(-7.5), start=0.0), "slope:-7.5,0"),
    ("side-slope:5", SideSlope, dict(angle=math.radians(5), start=0.8), "side-slope:5,0.8"),
    ("side-slope:-3, 1.5", SideSlope, dict(angle=math.radians(-3), start=1.5),
     "side-slope:-3,1.5"),
    ("step:0.05", Step, dict(rise=0.05, start=0.8), "step:0.05,0.8"),
    ("step:-0.04,1.2", Step, dict(rise=-0.04, start=1.2), "step:-0.04,1.2"),
    ("stairs:0.05,0.3", Steps, dict(rise=0.05, run=0.3, count=5, start=0.8),
     "stairs:0.05,0.3,5,0.8"),
    ("stairs:-0.05,0.25,3", Steps, dict(rise=-0.05, run=0.25, count=3, start=0.8),
     "stairs:-0.05,0.25,3,0.8"),
    ("stairs:0.1,0.4,2,0.5", Steps, dict(rise=0.1, run=0.4, count=2, start=0.5),
     "stairs:0.1,0.4,2,0.5"),
    ("hole:0.05,0.2", Trench, dict(depth=0.05, length=0.2, start=0.8), "hole:0.05,0.2,0.8"),
    ("hole:0.1,0.3,2", Trench, dict(depth=0.1, length=0.3, start=2.0), "hole:0.1,0.3,2"),
    ("tiles:0.02,0.1,7", Tiles, dict(amplitude=0.02, size=0.1, seed=7, start=0.8),
     "tiles:0.02,0.1,7,0.8"),
    ("tiles:0,0.25,0,1", Tiles, dict(amplitude=0.0, size=0.25, seed=0, start=1.0),
     "tiles:0,0.25,0,1"),
]  # fmt: skip


@pytest.mark.parametrize("spec, cls, attrs, canonical", SPECS)
def test_spec_builds_the_terrain_with_defaults(spec, cls, attrs, canonical):
    """Each spec kind builds its class with the given fields and the documented defaults."""
    t = terrain_from_spec(spec)
    assert type(t) is cls
    for name, value in attrs.items():
        assert getattr(t, name) == pytest.approx(value, rel=1e-15, abs=0), name
    assert t.spec == canonical


@pytest.mark.parametrize("spec", [s[0] for s in SPECS])
def test_spec_and_repr_round_trip(spec):
    """spec and repr rebuild the same terrain: same spec, same repr, same heights on a grid."""
    t = terrain_from_spec(spec)
    again, copied = terrain_from_spec(t.spec), eval(repr(t))
    assert again.spec == copied.spec == t.spec
    assert repr(again) == repr(copied) == repr(t)
    x, y = np.meshgrid(np.linspace(-1, 8, 181), np.linspace(-1, 1, 41))
    p = np.stack([x, y], -1)
    np.testing.assert_array_equal(again.height(p), t.height(p))  # bit for bit
    np.testing.assert_array_equal(copied.height(p), t.height(p))
    line = t.describe()
    assert isinstance(line, str) and line and "\n" not in line


def test_spec_help_names_every_kind():
    """TERRAIN_SPEC_HELP documents every kind of the grammar and its fields."""
    usages = [
        "flat", "slope:DEG[,START_X]", "side-slope:DEG[,START_X]", "step:HEIGHT[,START_X]",
        "stairs:RISE,RUN[,COUNT[,START_X]]", "hole:DEPTH,LENGTH[,START_X]",
        "tiles:AMPLITUDE,SIZE,SEED[,START_X]",
    ]  # fmt: skip
    for usage in usages:
        assert usage in TERRAIN_SPEC_HELP


@pytest.mark.parametrize(
    "spec, match",
    [
        ("", "unknown kind ''"),
        ("bumps:1", "unknown kind 'bumps'"),
        ("flat:0", "flat takes no fields"),
        ("slope", r"expected slope:DEG\[,START_X\] \(1 to 2 fields\), got 0"),
        ("slope:1,2,3", r"\(1 to 2 fields\), got 3"),
        ("stairs:0.1", r"stairs:RISE,RUN\[,COUNT\[,START_X\]\] \(2 to 4 fields\), got 1"),
        ("tiles:0.1,0.2", r"\(3 to 4 fields\), got 2"),
        ("step:", "HEIGHT must be a number, got ''"),
        ("step:abc", "HEIGHT must be a number, got 'abc'"),
        ("step:0.1,x", "START_X must be a number"),
        ("step:nan", "HEIGHT must be finite"),
        ("hole:inf,0.2", "DEPTH must be finite"),
        ("slope:45", r"DEG must be in \(-45, 45\)"),
        ("side-slope:-60", r"DEG must be in \(-45, 45\)"),
        ("stairs:0.1,0", "RUN must be > 0"),
        ("stairs:0.1,-0.3", "RUN must be > 0"),
        ("stairs:0.1,0.3,0", "COUNT must be >= 1"),
        ("stairs:0.1,0.3,2.5", "COUNT must be an integer, got '2.5'"),
        ("hole:0,0.2", "DEPTH must be > 0"),
        ("hole:-0.05,0.2", "DEPTH must be > 0"),
        ("hole:0.05,0", "LENGTH must be > 0"),
        ("tiles:-0.01,0.1,1", "AMPLITUDE must be >= 0"),
        ("tiles:0.01,0,1", "SIZE must be >= 0.05"),
        ("tiles:0.01,0.01,1", "SIZE must be >= 0.05"),
        ("tiles:0.01,0.1,1.5", "SEED must be an integer"),
        ("tiles:0.01,0.1,-1", "SEED must be >= 0"),
    ],
)
def test_bad_specs_raise_one_line_value_errors(spec, match):
    """A bad spec raises ValueError: one line that quotes the spec and names the problem."""
    with pytest.raises(ValueError, match=match) as info:
        terrain_from_spec(spec)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"terrain spec {spec!r}: ")


def test_spec_must_be_a_string():
    """A non-string spec raises TypeError."""
    with pytest.raises(TypeError, match="string"):
        terrain_from_spec(5)


def test_tiles_are_the_same_in_every_process():
    """tiles:... draws the same heights in a fresh interpreter (default_rng(SEED), fixed order)."""
    spec = "tiles:0.03,0.1,42"
    code = (
        "import hashlib, sys; from biped_drake.model.terrain import terrain_from_spec; "
        f"h = terrain_from_spec({spec!r}).tile_heights; "
        "sys.stdout.write(hashlib.sha256(h.tobytes()).hexdigest())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    h = terrain_from_spec(spec).tile_heights
    assert out.stdout == hashlib.sha256(h.tobytes()).hexdigest()
    assert h.shape == (60, 12)  # 6 m x 1.2 m of 0.1 m tiles
    assert np.all(np.abs(h) <= 0.03) and h.std() > 0.015  # uniform in +-0.03: std 0.017
    other = terrain_from_spec("tiles:0.03,0.1,43").tile_heights
    assert not np.array_equal(other, h)


# ================================================================ geometry references
def _polyline(t) -> np.ndarray:
    """The (s, z) vertices [m] of a profile terrain, written from its definition (5 m tails)."""
    if isinstance(t, Step):
        x0 = t.start
        return np.array([[x0 - 5, 0], [x0, 0], [x0, t.rise], [x0 + 5, t.rise]])
    if isinstance(t, Trench):
        x0, x1 = t.start, t.start + t.length
        return np.array([[x0 - 5, 0], [x0, 0], [x0, -t.depth], [x1, -t.depth], [x1, 0],
                         [x1 + 5, 0]])  # fmt: skip
    if isinstance(t, Ramp):
        return np.array([[t.start - 5, 0], [t.start, 0], [t.start + 5, 5 * math.tan(t.angle)]])
    if isinstance(t, Steps):
        v = [[t.start - 5, t.height0]]
        for k in range(t.count):
            e = t.start + k * t.run
            v += [[e, t.height0 + k * t.rise], [e, t.height0 + (k + 1) * t.rise]]
        v.append([t.start + (t.count - 1) * t.run + 5, t.height0 + t.count * t.rise])
        return np.array(v, dtype=float)
    raise TypeError(t)


def _brute_polyline_distance(vertices: np.ndarray, s: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Unsigned distance in the (s, z) plane to the polyline sampled every <= 1e-4 m."""
    pts = []
    for a, b in zip(vertices[:-1], vertices[1:], strict=True):
        n = max(int(np.ceil(np.linalg.norm(b - a) / 1e-4)), 1) + 1
        pts.append(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a))
    P = np.concatenate(pts)
    q = np.stack([s, z], 1)
    return np.array([np.sqrt(np.min(np.sum((P - qi) ** 2, axis=1))) for qi in q])


def _closest_on_triangles(p: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray):
    """Distance [m] from one point p (3,) to triangles (A, B, C) (T, 3): Ericson's regions."""
    ab, ac, ap = B - A, C - A, p - A
    d1, d2 = np.sum(ab * ap, 1), np.sum(ac * ap, 1)
    bp = p - B
    d3, d4 = np.sum(ab * bp, 1), np.sum(ac * bp, 1)
    cp = p - C
    d5, d6 = np.sum(ab * cp, 1), np.sum(ac * cp, 1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v, w = vb * denom, vc * denom
        q = A + ab * v[:, None] + ac * w[:, None]  # inside the face
        cases = [  # (condition, closest point), earlier ones win
            ((d1 <= 0) & (d2 <= 0), A),
            ((d3 >= 0) & (d4 <= d3), B),
            ((d6 >= 0) & (d5 <= d6), C),
            ((vc <= 0) & (d1 >= 0) & (d3 <= 0), A + (d1 / (d1 - d3))[:, None] * ab),
            ((vb <= 0) & (d2 >= 0) & (d6 <= 0), A + (d2 / (d2 - d6))[:, None] * ac),
            ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0),
             B + ((d4 - d3) / ((d4 - d3) + (d5 - d6)))[:, None] * (C - B)),
        ]  # fmt: skip
        for cond, point in reversed(cases):
            q = np.where(cond[:, None], point, q)
    return np.sqrt(np.min(np.sum((q - p) ** 2, axis=1)))


def _quad(a, b, c, d):
    """Two triangles (A, B, C) of the planar quadrilateral a b c d."""
    return np.array([a, a]), np.array([b, c]), np.array([c, d])


def _mesh(quads):
    A, B, C = zip(*(_quad(*q) for q in quads), strict=True)
    return np.concatenate(A), np.concatenate(B), np.concatenate(C)


def _side_slope_mesh(t: SideSlope, L: float = 5.0):
    """Triangles of the side slope's surface: flat half, tilted half, the riser between them."""
    x0, k = t.start, math.tan(t.angle)
    return _mesh([
        ([x0 - L, -L, 0], [x0, -L, 0], [x0, L, 0], [x0 - L, L, 0]),
        ([x0, -L, -k * L], [x0 + L, -L, -k * L], [x0 + L, L, k * L], [x0, L, k * L]),
        ([x0, 0, 0], [x0, L, 0], [x0, L, k * L], [x0, 0, 0]),  # the riser, two triangles
        ([x0, 0, 0], [x0, -L, 0], [x0, -L, -k * L], [x0, 0, 0]),
    ])  # fmt: skip


def _tiles_mesh(t: Tiles, p: np.ndarray, r: int = 3):
    """Triangles of the tiles within r tiles of p: tops at height() of the tile centers, walls."""
    S = t.size
    i0, j0 = math.floor((p[0] - t.start) / S), math.floor(p[1] / S)
    i, j = np.arange(i0 - r, i0 + r + 1), np.arange(j0 - r, j0 + r + 1)
    xs, ys = t.start + i * S, j * S  # tile lower corners
    X, Y = np.meshgrid(xs + 0.5 * S, ys + 0.5 * S, indexing="ij")
    H = t.height(np.stack([X, Y], -1))
    quads = []
    for a in range(i.size):
        for b in range(j.size):
            x, y, h = xs[a], ys[b], H[a, b]
            quads.append(([x, y, h], [x + S, y, h], [x + S, y + S, h], [x, y + S, h]))
            if a + 1 < i.size and H[a + 1, b] != h:  # wall at x + S
                lo, hi = sorted((h, H[a + 1, b]))
                quads.append(([x + S, y, lo], [x + S, y + S, lo], [x + S, y + S, hi],
                              [x + S, y, hi]))  # fmt: skip
            if b + 1 < j.size and H[a, b + 1] != h:  # wall at y + S
                lo, hi = sorted((h, H[a, b + 1]))
                quads.append(([x, y + S, lo], [x + S, y + S, lo], [x + S, y + S, hi],
                              [x, y + S, hi]))  # fmt: skip
    return _mesh(quads)


PROFILES = [
    Step(0.05),
    Step(-0.04, 1.0),
    Steps(0.05, 0.3, start=0.8, count=5),
    Steps(-0.06, 0.25, start=0.8, count=3),
    Steps(0.02, 0.06, start=0.2, count=100),  # > 64 knots: the windowed search
    Trench(0.05, 0.2),
    Trench(0.1, 0.03, 0.5),  # narrower than deep
    Ramp(math.radians(10)),
    Ramp(math.radians(-8), 0.5),
]
PROFILE_IDS = [t.spec or repr(t) for t in PROFILES]


def _near_surface_points(t, rng, n, s_range, band, y_range=(-0.3, 0.3)):
    """n points (n, 3) [m] with x in s_range, y in y_range, z within +-band of height(x, y)."""
    x = rng.uniform(*s_range, n)
    y = rng.uniform(*y_range, n)
    z = t.height(np.stack([x, y], 1)) + rng.uniform(-band, band, n)
    return np.stack([x, y, z], 1)


def _riser_points(t, rng, n):
    """Points (n, 3) [m] within 5 cm of each riser or kink of a profile, at its heights."""
    V = _polyline(t)
    out = []
    for s_k in np.unique(V[1:-1, 0]):
        zs = V[V[:, 0] == s_k, 1]
        s = s_k + rng.uniform(-0.05, 0.05, n)
        z = rng.uniform(zs.min() - 0.05, zs.max() + 0.05, n)
        out.append(np.stack([s, rng.uniform(-0.3, 0.3, n), z], 1))
    return np.concatenate(out)


@pytest.mark.parametrize("t", PROFILES, ids=PROFILE_IDS)
def test_profile_phi_matches_brute_force(t):
    """Profiles: |phi| is the distance to the densely sampled profile; its sign is z - height."""
    rng = np.random.default_rng(4)
    V = _polyline(t)
    p = np.concatenate([
        _near_surface_points(t, rng, 150, (V[1, 0] - 0.3, V[-2, 0] + 0.3), 0.05),
        _riser_points(t, rng, 40)[:300],
    ])  # fmt: skip
    phi = t.phi(p)
    ref = _brute_polyline_distance(V, p[:, 0], p[:, 2])
    # samples 1e-4 m apart: the reference overestimates by <= 5e-5 m
    np.testing.assert_allclose(np.abs(phi), ref, atol=6e-5)
    gap = p[:, 2] - t.height(p)
    clear = np.abs(gap) > 1e-9
    np.testing.assert_array_equal(np.sign(phi[clear]), np.sign(gap[clear]))


def test_side_slope_phi_matches_triangle_mesh():
    """SideSlope: |phi| is the distance to its three faces as triangles; the sign is z - h."""
    rng = np.random.default_rng(5)
    for deg in (10.0, -6.0):
        t = SideSlope(math.radians(deg), 0.8)
        p = np.concatenate([
            _near_surface_points(t, rng, 150, (0.3, 1.3), 0.08),
            np.stack([0.8 + rng.uniform(-0.05, 0.05, 100), rng.uniform(-0.4, 0.4, 100),
                      rng.uniform(-0.08, 0.08, 100)], 1),  # around the riser
        ])  # fmt: skip
        A, B, C = _side_slope_mesh(t)
        ref = np.array([_closest_on_triangles(q, A, B, C) for q in p])
        phi = t.phi(p)
        np.testing.assert_allclose(np.abs(phi), ref, atol=1e-12)  # both exact: rounding only
        gap = p[:, 2] - t.height(p)
        clear = np.abs(gap) > 1e-9
        np.testing.assert_array_equal(np.sign(phi[clear]), np.sign(gap[clear]))


@pytest.mark.parametrize("spec", ["tiles:0.03,0.1,3", "tiles:0.05,0.05,11,0.5"])
def test_tiles_phi_matches_triangle_mesh(spec):
    """Tiles: |phi| is the distance to the tile tops and walls (from height()) near the surface."""
    t = terrain_from_spec(spec)
    rng = np.random.default_rng(6)
    p = np.concatenate([
        _near_surface_points(t, rng, 200, (t.start - 0.2, t.start + 1.5), 0.05),
        _near_surface_points(t, rng, 50, (t.start + 5.8, t.start + 6.2), 0.05, (0.4, 0.8)),
    ])  # fmt: skip
    phi = t.phi(p)
    ref = np.array([_closest_on_triangles(q, *_tiles_mesh(t, q)) for q in p])
    exact = ref <= t.exact_distance  # the documented exact band (>= 5 cm)
    assert exact.mean() > 0.95
    np.testing.assert_allclose(np.abs(phi[exact]), ref[exact], atol=1e-12)  # rounding only
    assert np.all(np.abs(phi) >= ref - 1e-12)  # farther away: an upper bound
    gap = p[:, 2] - t.height(p)
    clear = np.abs(gap) > 1e-9
    np.testing.assert_array_equal(np.sign(phi[clear]), np.sign(gap[clear]))


def test_sign_is_exact_far_from_the_surface():
    """Far from the surface (beyond the exact band) the sign of phi is still that of z - h."""
    rng = np.random.default_rng(7)
    for t in [*PROFILES, SideSlope(0.1), terrain_from_spec("tiles:0.03,0.05,2")]:
        p = _near_surface_points(t, rng, 300, (-1.0, 7.0), 1.0, (-1.0, 1.0))
        gap = p[:, 2] - t.height(p)
        clear = np.abs(gap) > 1e-9
        np.testing.assert_array_equal(np.sign(t.phi(p)[clear]), np.sign(gap[clear]))


ALL_TERRAINS = [*PROFILES, SideSlope(math.radians(8)), SideSlope(math.radians(-5), 1.0),
                terrain_from_spec("tiles:0.03,0.1,3")]  # fmt: skip
ALL_IDS = [t.spec or repr(t) for t in ALL_TERRAINS]


@pytest.mark.parametrize("t", ALL_TERRAINS, ids=ALL_IDS)
def test_normal_is_gradient_of_phi(t):
    """The contact normal is the unit finite-difference gradient of phi off edges and ties."""
    rng = np.random.default_rng(8)
    p = _near_surface_points(t, rng, 300, (0.0, 2.0), 0.05)
    phi, n = t.phi_and_normal(p)
    eps = 1e-7
    grad = np.stack(
        [(t.phi(p + eps * e) - t.phi(p - eps * e)) / (2 * eps) for e in np.eye(3)], axis=1
    )
    # phi is smooth off the medial axis (ties between faces) and the surface itself: keep
    # points whose gradient has unit length; error O(eps^2) + rounding / eps ~ 1e-9
    ok = (np.abs(np.linalg.norm(grad, axis=1) - 1.0) < 1e-6) & (np.abs(phi) > 10 * eps)
    assert ok.sum() > 200
    np.testing.assert_allclose(n[ok], grad[ok], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("t", ALL_TERRAINS, ids=ALL_IDS)
def test_height_field_normal_and_points_on_the_surface(t):
    """normal() is the FD height-field normal on flat parts; on the surface phi = 0, n = it."""
    rng = np.random.default_rng(9)
    xy = np.stack([rng.uniform(-0.5, 3.0, 400), rng.uniform(-0.5, 0.5, 400)], 1)
    eps = 1e-6
    h = t.height
    hx = (h(xy + [eps, 0]) - h(xy - [eps, 0])) / (2 * eps)
    hy = (h(xy + [0, eps]) - h(xy - [0, eps])) / (2 * eps)
    # off risers and tile sides (where the difference quotient blows up) and kinks
    smooth = (np.abs(hx) < 1.0) & (np.abs(hy) < 1.0)
    smooth &= np.abs(h(xy + [1e-3, 0]) + h(xy - [1e-3, 0]) - 2 * h(xy)) < 1e-9
    smooth &= np.abs(h(xy + [0, 1e-3]) + h(xy - [0, 1e-3]) - 2 * h(xy)) < 1e-9
    assert smooth.sum() > 300
    g = np.stack([-hx, -hy, np.ones_like(hx)], 1)
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    n_hf = t.normal(xy)
    # linear pieces: central differences exact to rounding / eps ~ 1e-10
    np.testing.assert_allclose(n_hf[smooth], g[smooth], atol=1e-8)
    on = np.c_[xy, h(xy)]
    phi, n = t.phi_and_normal(on)
    np.testing.assert_allclose(phi, 0.0, atol=1e-15)  # 0 on flat parts, rounding on slopes
    np.testing.assert_allclose(n[smooth], n_hf[smooth], atol=1e-15)


def test_normals_on_risers_and_tile_sides():
    """On a riser or a tile side (phi = 0) the normal is horizontal, toward the lower side."""
    step_up, step_down = Step(0.1, 1.0), Step(-0.1, 1.0)
    p = np.array([[1.0, 0.0, 0.05], [1.0, 0.0, -0.05]])
    np.testing.assert_array_equal(step_up.phi(p[:1]), [0.0])
    np.testing.assert_array_equal(step_up.phi_and_normal(p[:1])[1], [[-1.0, 0, 0]])
    np.testing.assert_array_equal(step_down.phi_and_normal(p[1:])[1], [[1.0, 0, 0]])
    side = SideSlope(math.radians(10), 1.0)  # riser at x = 1: up for y > 0, down for y < 0
    phi, n = side.phi_and_normal(np.array([[1.0, 0.2, 0.01], [1.0, -0.2, -0.01]]))
    np.testing.assert_array_equal(phi, [0.0, 0.0])
    np.testing.assert_array_equal(n, [[-1.0, 0, 0], [1.0, 0, 0]])
    t = terrain_from_spec("tiles:0.03,0.1,3")
    x = t.start + 5 * t.size  # the wall between tiles 4 and 5 of the row at y in [0, 0.1)
    h4, h5 = t.height(np.array([[x - 0.05, 0.05], [x + 0.05, 0.05]]))
    phi, n = t.phi_and_normal(np.array([x, 0.05, 0.5 * (h4 + h5)]))
    assert phi == 0.0
    np.testing.assert_array_equal(n, [np.sign(h4 - h5), 0.0, 0.0])


# ================================================================ boxes
def _inside_boxes(boxes, p: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """Whether each point (m, 3) [m] lies in the union of the boxes (to tol [m])."""
    inside = np.zeros(p.shape[0], dtype=bool)
    for (R, c), size in boxes:
        local = (p - c) @ R
        inside |= np.all(np.abs(local) <= 0.5 * size + tol, axis=1)
    return inside


def _top_of_boxes(boxes, xy: np.ndarray) -> np.ndarray:
    """The highest z [m] of the union of the boxes on each vertical line (x, y) (m, 2)."""
    top = np.full(xy.shape[0], -np.inf)
    for (R, c), size in boxes:
        o = (np.c_[xy, np.zeros(len(xy))] - c) @ R  # the line o + t R^T e_z in box coordinates
        u = R[2]  # R^T e_z
        half = 0.5 * size
        lo, hi = np.full(len(xy), -np.inf), np.full(len(xy), np.inf)
        for k in range(3):
            if abs(u[k]) < 1e-15:
                out = np.abs(o[:, k]) > half[k]
                lo[out], hi[out] = np.inf, -np.inf
                continue
            t1, t2 = (-half[k] - o[:, k]) / u[k], (half[k] - o[:, k]) / u[k]
            lo, hi = np.maximum(lo, np.minimum(t1, t2)), np.minimum(hi, np.maximum(t1, t2))
        top = np.where(lo <= hi, np.maximum(top, hi), top)
    return top


BOX_TERRAINS = [*ALL_TERRAINS, Flat(0.1), Slope(0.2, direction=(1.0, 1.0), origin=(0, 0, 0.1)),
                Steps(0.05, 0.3, direction=(0.6, 0.8), start=0.5), Steps(-0.05, 0.25)]  # fmt: skip
BOX_IDS = [t.spec or repr(t) for t in BOX_TERRAINS]
SMALL = ((-1.0, 3.0), (-0.7, 0.7))  # [m] a smaller extent: fewer tile boxes to test


@pytest.mark.parametrize("t", BOX_TERRAINS, ids=BOX_IDS)
def test_boxes_top_surface_is_the_terrain(t):
    """The boxes' union: its top on a grid is height() and it is solid BOX_DEPTH / 2 below it."""
    boxes = t.boxes(SMALL)
    for (R, p), size in boxes:
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) > 0 and p.shape == (3,) and np.all(size > 0)
    x, y = np.meshgrid(np.linspace(-0.987, 2.983, 397), np.linspace(-0.6871, 0.6829, 53))
    xy = np.stack([x.ravel(), y.ravel()], 1)
    h = t.height(xy)
    # skip lines within 1e-6 m of a riser or tile side, where the top is either height
    edge = np.zeros(len(xy), dtype=bool)
    for d in ([1e-6, 0], [0, 1e-6]):
        jump = np.maximum(abs(t.height(xy + d) - h), abs(t.height(xy - np.array(d)) - h))
        edge |= jump > 1e-5  # a slope changes by <= 1e-6 m over 1e-6 m
    assert (~edge).sum() > 0.95 * len(xy)
    top = _top_of_boxes(boxes, xy[~edge])
    np.testing.assert_allclose(top, h[~edge], atol=1e-12)  # rounding of the box poses
    for depth in (1e-6, 0.01, 0.1, 0.5 * BOX_DEPTH):
        below = np.c_[xy[~edge], h[~edge] - depth]
        assert _inside_boxes(boxes, below, tol=1e-12).all(), depth


@pytest.mark.parametrize("t", BOX_TERRAINS, ids=BOX_IDS)
def test_boxes_are_the_ground_near_the_surface(t):
    """Points near the surface (risers and tile sides included) are in the boxes iff phi < 0."""
    rng = np.random.default_rng(10)
    p = _near_surface_points(t, rng, 3000, (-0.95, 2.95), 0.1, (-0.65, 0.65))
    if isinstance(t, Profile) and not (isinstance(t, Steps) and t.count is None):
        p = np.concatenate([p, _riser_points(t, rng, 100)])
        p = p[(p[:, 0] > SMALL[0][0]) & (p[:, 0] < SMALL[0][1])]  # within the boxes' extent
    phi = t.phi(p)
    clear = np.abs(phi) > 1e-9
    inside = _inside_boxes(t.boxes(SMALL), p[clear])
    np.testing.assert_array_equal(inside, phi[clear] < 0)


def test_plane_boxes_are_the_single_ground_box():
    """Flat and Slope give one 200 m x 200 m x 1 m box whose top face is their plane."""
    (((R, p), size),) = Flat(0.1).boxes()
    np.testing.assert_array_equal(R, np.eye(3))
    np.testing.assert_array_equal(p, [0.0, 0.0, 0.1 - 0.5])
    np.testing.assert_array_equal(size, [200.0, 200.0, 1.0])
    s = Slope(0.3, origin=(0.0, 0.0, 0.2))
    (((R, p), size),) = s.boxes()
    n = s.normal(np.zeros(2))
    np.testing.assert_allclose(R[:, 2], n, atol=1e-15)
    np.testing.assert_allclose(p, [0.0, 0.0, 0.2] - 0.5 * n, atol=1e-15)
    np.testing.assert_array_equal(size, [200.0, 200.0, 1.0])
    (((_, _), big),) = Flat().boxes(((-150.0, 10.0), (-1.0, 1.0)))
    assert big[0] == 300.0  # widened to cover the extent


def test_boxes_reject_what_boxes_cannot_represent():
    """boxes() raises ValueError for a drop right after an uphill segment, or a bad extent."""
    drop = Profile([0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.3, 0.0])  # uphill, then 0.3 m down
    with pytest.raises(ValueError, match="cannot represent"):
        drop.boxes()
    with pytest.raises(ValueError, match="extent"):
        Step(0.1).boxes(((1.0, 0.0), (0.0, 1.0)))
    with pytest.raises(NotImplementedError):
        Terrain.boxes(Flat())


def test_new_terrains_reject_bad_arguments():
    """The spec classes validate their own arguments with errors naming them."""
    cases = [
        (lambda: Ramp(math.pi / 4), ValueError, "angle"),
        (lambda: SideSlope(-1.0), ValueError, "angle"),
        (lambda: Step("0.1"), TypeError, "height"),
        (lambda: Trench(0.0, 0.1), ValueError, "depth"),
        (lambda: Trench(0.1, -1.0), ValueError, "length"),
        (lambda: Tiles(-0.1, 0.1, 0), ValueError, "amplitude"),
        (lambda: Tiles(0.1, 0.01, 0), ValueError, "size"),
        (lambda: Tiles(0.1, 0.1, 1.0), TypeError, "seed"),
        (lambda: Profile([1.0, 0.0], [0, 0, 0]), ValueError, "knots"),
        (lambda: Profile([0.0], [0.0]), ValueError, "heights"),
        (lambda: Profile([0.0], [0.0, 0.1], [0.0]), ValueError, "slopes"),
    ]
    for make, exc, match in cases:
        with pytest.raises(exc, match=match):
            make()
