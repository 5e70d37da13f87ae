"""contact.solver: ImpulseSolver end to end (Eqs 66-84) on the box and random problems.

Closed forms of the box of tests/test_contact_problem.py (impacts, sticking, sliding,
twisting), frame invariance, an independent velocity-form reference, the KKT residuals of
every answer, and the front end's argument checks and failures.
"""

import numpy as np
import pytest
from test_contact_problem import (
    DFB_GRAVITY,
    H_BOX,
    I_BOX,
    J_BOX,
    REL,
    SLIDE_DIRECTION,
    SLIDE_MU,
    SLIDE_V,
    SLIDE_V_PLUS,
    SLIDE_VT,
    UP,
    A,
    B,
    G,
    M,
    assert_kkt,
    box_jacobians,
    h,
    random_problem,
    velocity_dual,
)

from biped_drake.contact import ImpulseSolver, solve_impulse
from biped_drake.model.terrain import Slope


@pytest.mark.parametrize("shortcut", [True, False])
@pytest.mark.parametrize("lam", [0.0, 0.5, 1.0])
def test_normal_impact_restitution(lam, shortcut):
    """A flat box hitting the ground at V leaves at lambda V (plastic stops, elastic reverses)."""
    V = 1.3
    v = np.array([0.0, 0.0, -V, 0.0, 0.0, 0.0])
    res = ImpulseSolver(0.5, lam, stick_shortcut=shortcut).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    # Eq 83 with equality (the contact is loaded): v_z+ = lambda V; no rotation, no slip
    expected = np.array([0.0, 0.0, lam * V, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(res.v_plus, expected, atol=REL * V)
    # the total normal impulse is the momentum change plus this step's weight
    assert res.impulse_W[:, 2].sum() == pytest.approx(M * (1 + lam) * V + M * G * h, rel=REL)
    assert res.method == ("stick" if shortcut else "clarabel")
    assert_kkt(J_BOX, UP, v, res, 0.5, lam, H_BOX, DFB_GRAVITY, V, M * 2 * V)


def test_sticking_inside_cone():
    """A slow slide that friction can stop within the step sticks: v_+ = 0, f inside cone."""
    mu = 0.8
    v = np.array([0.005, -0.002, -0.01, 0.0, 0.0, 0.0])  # [m/s]
    for shortcut in (True, False):
        res = ImpulseSolver(mu, 0.0, stick_shortcut=shortcut).solve(
            H_BOX, J_BOX, UP, v, DFB_GRAVITY
        )
        np.testing.assert_allclose(res.v_plus, 0.0, atol=REL * 0.01)
        ft = np.linalg.norm(res.impulse_C[:, :2], axis=1)
        assert np.all(ft < mu * res.impulse_C[:, 2])
        np.testing.assert_allclose(res.impulse_W.sum(0)[:2], -M * v[:2], rtol=1e-6)
        assert_kkt(J_BOX, UP, v, res, mu, 0.0, H_BOX, DFB_GRAVITY, 0.01, 0.02)


def test_sliding_on_cone_boundary():
    """A fast slide: every impulse on the cone boundary against the slip; closed-form v_+.

    With the velocity-level cone, Eqs 79-84 give w_n = mu |v_t+| (the box "glides") and
    f_t = -mu f_n, so v_t+ = (v_t - mu g h) / (1 + mu^2) and v_z+ = mu v_t+; the normal
    pressure shifts forward (center of pressure mu c/2 ahead) so the box does not pitch.
    """
    res = ImpulseSolver(SLIDE_MU, 0.0).solve(H_BOX, J_BOX, UP, SLIDE_V, DFB_GRAVITY)
    assert res.method == "clarabel"
    np.testing.assert_allclose(res.v_plus, SLIDE_V_PLUS, atol=REL * SLIDE_VT)
    f = res.impulse_C
    ft = f[:, :2]
    np.testing.assert_allclose(np.linalg.norm(ft, axis=1), SLIDE_MU * f[:, 2], rtol=1e-6)
    np.testing.assert_allclose(
        ft / np.linalg.norm(ft, axis=1)[:, None],
        -SLIDE_DIRECTION[:2][None].repeat(4, 0),
        atol=1e-6,
    )
    assert_kkt(J_BOX, UP, SLIDE_V, res, SLIDE_MU, 0.0, H_BOX, DFB_GRAVITY, SLIDE_VT, M * SLIDE_VT)


def test_frictionless_slide_keeps_tangential_velocity():
    """mu = 0: only normal impulses; the tangential velocity is untouched, the fall stopped."""
    v = np.array([1.0, 0.5, -0.2, 0.0, 0.0, 0.0])
    res = solve_impulse(H_BOX, J_BOX, UP, v, DFB_GRAVITY, 0.0, 0.0)
    np.testing.assert_allclose(res.v_plus, [1.0, 0.5, 0.0, 0, 0, 0], atol=REL)
    np.testing.assert_array_equal(res.impulse_C[:, :2], 0.0)


@pytest.mark.parametrize("factor, sticks", [(0.9, True), (1.1, False)])
def test_twisting_moment_sticks_below_mu_m_g_r(factor, sticks):
    """A yaw torque on a box resting on 4 corners sticks iff tau < mu m g r (r: corner radius)."""
    mu = 0.5
    r = np.hypot(A / 2, B / 2)
    tau = factor * mu * M * G * r  # [N m]
    dfb = DFB_GRAVITY + h * np.array([0.0, 0.0, 0.0, 0.0, 0.0, tau])
    res = ImpulseSolver(mu, 0.0).solve(H_BOX, J_BOX, UP, np.zeros(6), dfb)
    wz = res.v_plus[5]
    if sticks:
        assert abs(wz) < REL * h * tau / I_BOX[2, 2]
        assert res.method == "stick"
    else:
        # on the cone boundary: the friction moment mu m g h r is all that resists
        f = res.impulse_C
        np.testing.assert_allclose(np.linalg.norm(f[:, :2], axis=1), mu * f[:, 2], rtol=1e-5)
        assert wz > 0.01 * h * tau / I_BOX[2, 2]
    assert_kkt(J_BOX, UP, np.zeros(6), res, mu, 0.0, H_BOX, dfb, h * tau / I_BOX[2, 2], M * G * h)


def test_rotated_problem_rotates_solution():
    """Frame invariance: rotating the world (H, J, normals, v, dfb) rotates v_+ and impulses."""
    rng = np.random.default_rng(4)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = q * np.sign(np.linalg.det(q))
    P = np.kron(np.eye(2), R)  # acts on [v_B, omega_B]
    v = np.array([0.4, -0.3, -0.8, 0.5, 0.2, -0.1])
    for mu in (0.2, 1.0):
        base = solve_impulse(H_BOX, J_BOX, UP, v, DFB_GRAVITY, mu, 0.3)
        rot = solve_impulse(
            P @ H_BOX @ P.T, R @ J_BOX @ P.T, UP @ R.T, P @ v, P @ DFB_GRAVITY, mu, 0.3
        )
        np.testing.assert_allclose(rot.v_plus, P @ base.v_plus, atol=1e-6)
        # impulses are unique here only as a wrench; compare the total force and moment
        np.testing.assert_allclose(rot.impulse_W.sum(0), R @ base.impulse_W.sum(0), atol=1e-6)


@pytest.mark.parametrize("max_active_set", [None, 1, 4])
@pytest.mark.parametrize("seed", range(5))
def test_random_problems_kkt_and_dual_reference(seed, max_active_set):
    """Random multi-body problems: KKT residuals at solver accuracy; v_+ equals the dual's.

    max_active_set None: no rigid groups given (shortcut, then Clarabel); else the feet are
    given as groups and the active set takes up to that many guesses before Clarabel.
    """
    rng = np.random.default_rng(seed)
    H, J, normals, v, dfb, groups, p_W = random_problem(rng)
    mu, lam = 0.6, 0.4
    bias = rng.uniform(0.0, 0.05, J.shape[0])
    if max_active_set is None:
        res = ImpulseSolver(mu, lam).solve(H, J, normals, v, dfb, bias)
    else:
        solver = ImpulseSolver(mu, lam, stick_shortcut=False, max_active_set=max_active_set)
        res = solver.solve(H, J, normals, v, dfb, bias, groups, p_W)
    V = np.abs(res.v_plus).max() + np.abs(v).max()
    P = np.abs(res.impulse_W).max() + 1e-3
    assert_kkt(J, normals, v, res, mu, lam, H, dfb, V, P, bias)
    ref = velocity_dual(H, J, normals, v, dfb, mu, res.target)
    # v_+ error of an interior point method ~ sqrt(gap tolerance 1e-8) relative
    np.testing.assert_allclose(res.v_plus, ref, atol=3e-5 * V)


def test_slope_normal_cone_about_local_normal():
    """On a slope the cone is about the slope normal: a resting box with mu > tan sticks."""
    angle, mu = 0.3, 0.5  # tan(0.3) = 0.309 < 0.5
    slope = Slope(angle)
    n = np.tile(slope.normal(np.zeros(2)), (4, 1))
    dfb = DFB_GRAVITY.copy()
    res = ImpulseSolver(mu, 0.0).solve(H_BOX, J_BOX, n, np.zeros(6), dfb)
    np.testing.assert_allclose(res.v_plus, 0.0, atol=1e-9)
    ratio = np.linalg.norm(res.impulse_C[:, :2].sum(0)) / res.impulse_C[:, 2].sum()
    assert ratio == pytest.approx(np.tan(angle), rel=1e-6)
    res = ImpulseSolver(0.2, 0.0).solve(H_BOX, J_BOX, n, np.zeros(6), dfb)  # mu < tan: slides
    downhill = -np.array([np.cos(angle), 0.0, np.sin(angle)])
    assert res.v_plus[:3] @ downhill > 0.0


def test_no_points_and_no_load():
    """No active points: v_+ = v + H^-1 dfb; zero load: zero impulse."""
    v = np.array([0.1, 0, 0, 0, 0, 0.2])
    res = solve_impulse(H_BOX, np.zeros((0, 3, 6)), np.zeros((0, 3)), v, DFB_GRAVITY, 0.5, 0.0)
    np.testing.assert_allclose(res.v_plus, v + np.linalg.solve(H_BOX, DFB_GRAVITY), atol=1e-15)
    assert res.method == "none" and res.impulse_W.shape == (0, 3)
    res = ImpulseSolver(0.5, 0.0, stick_shortcut=False).solve(
        H_BOX, J_BOX, UP, np.zeros(6), np.zeros(6)
    )
    np.testing.assert_array_equal(res.impulse_W, 0.0)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(friction=-0.1), ValueError, "friction"),
        (dict(friction=float("nan")), ValueError, "friction"),
        (dict(restitution=1.5), ValueError, "restitution"),
        (dict(restitution=-0.01), ValueError, "restitution"),
        (dict(restitution="0"), TypeError, "restitution"),
        (dict(max_iterations=0), ValueError, "max_iterations"),
        (dict(max_active_set=0), ValueError, "max_active_set"),
        (dict(max_interior_point=0), ValueError, "max_interior_point"),
        (dict(max_interior_point=2.0), TypeError, "max_interior_point"),
        (dict(tolerance=0.1), ValueError, "tolerance"),
    ],
)
def test_bad_solver_arguments(kwargs, exc, match):
    """Bad friction, restitution or solver settings raise naming the argument."""
    args = dict(friction=0.5, restitution=0.0) | kwargs
    with pytest.raises(exc, match=match):
        ImpulseSolver(**args)


def test_solver_failure_names_reason():
    """A solve Clarabel cannot finish raises RuntimeError with its status (no silent result)."""
    v = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # sliding: needs the interior-point solver
    with pytest.raises(RuntimeError, match="Clarabel status MaxIterations"):
        ImpulseSolver(0.3, 0.0, max_iterations=1).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    # two walls pinching the box, both penetrated: separating from both is impossible
    pts = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    walls = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    with pytest.raises(RuntimeError, match="Clarabel status .*Infeasible"):
        ImpulseSolver(0.3, 0.0).solve(
            H_BOX, box_jacobians(pts), walls, np.zeros(6), np.zeros(6), np.array([0.1, 0.1])
        )


def test_a_jam_drops_the_position_correction_when_asked():
    """Two walls pinching a penetrated box give no minimum (pushing both points apart along
    their line is free and lowers the cost): with relax_targets the positive normal targets
    are dropped and the step solved (no motion, counted in num_relaxed), instead of raising."""
    pts = np.array([[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]])
    walls = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    solver = ImpulseSolver(0.3, 0.0, relax_targets=True)
    result = solver.solve(
        H_BOX, box_jacobians(pts), walls, np.zeros(6), np.zeros(6), np.array([0.1, 0.1])
    )
    np.testing.assert_allclose(result.v_plus, 0.0, atol=1e-9)
    assert solver.num_relaxed == 1


def test_hot_path_rejects_indefinite_mass_matrix():
    """The unvalidated hot path raises ValueError (the plant's defined failure) for H < 0."""
    with pytest.raises(ValueError, match="positive definite"):
        ImpulseSolver(0.5, 0.0)._solve(-H_BOX, J_BOX, UP, np.zeros(6), DFB_GRAVITY, None)
