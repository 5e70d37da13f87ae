"""The swing-foot trajectory of Eqs 43-44 (biped_drake.control.swing): closed forms and
finite differences as the references."""

import math

import numpy as np
import pytest

from biped_drake.control.swing import (
    swing_acceleration,
    swing_position,
    swing_reference,
    swing_velocity,
)

P0 = np.array([0.0, -0.08, 0.0])
P1 = np.array([0.3, -0.08, 0.0])


def test_swing_endpoints_and_apex():
    """Swing starts at p_start, ends at p_end, and peaks at height h at m = 0.5 (level ground)."""
    np.testing.assert_array_equal(swing_position(P0, P1, 0.04, 0.0), P0)
    np.testing.assert_allclose(swing_position(P0, P1, 0.04, 1.0), P1, atol=1e-15)
    apex = swing_position(P0, P1, 0.04, 0.5)
    np.testing.assert_allclose(apex, [0.15, -0.08, 0.04], atol=1e-15)
    m = np.linspace(0.0, 1.0, 1001)
    z = swing_position(P0, P1, 0.04, m)[:, 2]
    assert np.argmax(z) == 500 and z.max() == pytest.approx(0.04, abs=1e-15)
    # Unequal start/end heights (a step): midpoint height is their mean plus h.
    up = P1 + [0.0, 0.0, 0.05]
    assert swing_position(P0, up, 0.04, 0.5)[2] == pytest.approx(0.025 + 0.04, abs=1e-15)
    assert swing_position(P0, P1, 0.04, m).shape == (1001, 3)


def test_swing_zero_velocity_at_ends():
    """Swing velocity (all axes, even with a height change) is zero at liftoff and touchdown."""
    up = P1 + [0.1, 0.05, 0.05]
    for m in (0.0, 1.0):
        np.testing.assert_allclose(swing_velocity(P0, up, 0.04, m, 0.4), 0.0, atol=1e-15)


def test_swing_derivatives_by_finite_differences():
    """Swing velocity and acceleration equal central differences in time of position/velocity."""
    rng = np.random.default_rng(21)
    p0, p1 = rng.normal(0.0, 0.2, (2, 3))
    d, h = 0.4, 0.05  # duration [s], height [m]
    m = np.linspace(0.01, 0.99, 99)
    dt = 1e-6
    dm = dt / d
    pos = lambda mm: swing_position(p0, p1, h, mm)  # noqa: E731
    vel = lambda mm: swing_velocity(p0, p1, h, mm, d)  # noqa: E731
    # Truncation dt^2/6 |p'''| ~ 1e-12/6 * (2 pi / d)^3 * 0.2 ~ 1e-10; rounding eps/dt ~ 2e-10.
    np.testing.assert_allclose((pos(m + dm) - pos(m - dm)) / (2 * dt), vel(m), atol=1e-8)
    np.testing.assert_allclose(
        (vel(m + dm) - vel(m - dm)) / (2 * dt), swing_acceleration(p0, p1, h, m, d), atol=1e-6
    )


@pytest.mark.parametrize(
    "args, name",
    [((P0[:2], P1, 0.04, 0.5), "p_start"), ((P0, [0, 0, np.nan], 0.04, 0.5), "p_end"),
     ((P0, P1, -0.01, 0.5), "height"), ((P0, P1, 0.04, 1.01), "m"), ((P0, P1, 0.04, -0.1), "m"),
     ((P0, P1, 0.04, np.nan), "m"), ((P0, P1, 0.04, np.zeros((2, 2))), "m")],
)  # fmt: skip
def test_swing_bad_input(args, name):
    """Swing helpers reject wrong shapes, negative height and m outside [0, 1]."""
    for fn, extra in ((swing_position, ()), (swing_velocity, (0.4,)), (swing_acceleration, (0.4,))):
        with pytest.raises(ValueError, match=name):
            fn(*args, *extra)
    with pytest.raises(ValueError, match="duration"):
        swing_velocity(P0, P1, 0.04, 0.5, 0.0)
    with pytest.raises(ValueError, match="duration"):
        swing_acceleration(P0, P1, 0.04, 0.5, -1.0)


def test_swing_reference_is_eqs_43_44():
    """The controller's per-tick swing_reference is the printed closed form (Eq 43's cosine
    blend, Eq 44's lift), evaluated here independently (1e-15: rounding)."""
    rng = np.random.default_rng(0)
    for m in np.linspace(0.0, 1.0, 41):
        p0, p1 = rng.normal(size=3), rng.normal(size=3)
        h, T = 0.04, 0.45
        p, v = swing_reference(p0, p1, h, m, T)
        s = 0.5 * (1.0 - math.cos(math.pi * m))
        expect_p = p0 + s * (p1 - p0) + [0.0, 0.0, h * 0.5 * (1.0 - math.cos(2 * math.pi * m))]
        ds = 0.5 * math.pi * math.sin(math.pi * m) / T
        expect_v = ds * (p1 - p0) + [0.0, 0.0, h * math.pi * math.sin(2 * math.pi * m) / T]
        np.testing.assert_allclose(p, expect_p, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(v, expect_v, rtol=1e-15, atol=1e-15)


def test_swing_reference_with_a_moving_landing_point_is_the_time_derivative():
    """With the landing point moving at a constant rate r (a step adjustment), the reference
    velocity is d/dt of the reference position (central differences of p(t) with
    p_1(t) = p_1 + r t, m = t / T: truncation ~1e-9 at eps = 1e-5 s, so 1e-8 m/s); a zero
    rate gives the fixed-target velocity bit for bit."""
    rng = np.random.default_rng(1)
    T, h, eps = 0.45, 0.04, 1e-5
    for _ in range(20):
        p0, p1 = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1
        r = np.r_[rng.normal(size=2) * 0.5, 0.0]  # [m/s], horizontal
        t = rng.uniform(eps, T - eps)

        def pos(s, p0=p0, p1=p1, r=r):
            return swing_reference(p0, p1 + r * s, h, s / T, T)[0]

        _, v = swing_reference(p0, p1 + r * t, h, t / T, T, r[:2])
        np.testing.assert_allclose(v, (pos(t + eps) - pos(t - eps)) / (2 * eps), atol=1e-8)
        fixed = swing_reference(p0, p1, h, t / T, T)[1]
        assert np.array_equal(swing_reference(p0, p1, h, t / T, T, np.zeros(2))[1], fixed)
