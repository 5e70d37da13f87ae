"""Tests of the DIPM foot-placement math (paper Eqs 37-44) in biped_drake.control.dipm."""

from math import comb

import numpy as np
import pytest

from biped_drake.control.dipm import (
    FootPlacementPlanner,
    PeriodicGait,
    dipm_matrices,
    dipm_step_matrices,
    lipm_omega,
    lipm_state,
    placement_gains,
    printed_gains,
)

G = 9.81  # [m/s^2]
OMEGA = lipm_omega(0.40, G)  # paper's case: COM height 0.40 m [1/s]
T = 0.5  # [s] paper's step period
TRIPLE = (0.3, 0.3, 0.3)
EPS = np.finfo(float).eps


def rk4_lipm(p0, v0, p_g, omega, duration, n):
    """Integrate pddot = omega^2 (p - p_g) with n RK4 steps (independent of the closed form)."""
    y = np.array([p0, v0], dtype=float)
    h = duration / n

    def rhs(y):
        return np.array([y[1], omega * omega * (y[0] - p_g)])

    for _ in range(n):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * h * k1)
        k3 = rhs(y + 0.5 * h * k2)
        k4 = rhs(y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


def ackermann(A, B, poles):
    """Return f with u = f.x placing eig(A + B f^T) at poles, by Ackermann's formula."""
    C = np.column_stack([B, A @ B, A @ A @ B])
    coeffs = np.real(np.poly(poles))
    phi = sum(c * np.linalg.matrix_power(A, 3 - i) for i, c in enumerate(coeffs))
    K = np.linalg.solve(C.T, np.array([0.0, 0.0, 1.0])) @ phi  # e3^T C^-1 phi(A)
    return -K  # Ackermann is for u = -K x


def random_cases(seed, n):
    """Return n seeded (omega [1/s], T [s]) pairs over a humanoid range (z_c 0.2-1.2 m)."""
    rng = np.random.default_rng(seed)
    return [(lipm_omega(rng.uniform(0.2, 1.2)), rng.uniform(0.2, 1.0)) for _ in range(n)]


# ------------------------------------------------------------------------- pendulum model


def test_lipm_omega_value():
    """lipm_omega returns sqrt(g / z_c)."""
    assert lipm_omega(0.40) == pytest.approx(np.sqrt(9.81 / 0.40), rel=1e-15)
    assert lipm_omega(1.0, g=4.0) == pytest.approx(2.0, rel=1e-15)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"com_height": 0.0}, "com_height"),
        ({"com_height": -1.0}, "com_height"),
        ({"com_height": np.nan}, "com_height"),
        ({"com_height": [0.4]}, "com_height"),
        ({"com_height": 0.4, "g": 0.0}, "g"),
        ({"com_height": 0.4, "g": np.inf}, "g"),
    ],
)
def test_lipm_omega_bad_input(kwargs, name):
    """lipm_omega rejects non-positive, non-finite or non-scalar input, naming the argument."""
    with pytest.raises(ValueError, match=name):
        lipm_omega(**kwargs)


@pytest.mark.parametrize("omega, T", random_cases(1, 5) + [(OMEGA, T)])
def test_step_matrices_match_integrated_pendulum(omega, T):
    """Eq 37 maps (p_c, pdot_c) over one step exactly like an RK4-integrated LIPM."""
    A2, B2 = dipm_step_matrices(omega, T)
    rng = np.random.default_rng(2)
    for _ in range(3):
        p0, v0, p_g = rng.normal(0.0, 0.1, 3)
        ref = rk4_lipm(p0, v0, p_g, omega, T, 2000)
        # RK4 relative global error ~ (omega h)^4 omega T / 120 < 1e-13 here (omega T <= 6);
        # the state grows by up to e^(omega T) ~ 400, so compare relatively: rtol 1e-10.
        np.testing.assert_allclose(A2 @ [p0, v0] + B2 * p_g, ref, rtol=1e-10, atol=1e-13)
    assert np.linalg.det(A2) == pytest.approx(1.0, abs=1e-12)  # cosh^2 - sinh^2 = 1


def test_augmented_matrices_structure():
    """Eq 38 is Eq 37 driven by the stored support point, with the input becoming p_g(k+1)."""
    A, B = dipm_matrices(OMEGA, T)
    A2, B2 = dipm_step_matrices(OMEGA, T)
    c, s = np.cosh(OMEGA * T), np.sinh(OMEGA * T)
    expected = np.array([[c, s / OMEGA, 1 - c], [OMEGA * s, c, -OMEGA * s], [0, 0, 0]])
    np.testing.assert_array_equal(A, expected)
    np.testing.assert_array_equal(A[:2, :2], A2)
    np.testing.assert_array_equal(A[:2, 2], B2)
    np.testing.assert_array_equal(B, [0.0, 0.0, 1.0])
    x1 = A @ [0.01, 0.2, 0.05] + B * 0.3
    assert x1[2] == 0.3  # the landing point chosen now is the next support point


@pytest.mark.parametrize(
    "omega, T_, name",
    [(0.0, T, "omega"), (-1.0, T, "omega"), (OMEGA, 0.0, "T"), (OMEGA, -0.5, "T"),
     (np.nan, T, "omega"), (OMEGA, np.inf, "T"), (1e3, 1e3, "overflow")],
)  # fmt: skip
def test_matrices_bad_input(omega, T_, name):
    """dipm_matrices and dipm_step_matrices reject omega <= 0, T <= 0, non-finite, overflow."""
    for fn in (dipm_matrices, dipm_step_matrices):
        with pytest.raises(ValueError, match=name):
            fn(omega, T_)


# ------------------------------------------------------------------------- pole placement


@pytest.mark.parametrize(
    "poles",
    [TRIPLE, (0.2, 0.3, 0.4), (0.0, 0.0, 0.0), (0.5, 0.2 + 0.3j, 0.2 - 0.3j), (-0.4, 0.1, 0.6)],
)
@pytest.mark.parametrize("omega, T_", random_cases(3, 4) + [(OMEGA, T)])
def test_gains_place_characteristic_polynomial(omega, T_, poles):
    """det(zI - A - B f^T) equals prod(z - pole): coefficients to 1e-11, gains match Ackermann."""
    A, B = dipm_matrices(omega, T_)
    f = placement_gains(omega, T_, poles)
    M = A + np.outer(B, f)
    # np.poly(M) forms the coefficients from the eigenvalues; for a triple root the individual
    # roots are ~1e-5 off but their symmetric functions stay accurate to ~eps ||M||^k; with
    # ||M|| <= ~100 here, 1e-11 leaves a margin of ~10 over the measured error.
    np.testing.assert_allclose(np.poly(M), np.real(np.poly(poles)), rtol=0, atol=1e-11)
    # Independent reference: Ackermann's formula (matrix powers and a linear solve).
    np.testing.assert_allclose(f, ackermann(A, B, poles), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("omega, T_", random_cases(4, 4) + [(OMEGA, T)])
def test_closed_loop_eigenvalues_distinct_poles(omega, T_):
    """For distinct poles (real and complex pairs) eig(A + B f^T) equals them to 1e-8."""
    A, B = dipm_matrices(omega, T_)
    for poles in [(0.2, 0.3, 0.4), (0.5, 0.2 + 0.3j, 0.2 - 0.3j)]:
        eig = np.sort_complex(np.linalg.eigvals(A + np.outer(B, placement_gains(omega, T_, poles))))
        # Simple eigenvalues separated by >= 0.1 have condition numbers ~ ||M|| / gap ~ 1e3,
        # so the error is ~1e3 eps ||M|| ~ 1e-11; 1e-8 is a safe bound.
        np.testing.assert_allclose(eig, np.sort_complex(np.array(poles)), rtol=0, atol=1e-8)


def test_closed_loop_triple_pole_paper_case():
    """For the paper's triple pole 0.3 the closed loop is (z - 0.3)^3: nilpotent error, mean 0.3."""
    A, B = dipm_matrices(OMEGA, T)
    M = A + np.outer(B, placement_gains(OMEGA, T, TRIPLE))
    eig = np.linalg.eigvals(M)
    # A controllable single-input closed loop with a triple pole is one 3x3 Jordan block, so
    # a rounding perturbation delta ~ eps ||M|| ~ 1e-14 moves each eigenvalue by ~delta^(1/3)
    # ~ 2e-5 (measured 1.8e-5): 1e-8 per eigenvalue is not attainable in double precision.
    # We bound each eigenvalue by 5 (eps ||M||_2)^(1/3) and check the well-conditioned facts:
    tol = 5.0 * (EPS * np.linalg.norm(M, 2)) ** (1.0 / 3.0)
    np.testing.assert_allclose(eig, 0.3, rtol=0, atol=tol)
    # ... the mean of the cluster (trace / 3) is perturbed only by ~eps ||M|| ...
    assert np.mean(eig).real == pytest.approx(0.3, abs=1e-12)
    # ... and (M - 0.3 I)^3 = 0 (Cayley-Hamilton); entries of N^3 are products of ~||N||^3
    # ~ 1e5 terms with relative rounding eps, so 1e-9 absolute is a safe bound.
    N = M - 0.3 * np.eye(3)
    np.testing.assert_allclose(N @ N @ N, 0.0, atol=1e-9)
    assert np.linalg.norm(N @ N) > 1.0  # not diagonalizable: a true Jordan block


def test_printed_gains_erratum():
    """Printed Eqs 40-42 equal -f: they fail with Eq 39's + sign, place the poles with a - sign."""
    A, B = dipm_matrices(OMEGA, T)
    for poles in [TRIPLE, (0.2, 0.3, 0.4)]:
        f = placement_gains(OMEGA, T, poles)
        fp = printed_gains(OMEGA, T, poles)
        np.testing.assert_allclose(fp, -f, rtol=1e-13, atol=1e-13)
        wanted = np.real(np.poly(poles))
        with_plus = np.poly(A + np.outer(B, fp))  # Eq 39 as printed: p_g^ref = +f . e + ...
        assert np.max(np.abs(with_plus - wanted)) > 1.0
        assert np.max(np.abs(np.linalg.eigvals(A + np.outer(B, fp)))) > 1.0  # even unstable
        with_minus = np.poly(A - np.outer(B, fp))
        np.testing.assert_allclose(with_minus, wanted, rtol=0, atol=1e-11)


@pytest.mark.parametrize(
    "poles",
    [(0.3, 0.3), (0.3, 0.3, 0.3, 0.3), (0.3, 0.2 + 0.1j, 0.2 + 0.1j), (0.3, 0.3, np.nan),
     (0.3, 0.3, np.inf), ("a", "b", "c")],
)  # fmt: skip
def test_gains_bad_poles(poles):
    """placement_gains rejects wrong counts, unpaired complex poles and non-finite poles."""
    with pytest.raises(ValueError, match="poles"):
        placement_gains(OMEGA, T, poles)


def test_gains_accept_unstable_poles():
    """Poles outside the unit circle are allowed (only finiteness is required) and are placed."""
    A, B = dipm_matrices(OMEGA, T)
    f = placement_gains(OMEGA, T, (1.5, 0.2, -1.1))
    np.testing.assert_allclose(np.poly(A + np.outer(B, f)), np.poly([1.5, 0.2, -1.1]), atol=1e-11)


@pytest.mark.parametrize(
    "omega, T_, match",
    [(0.0, T, "omega"), (-OMEGA, T, "omega"), (OMEGA, 0.0, "T"), (OMEGA, -T, "T"),
     (1e-9, 1e-3, "uncontrollable"), (OMEGA, 20.0, "uncontrollable")],
)  # fmt: skip
def test_gains_uncontrollable(omega, T_, match):
    """placement_gains raises for omega <= 0, T <= 0 and numerically uncontrollable omega T."""
    with pytest.raises(ValueError, match=match):
        placement_gains(omega, T_)


# ------------------------------------------------------------------------- commanded gait


GAITS = [
    {"velocity": 0.3, "step_width": 0.16},
    {"velocity": -0.2, "step_width": 0.12, "first_support": "left", "x0": 1.3, "y_center": -0.4},
    {"velocity": 0.0, "step_width": 0.16, "x0": -0.7, "y_center": 0.25},
    {"velocity": 0.5, "step_width": 0.0, "t0": 2.0},
]


@pytest.mark.parametrize("kw", GAITS)
@pytest.mark.parametrize("omega, T_", random_cases(5, 2) + [(OMEGA, T)])
def test_gait_command_solves_open_loop_dipm(omega, T_, kw):
    """The command sequence satisfies Eq 37 with p_g = p_g^cmd, step to step, to 1e-12."""
    gait = PeriodicGait(omega, T_, **kw)
    A2, B2 = dipm_step_matrices(omega, T_)
    k = np.arange(40)
    for cmd in (gait.sagittal(k), gait.lateral(k)):
        predicted = cmd[:-1, :2] @ A2.T + np.outer(cmd[:-1, 2], B2)
        # Positions are up to ~|x0| + 40 L ~ 10 m and velocities ~1 m/s; rounding of the
        # 2x2 product is ~10 eps * 10 m ~ 2e-14, so 1e-12 is a strict bound.
        np.testing.assert_allclose(cmd[1:, :2], predicted, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kw", GAITS)
def test_gait_average_speed_and_orbit_shape(kw):
    """COM advances v T per step (average speed v) and passes each foot symmetrically."""
    gait = PeriodicGait(OMEGA, T, **kw)
    k = np.arange(21)
    sx = gait.sagittal(k)
    L = kw["velocity"] * T
    assert (sx[-1, 0] - sx[0, 0]) / (20 * T) == pytest.approx(kw["velocity"], abs=1e-14)
    np.testing.assert_allclose(np.diff(sx[:, 2]), L, atol=1e-14)  # feet advance L per step
    assert sx[0, 0] == kw.get("x0", 0.0)  # COM starts at x0
    # Symmetric pass over the foot: COM at -L/2 at touchdown and +L/2 at the next one.
    np.testing.assert_allclose(sx[:-1, 0] - sx[:-1, 2], -L / 2, atol=1e-14)
    np.testing.assert_allclose(sx[1:, 0] - sx[:-1, 2], L / 2, atol=1e-14)
    # Average of the continuous reference velocity over many steps equals v.
    t = gait.t0 + np.linspace(0.0, 20 * T, 20 * 2000 + 1)
    _, pdot, _ = gait.reference(t)
    mean_speed = np.trapezoid(pdot[:, 0], t) / (20 * T)
    # Trapezoid error ~ (dt^2 / 12) max|pddot| ~ (5e-4)^2 / 12 * 10 ~ 2e-7 [m/s].
    assert mean_speed == pytest.approx(kw["velocity"], abs=1e-6)


@pytest.mark.parametrize("kw", GAITS)
def test_gait_lateral_symmetric_about_center(kw):
    """Lateral COM: mirrored about y_center every step, mean y_center, never reaching the feet."""
    gait = PeriodicGait(OMEGA, T, **kw)
    yc, w = kw.get("y_center", 0.0), kw["step_width"]
    sigma = gait.support_sign(np.arange(10))
    first = -1 if kw.get("first_support", "right") == "right" else 1
    np.testing.assert_array_equal(sigma, first * (-1) ** np.arange(10))  # alternating feet
    np.testing.assert_allclose(gait.lateral(np.arange(10))[:, 2], yc + sigma * w / 2, atol=1e-15)
    n = 1000
    tau = np.linspace(0.0, T, n + 1)
    y0, _, _ = gait.reference(gait.t0 + 4 * T + tau)  # step 4
    y1, _, _ = gait.reference(gait.t0 + 5 * T + tau[:-1])  # step 5 (end excluded: step 6)
    # Mirror: y(t + T) - yc = -(y(t) - yc); time symmetry within a step: y(tau) = y(T - tau).
    np.testing.assert_allclose(y1[:, 1] - yc, -(y0[:-1, 1] - yc), atol=1e-13)
    np.testing.assert_allclose(y0[:, 1], y0[::-1, 1], atol=1e-13)
    assert np.mean(np.concatenate([y0[:-1, 1], y1[:, 1]])) == pytest.approx(yc, abs=1e-13)
    # The COM stays strictly between the feet (swings toward, never over, the support foot).
    assert np.all(np.abs(y0[:, 1] - yc) <= w / 2)
    if w > 0:
        assert np.sign(y0[n // 2, 1] - yc) == gait.support_sign(4)


def test_gait_in_place_for_zero_velocity():
    """v = 0 is stepping in place: COM x and all foot x stay at x0, the feet only alternate."""
    gait = PeriodicGait(OMEGA, T, velocity=0.0, step_width=0.16, x0=0.42)
    sx = gait.sagittal(np.arange(12))
    np.testing.assert_array_equal(sx, np.tile([0.42, 0.0, 0.42], (12, 1)))
    t = np.linspace(0.0, 6 * T, 601)
    p, pdot, _ = gait.reference(t)
    np.testing.assert_array_equal(p[:, 0], 0.42)
    np.testing.assert_array_equal(pdot[:, 0], 0.0)


def test_gait_reference_continuous_and_consistent():
    """reference(t) equals the command at each t_k and is continuous (C1) across touchdowns."""
    gait = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, x0=0.1, y_center=0.02, t0=1.0)
    k = np.arange(8)
    p, pdot, pddot = gait.reference(gait.touchdown_time(k))
    np.testing.assert_allclose(p[:, 0], gait.sagittal(k)[:, 0], atol=1e-14)
    np.testing.assert_allclose(pdot[:, 1], gait.lateral(k)[:, 1], atol=1e-14)
    tk = gait.touchdown_time(k[1:])
    before = gait.reference(tk - 1e-9)
    after = gait.reference(tk + 1e-9)
    # Over 2e-9 s the COM moves ~2e-9 * 1 m/s and the velocity ~2e-9 * 10 m/s^2.
    np.testing.assert_allclose(before[0], after[0], atol=1e-8)
    np.testing.assert_allclose(before[1], after[1], atol=1e-7)
    np.testing.assert_allclose(pddot, OMEGA**2 * (p - np.stack([
        gait.sagittal(k)[:, 2], gait.lateral(k)[:, 2]], axis=-1)), atol=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    "kw, name",
    [({"omega": 0.0}, "omega"), ({"T": -1.0}, "T"), ({"velocity": np.nan}, "velocity"),
     ({"step_width": -0.1}, "step_width"), ({"first_support": "middle"}, "first_support"),
     ({"x0": np.inf}, "x0"), ({"y_center": [0.0]}, "y_center"), ({"t0": np.nan}, "t0")],
)  # fmt: skip
def test_gait_bad_input(kw, name):
    """PeriodicGait rejects bad parameters, naming the argument."""
    args = {"omega": OMEGA, "T": T, **kw}
    with pytest.raises(ValueError, match=name):
        PeriodicGait(**args)


def test_gait_bad_step_and_time():
    """Step indices must be non-negative integers; reference times must be finite, >= t0 - T."""
    gait = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, t0=1.0)
    for k in (-1, 1.5, "a", np.nan, True):
        with pytest.raises(ValueError, match="k"):
            gait.sagittal(k)
    for t in (1.0 - T - 1e-9, np.nan):
        with pytest.raises(ValueError, match="t"):
            gait.reference(t)


def test_gait_reference_extends_one_step_back():
    """Before t0 the reference is the orbit of step -1: Eq 37 carries it to the step-0 command."""
    gait = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, t0=1.0)
    p, v, _ = gait.reference(1.0 - T)
    A, B = dipm_step_matrices(OMEGA, T)
    for axis, cmd in ((0, gait.sagittal(0)), (1, gait.lateral(0))):
        p_g = cmd[2] - gait.step_length if axis == 0 else gait.lateral(1)[2]
        nxt = A @ np.array([p[axis], v[axis]]) + B * p_g
        assert np.allclose(nxt, cmd[:2], atol=1e-12)


# ------------------------------------------------------------------------- lipm_state


def test_lipm_state_derivatives_by_finite_differences():
    """lipm_state's pdot, pddot equal central differences of p, pdot; pddot = w^2 (p - p_g)."""
    rng = np.random.default_rng(7)
    p0, v0, p_g = rng.normal(0.0, 0.1, (3, 2))
    t = np.linspace(0.0, T, 51)
    p, pdot, pddot = lipm_state(p0, v0, p_g, OMEGA, t)
    assert p.shape == pdot.shape == pddot.shape == (51, 2)
    h = 1e-5
    pp, vp, _ = lipm_state(p0, v0, p_g, OMEGA, t + h)
    pm, vm, _ = lipm_state(p0, v0, p_g, OMEGA, t - h)
    # Truncation h^2/6 |p'''| <= 1e-10/6 * w^3 * |x| ~ 1e-9; rounding eps |p| / h ~ 1e-11.
    np.testing.assert_allclose((pp - pm) / (2 * h), pdot, rtol=0, atol=1e-8)
    np.testing.assert_allclose((vp - vm) / (2 * h), pddot, rtol=0, atol=1e-7)
    np.testing.assert_allclose(pddot, OMEGA**2 * (p - p_g), rtol=0, atol=1e-13)
    # At t = 0 the closed form is p_g + (p0 - p_g): one rounding of |p| ~ 0.1, i.e. ~1e-17.
    np.testing.assert_allclose(p[0], p0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pdot[0], v0, rtol=0, atol=1e-15)


def test_lipm_state_matches_rk4_and_shapes():
    """lipm_state agrees with RK4 integration and broadcasts t.shape + state shape."""
    p, pdot, _ = lipm_state(0.05, -0.1, 0.12, OMEGA, T)
    assert np.shape(p) == ()
    np.testing.assert_allclose([p, pdot], rk4_lipm(0.05, -0.1, 0.12, OMEGA, T, 2000), atol=1e-10)
    p, _, _ = lipm_state(0.0, 0.0, [0.1, 0.2, 0.3], OMEGA, np.zeros((4, 5)))
    assert p.shape == (4, 5, 3)


@pytest.mark.parametrize(
    "args, name",
    [((np.nan, 0.0, 0.0, OMEGA, 0.1), "p0"), ((0.0, np.inf, 0.0, OMEGA, 0.1), "v0"),
     ((0.0, 0.0, "x", OMEGA, 0.1), "p_g"), ((0.0, 0.0, 0.0, 0.0, 0.1), "omega"),
     ((0.0, 0.0, 0.0, OMEGA, [0.1, np.nan]), "t"), (([0, 1], [0, 1, 2], 0.0, OMEGA, 0.1), "p0")],
)  # fmt: skip
def test_lipm_state_bad_input(args, name):
    """lipm_state rejects non-finite input, omega <= 0 and non-broadcastable shapes."""
    with pytest.raises(ValueError, match=name):
        lipm_state(*args)


# ------------------------------------------------------------------------- planner


def simulate_dipm(planner, x0_xy, n_steps):
    """Iterate Eq 38 with next_landing; return states (n_steps+1, 2, 3) of [p_c, pdot_c, p_g]."""
    A, B = planner.A, planner.B
    xs = [np.asarray(x0_xy, float)]
    for k in range(n_steps):
        x = xs[-1]
        u = planner.next_landing(k, x[:, 0], x[:, 1], x[:, 2])
        xs.append(x @ A.T + np.outer(u, B))
    return np.array(xs)


def perturbed_start(gait, seed):
    """Return the step-0 command (2, 3) plus a seeded perturbation (~5 cm, ~0.1 m/s)."""
    rng = np.random.default_rng(seed)
    cmd = np.stack([gait.sagittal(0), gait.lateral(0)])
    return cmd + rng.normal(0.0, [0.05, 0.1, 0.03], (2, 3))


def test_planner_on_orbit_reproduces_command():
    """On the command orbit the planner returns p_g^cmd(k+1) and the loop stays on it."""
    gait = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, x0=0.2, y_center=0.05)
    planner = FootPlacementPlanner(gait)
    xs = simulate_dipm(planner, planner.command(0), 30)
    cmd = np.stack([planner.command(k) for k in range(31)])
    np.testing.assert_allclose(xs, cmd, rtol=0, atol=1e-11)  # rounding grows ~c^k, damped


@pytest.mark.parametrize("kw", GAITS[:3])
def test_planner_closed_loop_converges_like_triple_pole(kw):
    """Exact-DIPM closed loop: e_k = M^k e_0 = sum_j C(k,j) p^(k-j) N^j e_0, |e_10| << |e_0|."""
    gait = PeriodicGait(OMEGA, T, **kw)
    planner = FootPlacementPlanner(gait)
    xs = simulate_dipm(planner, perturbed_start(gait, 11), 20)
    err = xs - np.stack([planner.command(k) for k in range(21)])
    p = 0.3
    M = planner.A + np.outer(planner.B, planner.gains[0])
    N = M - p * np.eye(3)
    e0 = err[0]  # (2, 3): one row per plane (same gains in both)
    norms = np.linalg.norm(err, axis=-1)  # (21, 2)
    for k in (5, 10, 15, 20):
        # Triple pole: M^k = p^k I + k p^(k-1) N + C(k,2) p^(k-2) N^2 exactly, because N^3 = 0;
        # the error of step k is therefore ~k^2 p^k, not p^k.  Rounding grows only mildly
        # (the loop is contracting), so 1e-10 absolute holds with a wide margin.
        Mk = sum(comb(k, j) * p ** (k - j) * np.linalg.matrix_power(N, j) for j in range(3))
        np.testing.assert_allclose(err[k], e0 @ Mk.T, rtol=0, atol=1e-10)
        # Rigorous norm bound from the same expansion (triangle inequality).
        bound = sum(
            comb(k, j) * p ** (k - j) * np.linalg.norm(np.linalg.matrix_power(N, j), 2)
            for j in range(3)
        )
        assert np.all(norms[k] <= bound * np.linalg.norm(e0, axis=-1) * (1 + 1e-9))
    # After 10 steps the naive 0.3^10 = 5.9e-6 does not apply: the C(10,2) = 45 factor and
    # ||N^2||_2 ~ 32 of the Jordan block make the bound ~0.10 (k = 10) and ~2.4e-6 (k = 20).
    assert np.all(norms[10] <= 0.11 * norms[0])
    assert np.all(norms[20] <= 2.5e-6 * norms[0])
    # Asymptotic per-step ratio of the dominant term C(k,2) p^(k-2): p (k+1)/(k-1) -> p.
    ratio = norms[20] / norms[19]
    # Measured 0.334 vs 0.3333: the lower-order terms shift it by O(1/k^2); 1% is ample.
    np.testing.assert_allclose(ratio, p * 20 / 18, rtol=0.01)


def test_planner_closed_loop_with_continuous_lipm():
    """Integrating the continuous LIPM in each step (closed form, RK4) gives the same loop."""
    gait = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16)
    planner = FootPlacementPlanner(gait)
    x = perturbed_start(gait, 12)
    n = 15
    exact = simulate_dipm(planner, x, n)
    tau = np.linspace(0.0, T, 501)
    rk_state = x.copy()
    for k in range(n):
        u = planner.next_landing(k, x[:, 0], x[:, 1], x[:, 2])
        p, pdot, pddot = lipm_state(x[:, 0], x[:, 1], x[:, 2], OMEGA, tau)  # fine grid (501, 2)
        np.testing.assert_allclose(pddot, OMEGA**2 * (p - x[:, 2]), atol=1e-12)
        x = np.stack([p[-1], pdot[-1], u], axis=-1)
        np.testing.assert_allclose(x, exact[k + 1], rtol=0, atol=1e-11)
        # Independent RK4 loop (its own feedback on its own state).
        u_rk = planner.next_landing(k, rk_state[:, 0], rk_state[:, 1], rk_state[:, 2])
        nxt = [rk4_lipm(*rk_state[i], OMEGA, T, 500) for i in range(2)]
        rk_state = np.array([[nxt[i][0], nxt[i][1], u_rk[i]] for i in range(2)])
        # RK4 with omega h = 0.005: local error ~ (omega h)^5 / 120 ~ 3e-14 per substep, the
        # closed loop is contracting, so the deviation stays below 1e-9.
        np.testing.assert_allclose(rk_state, exact[k + 1], rtol=0, atol=1e-9)
    # Triple-pole bound sum_j C(15,j) 0.3^(15-j) ||N^j||_2 = 5.6e-4 for the paper's case.
    e_n = np.linalg.norm(x - planner.command(n), axis=-1)
    e_0 = np.linalg.norm(exact[0] - planner.command(0), axis=-1)
    assert np.all(e_n <= 5.7e-4 * e_0)


def test_planner_eigenvalues_paper_case():
    """The planner's gains give eig(A + B f^T) = 0.3 (x3) in both planes."""
    planner = FootPlacementPlanner(PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16))
    for f in planner.gains:
        eig = np.linalg.eigvals(planner.A + np.outer(planner.B, f))
        np.testing.assert_allclose(eig, 0.3, atol=1e-4)  # triple-pole sensitivity, see above
    lateral = FootPlacementPlanner(
        PeriodicGait(OMEGA, T), poles=TRIPLE, lateral_poles=(0.1, 0.2, 0.25)
    )
    eig = np.sort(np.linalg.eigvals(lateral.A + np.outer(lateral.B, lateral.gains[1])).real)
    np.testing.assert_allclose(eig, [0.1, 0.2, 0.25], atol=1e-8)


def test_planner_clamp():
    """The clamp limits the step length and keeps the landing foot on its own side."""
    gait = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, first_support="right")
    free = FootPlacementPlanner(gait)
    clamped = FootPlacementPlanner(gait, max_step_length=0.2, lateral_width=(0.08, 0.3))
    p_g = np.array([0.0, -0.08])  # right foot supports step 0; the left foot lands next
    # A hard forward-and-right push: the free planner steps far forward and crosses the feet.
    p_c, pdot_c = np.array([0.05, -0.05]), np.array([1.2, -0.8])
    u_free = free.next_landing(0, p_c, pdot_c, p_g)
    u = clamped.next_landing(0, p_c, pdot_c, p_g)
    assert u_free[0] - p_g[0] > 0.2 and u_free[1] - p_g[1] < 0.08  # both limits active
    assert u[0] == pytest.approx(p_g[0] + 0.2, abs=1e-15)
    assert u[1] == pytest.approx(p_g[1] + 0.08, abs=1e-15)
    # Inactive clamp: same result as without it.
    on = clamped.command(0)
    np.testing.assert_array_equal(
        clamped.next_landing(0, on[:, 0], on[:, 1], on[:, 2]),
        free.next_landing(0, on[:, 0], on[:, 1], on[:, 2]),
    )


@pytest.mark.parametrize(
    "kw, name",
    [({"max_step_length": 0.0}, "max_step_length"),
     ({"lateral_width": (0.3, 0.1)}, "lateral_width"),
     ({"lateral_width": (0.1,)}, "lateral_width"), ({"poles": (0.3, 0.3)}, "poles"),
     ({"lateral_poles": (0.3, np.nan, 0.3)}, "poles")],
)  # fmt: skip
def test_planner_bad_config(kw, name):
    """FootPlacementPlanner rejects bad clamp limits and poles, naming the argument."""
    with pytest.raises(ValueError, match=name):
        FootPlacementPlanner(PeriodicGait(OMEGA, T), **kw)
    with pytest.raises(ValueError, match="gait"):
        FootPlacementPlanner({"omega": OMEGA})


def test_planner_bad_measurement():
    """next_landing rejects wrong shapes, non-finite values and bad step indices."""
    planner = FootPlacementPlanner(PeriodicGait(OMEGA, T))
    good = np.zeros(2)
    for args, name in [
        ((0, np.zeros(3), good, good), "p_c"),
        ((0, good, [np.nan, 0.0], good), "pdot_c"),
        ((0, good, good, 0.0), "p_g"),
        ((-1, good, good, good), "k"),
    ]:
        with pytest.raises(ValueError, match=name):
            planner.next_landing(*args)


# ------------------------------------------------------------------------- ramped gait


def test_ramped_gait_is_an_exact_dipm_trajectory():
    """Each ramped command reaches the next one by Eq 37 exactly, and ends on the orbit."""
    from biped_drake.control.dipm import RampedGait

    gait = RampedGait(OMEGA, T, velocity=0.3, step_width=0.16, t0=1.0, ramp_steps=3)
    orbit = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, t0=1.0)
    A, B = dipm_step_matrices(OMEGA, T)
    for k in range(-1, 8):
        s, nxt = gait._sagittal_any(k), gait._sagittal_any(k + 1)
        assert np.allclose(A @ s[:2] + B * s[2], nxt[:2], atol=1e-12)
    # Touchdown speeds ramp as r_k u* and then equal the orbit's; lateral is unchanged.
    u = [gait.sagittal(k)[1] for k in range(6)]
    assert np.allclose(u[:3], np.array([2, 3, 4]) / 4 * orbit.sagittal(0)[1])
    assert np.allclose(u[3:], orbit.sagittal(0)[1])
    assert np.allclose(gait.lateral(np.arange(6)), orbit.lateral(np.arange(6)))
    assert gait.sagittal(0)[0] == pytest.approx(gait.x0)
    # The continuous reference is C1 across touchdowns (it is the LIPM between them).
    for k in range(0, 5):
        tk = gait.touchdown_time(k)
        before, after = gait.reference(tk - 1e-9), gait.reference(tk + 1e-9)
        assert np.allclose(before[0], after[0], atol=1e-8)
        assert np.allclose(before[1], after[1], atol=1e-6)


def test_ramped_gait_without_ramp_is_the_periodic_gait():
    """ramp_steps = 0 gives PeriodicGait's commands and reference; bad ramp_steps raise."""
    from biped_drake.control.dipm import RampedGait

    gait = RampedGait(OMEGA, T, velocity=0.3, step_width=0.16, t0=1.0, ramp_steps=0)
    orbit = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, t0=1.0)
    k = np.arange(6)
    assert np.allclose(gait.sagittal(k), orbit.sagittal(k), atol=1e-14)
    t = np.linspace(1.0 - T, 3.0, 50)
    assert np.allclose(np.array(gait.reference(t)), np.array(orbit.reference(t)), atol=1e-12)
    for bad in (-1, 1.5, True):
        with pytest.raises(ValueError, match="ramp_steps"):
            RampedGait(OMEGA, T, velocity=0.3, ramp_steps=bad)


def test_disturbance_compensation_removes_steady_com_error():
    """A constant step disturbance leaves a COM offset (~25x, the DIPM's sensitivity); the
    compensation with the estimated disturbance drives the touchdown COM error to zero."""
    gait = PeriodicGait(OMEGA, T, velocity=0.3, step_width=0.16, t0=0.0)
    planner = FootPlacementPlanner(gait)
    w = np.array([[2e-4, 3e-4, -6e-4], [0.0, 0.0, 0.0]])  # [m, m/s, m] per step, x plane

    def run(gain, steps=40):
        x = planner.command(0).copy()
        w_hat = np.zeros((2, 3))
        prev = None
        for k in range(steps):
            if prev is not None and gain > 0:
                resid = x - planner.predict(*prev)
                w_hat += gain * (resid - w_hat)
            u = planner.next_landing(k, x[:, 0], x[:, 1], x[:, 2], planner.compensation(w_hat))
            prev = (x[:, 0], x[:, 1], x[:, 2], u)
            x = planner.predict(x[:, 0], x[:, 1], x[:, 2], u) + w
        return x - planner.command(steps)

    e_paper, e_comp = run(0.0), run(0.5)
    assert abs(e_paper[0, 0]) > 5e-3  # several mm: the amplified disturbance
    assert abs(e_comp[0, 0]) < 1e-9  # zero to rounding (exact linear model)
