"""Terrain: heights, normals and signed distances against independent constructions."""

import math

import numpy as np
import pytest

from biped_drake.terrain import Flat, Slope, Steps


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
