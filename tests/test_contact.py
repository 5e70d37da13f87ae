"""Impulse problem (Eqs 66-84) on a hand-built free box: closed forms and KKT conditions.

The box uses the paper's velocity v = [v_B, omega_B] with the base at the COM, so
H = blockdiag(m I3, I_W) and the Jacobian of a body point at world offset r from the COM is
J = [I3, -[r]x] (v_p = v_B + omega x r).
"""

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from biped_drake.contact import (
    ImpulseSolver,
    contact_frames,
    contact_geometry,
    kkt_residuals,
    normal_target,
    penetration_bias,
    point_twist_rows,
    solve_impulse,
)
from biped_drake.contact import solver as contact
from biped_drake.model.terrain import Flat, Slope

M = 1.0  # [kg], models/box.urdf
A, B, C = 0.2, 0.1, 0.05  # [m] box size
I_BOX = M / 12.0 * np.diag([B * B + C * C, A * A + C * C, A * A + B * B])  # [kg m^2]
H_BOX = np.block([[M * np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), I_BOX]])
CORNERS = np.array([[sx * A / 2, sy * B / 2, -C / 2] for sx in (-1, 1) for sy in (-1, 1)])
UP = np.tile([0.0, 0.0, 1.0], (4, 1))
G = 9.81  # [m/s^2]
h = 2.0**-10  # [s]
DFB_GRAVITY = h * np.array([0.0, 0.0, -M * G, 0.0, 0.0, 0.0])  # Eq 66: h (u - b), b = m g


def skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def box_jacobians(offsets):
    """J (m,3,6) of body points at world offsets r from the COM: [I3, -[r]x]."""
    return np.array([np.hstack([np.eye(3), -skew(r)]) for r in offsets])


J_BOX = box_jacobians(CORNERS)

# Clarabel's tolerances are 1e-8 on the scaled problem (|q|_max = 1): KKT residuals scale
# with the step's velocity V [m/s] and impulse P [N s] scales. 1e-6 relative leaves margin.
REL = 1e-6


def assert_kkt(J, n, v_minus, res, mu, lam, H, dfb, V, P, bias=None):
    """All KKT residuals (Eqs 66, 79-84) within solver accuracy for velocity/impulse scales."""
    r = kkt_residuals(J, n, v_minus, res.v_plus, res.impulse_W, mu, lam, bias, H, dfb)
    tol = {
        "eq79": REL * P,
        "eq80": REL * P * V,
        "eq81": REL * P * V,
        "eq82": REL * P,
        "eq83": REL * V,
        "eq84": REL * max(P * V, V),
        "eq66": 1e-12 * P,  # v_+ is computed from the impulses: rounding only
    }
    for key, value in r.items():
        assert value <= tol[key], f"{key} residual {value:.3e} > {tol[key]:.3e}"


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
    mu, vt = 0.3, 1.0
    direction = np.array([0.6, 0.8, 0.0])
    v = np.concatenate([vt * direction, np.zeros(3)])
    res = ImpulseSolver(mu, 0.0).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    assert res.method == "clarabel"
    vt_plus = (vt - mu * G * h) / (1 + mu * mu)
    expected = np.concatenate([vt_plus * direction + [0, 0, mu * vt_plus], np.zeros(3)])
    np.testing.assert_allclose(res.v_plus, expected, atol=REL * vt)
    f = res.impulse_C
    ft = f[:, :2]
    np.testing.assert_allclose(np.linalg.norm(ft, axis=1), mu * f[:, 2], rtol=1e-6)
    np.testing.assert_allclose(
        ft / np.linalg.norm(ft, axis=1)[:, None], -direction[:2][None].repeat(4, 0), atol=1e-6
    )
    assert_kkt(J_BOX, UP, v, res, mu, 0.0, H_BOX, DFB_GRAVITY, vt, M * vt)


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


def _random_problem(rng, nv=14, m=6, positions=False):
    """A random SPD H and point Jacobians of points on two rigid 'feet' (singular Q_1).

    positions: also return each point's foot (groups) and position p_W (the foot's
    reference point plus the point's offset r: J_i = [I, -[r x]] Jf).
    """
    X = rng.normal(size=(nv, nv))
    H = X @ X.T / nv + 0.2 * np.eye(nv)
    J, p_W = [], []
    for foot in range(2):
        Jf = rng.normal(size=(6, nv))
        for _ in range(m // 2):
            r = rng.uniform(-0.1, 0.1, 3)
            J.append(np.hstack([np.eye(3), -skew(r)]) @ Jf)
            p_W.append(r + [0.0, 0.3 * foot, 0.0])
    J = np.array(J)
    normals = rng.normal(size=(m, 3)) * [0.2, 0.2, 0.0] + [0.0, 0.0, 1.0]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    v = rng.normal(size=nv) * 0.3
    dfb = rng.normal(size=nv) * 0.05
    if positions:
        return H, J, normals, v, dfb, np.repeat([0, 1], m // 2), np.array(p_W)
    return H, J, normals, v, dfb


def _velocity_dual(H, J, normals, v, dfb, mu, target):
    """Independent reference: v_+ = argmin |v - v_free|_H s.t. J_C v + c in the dual cone."""
    R = contact_frames(normals)
    J_C = np.einsum("mia,mib->mab", R, J)
    v_free = v + np.linalg.solve(H, dfb)
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(len(v))
    prog.AddQuadraticCost(H, -H @ v_free, x, is_convex=True)
    S = np.array([[0.0, 0.0, 1.0], [mu, 0.0, 0.0], [0.0, mu, 0.0]])
    for i in range(J.shape[0]):
        prog.AddLorentzConeConstraint(S @ J_C[i], S @ [0.0, 0.0, -target[i]], x)
    opts = SolverOptions()
    for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        opts.SetOption(ClarabelSolver.id(), key, 1e-12)
    result = ClarabelSolver().Solve(prog, None, opts)
    assert result.is_success()
    return result.GetSolution(x)


@pytest.mark.parametrize("max_active_set", [None, 1, 4])
@pytest.mark.parametrize("seed", range(5))
def test_random_problems_kkt_and_dual_reference(seed, max_active_set):
    """Random multi-body problems: KKT residuals at solver accuracy; v_+ equals the dual's.

    max_active_set None: no rigid groups given (shortcut, then Clarabel); else the feet are
    given as groups and the active set takes up to that many guesses before Clarabel.
    """
    rng = np.random.default_rng(seed)
    H, J, normals, v, dfb, groups, p_W = _random_problem(rng, positions=True)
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
    ref = _velocity_dual(H, J, normals, v, dfb, mu, res.target)
    # v_+ error of an interior point method ~ sqrt(gap tolerance 1e-8) relative
    np.testing.assert_allclose(res.v_plus, ref, atol=3e-5 * V)


def test_stick_shortcut_agrees_with_interior_point():
    """The all-sticking shortcut, when accepted, gives the interior-point v_+ and wrench."""
    v = np.array([0.01, 0.0, -0.05, 0.0, 0.1, 0.0])
    fast = ImpulseSolver(1.0, 0.0).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    slow = ImpulseSolver(1.0, 0.0, stick_shortcut=False).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    assert fast.method == "stick" and slow.method == "clarabel"
    np.testing.assert_allclose(fast.v_plus, slow.v_plus, atol=1e-7)
    wrench = lambda r: np.concatenate(  # noqa: E731
        [r.impulse_W.sum(0), np.cross(CORNERS, r.impulse_W).sum(0)]
    )
    np.testing.assert_allclose(wrench(fast), wrench(slow), atol=1e-8)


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


def test_penetration_bias_and_target():
    """bias = beta (depth - slop) / h (< 0 above the slop); target = max(lambda approach, bias)."""
    phi = np.array([0.01, -0.00005, -0.002])
    b = penetration_bias(phi, 0.001, beta=0.1, slop=1e-4)
    np.testing.assert_allclose(b, [-1.01, -0.005, 0.19], rtol=1e-12)
    # approaching: max(lambda |v_n-|, bias); separating (v_n- > 0): bias
    t = normal_target(np.array([-1.0, 0.5, -0.01]), 0.5, b)
    np.testing.assert_allclose(t, [0.5, -0.005, 0.19], rtol=1e-12)
    np.testing.assert_allclose(normal_target(np.array([-1.0, 0.5]), 0.0, b[:2]), b[:2])
    np.testing.assert_allclose(normal_target(np.array([-1.0, 0.5]), 0.3), [0.3, 0.0])


def test_contact_frames_and_geometry():
    """Local frames are right-handed orthonormal with n third; spheres touch at center - r n."""
    rng = np.random.default_rng(5)
    n = rng.normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n[0] = [1.0, 0.0, 0.0]
    R = contact_frames(n)
    np.testing.assert_allclose(R.transpose(0, 2, 1) @ R, np.tile(np.eye(3), (20, 1, 1)), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    np.testing.assert_array_equal(R[:, :, 2], n)
    np.testing.assert_array_equal(contact_frames(UP), np.tile(np.eye(3), (4, 1, 1)))
    phi, n_W, p = contact_geometry(Flat(0.1), [[0, 0, 0.15], [1, 0, 0.05]], [0.02, 0.0])
    np.testing.assert_allclose(phi, [0.03, -0.05], atol=1e-15)
    np.testing.assert_allclose(p, [[0, 0, 0.13], [1, 0, 0.05]], atol=1e-15)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(friction=-0.1), ValueError, "friction"),
        (dict(friction=float("nan")), ValueError, "friction"),
        (dict(restitution=1.5), ValueError, "restitution"),
        (dict(restitution=-0.01), ValueError, "restitution"),
        (dict(restitution="0"), TypeError, "restitution"),
        (dict(max_iterations=0), ValueError, "max_iterations"),
    ],
)
def test_bad_solver_arguments(kwargs, exc, match):
    """Bad friction, restitution or solver settings raise naming the argument."""
    args = dict(friction=0.5, restitution=0.0) | kwargs
    with pytest.raises(exc, match=match):
        ImpulseSolver(**args)


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(H=-H_BOX), "positive definite"),
        (dict(H=H_BOX[:5, :5]), "J must have shape"),
        (dict(J=J_BOX[:, :2]), "J must have shape"),
        (dict(n=UP * 2.0), "unit"),
        (dict(v=np.full(6, np.nan)), "v_minus must be finite"),
        (dict(dfb=np.zeros(5)), "dfb must have shape"),
        (dict(bias=np.full(4, np.nan)), "bias"),
        (dict(bias=np.zeros(3)), "bias"),
    ],
)
def test_bad_problem_inputs(change, match):
    """Malformed problem data raise ValueError naming the argument."""
    args = dict(H=H_BOX, J=J_BOX, n=UP, v=np.zeros(6), dfb=DFB_GRAVITY, bias=None) | change
    with pytest.raises(ValueError, match=match):
        ImpulseSolver(0.5, 0.0).solve(
            args["H"], args["J"], args["n"], args["v"], args["dfb"], args["bias"]
        )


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


def test_point_twist_rows_match_point_jacobians():
    """point_twist_rows: E(r) [omega; v_c] is the velocity of the point c + r (Eq 65)."""
    rng = np.random.default_rng(9)
    r = rng.normal(size=(5, 3))
    omega, v_c = rng.normal(size=3), rng.normal(size=3)
    E = point_twist_rows(r)
    np.testing.assert_allclose(
        E @ np.concatenate([omega, v_c]), v_c + np.cross(omega, r), atol=1e-15
    )
    R = contact_frames(rng.normal(size=(5, 3)) / 10 + [0, 0, 1])
    E_C = point_twist_rows(r, R)  # rows in the local frames: R^T v_p
    np.testing.assert_allclose(
        E_C @ np.concatenate([omega, v_c]),
        np.einsum("mji,mj->mi", R, v_c + np.cross(omega, r)),
        atol=1e-15,
    )


@pytest.mark.parametrize("interior_point", [False, True])
@pytest.mark.parametrize("max_active_set", [1, 3])
def test_active_set_slides_the_box(max_active_set, interior_point):
    """With its rigid group given, the active set solves the box's slide exactly (guesses >= 2).

    The closed form of test_sliding_on_cone_boundary: all 4 corners slide on the cone
    boundary (the stick guess has too little friction in total: the whole box slides).
    With one guess only (the sticking one) it cannot: the compiled interior-point solve
    certifies the slide when enabled (Clarabel is then not needed), else Clarabel does.
    """
    mu, vt = 0.3, 1.0
    direction = np.array([0.6, 0.8, 0.0])
    v = np.concatenate([vt * direction, np.zeros(3)])
    solver = ImpulseSolver(mu, 0.0, max_active_set=max_active_set, interior_point=interior_point)
    p_W = CORNERS + [0.2, -0.1, 0.3]  # any common offset: the groups' own positions
    res = solver.solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY, None, np.zeros(4, dtype=int), p_W)
    fallback = "interior_point" if interior_point else "clarabel"
    assert res.method == ("active_set" if max_active_set > 1 else fallback)
    assert solver.num_clarabel == (1 if res.method == "clarabel" else 0)
    vt_plus = (vt - mu * G * h) / (1 + mu * mu)
    expected = np.concatenate([vt_plus * direction + [0, 0, mu * vt_plus], np.zeros(3)])
    # the slide guess (not pinned: penalty + refinement) to ~1e-10, the interior point to
    # its certification tolerance
    np.testing.assert_allclose(
        res.v_plus, expected, atol=(1e-8 if max_active_set > 1 else REL) * vt
    )
    assert_kkt(J_BOX, UP, v, res, mu, 0.0, H_BOX, DFB_GRAVITY, vt, M * vt)


@pytest.mark.parametrize(
    "groups, p_W, match",
    [
        (np.zeros(4, dtype=int), None, "together"),
        (None, CORNERS, "together"),
        (np.zeros(3, dtype=int), CORNERS, "groups"),
        (np.full(4, 0.5), CORNERS, "groups"),
        (-np.ones(4, dtype=int), CORNERS, "groups"),
        (np.zeros(4, dtype=int), CORNERS[:3], "p_W"),
        (np.zeros(4, dtype=int), np.full((4, 3), np.nan), "p_W"),
    ],
)
def test_bad_groups(groups, p_W, match):
    """Bad rigid groups or point positions raise ValueError naming the argument."""
    with pytest.raises(ValueError, match=match):
        ImpulseSolver(0.5, 0.0).solve(H_BOX, J_BOX, UP, np.zeros(6), DFB_GRAVITY, None, groups, p_W)


# ---------------------------------------------------------------------- compiled kernels
@pytest.fixture(scope="module")
def biped():
    from biped_drake import model_path
    from biped_drake.model.robot import RobotModel

    return RobotModel.from_file(model_path("biped20.urdf"))


def _sole_problem(robot, rng, m=6):
    """H of the biped at a random posture and m of its foot points' Jacobians (m,3,nv)."""
    x = robot.neutral_configuration(theta=rng.normal(size=robot.num_joints) * 0.3)
    kin = robot.kinematics(x)
    feet = [foot.link for foot in robot.feet]
    pick = np.flatnonzero(np.isin(robot.contact_links, feet))[:m]
    links = robot.contact_links[pick]
    p = robot.contact_points_W(kin)[pick]
    return robot.mass_matrix(x, kin), robot.point_jacobians(kin, links, p), links, p


@pytest.mark.parametrize("kind", ["tree", "dense"])
@pytest.mark.parametrize("flat, lam", [(True, 0.0), (False, 0.5)])
def test_setup_kernel_matches_dense_linear_algebra(biped, kind, flat, lam):
    """The compiled setup gives Eqs 70-71 (Q_1, q_1, v_free, target) and v_+ of Eq 66.

    Reference: numpy's dense solves on the same data. "tree": the biped's mass matrix,
    whose zeros left of each row's first nonzero (between limbs, in the reversed order)
    the Cholesky factor must keep exactly (no fill-in); "dense": a random SPD H.
    Tolerance 1e-12 relative: rounding of two different factorizations of a matrix with
    condition number ~1e4.
    """
    rng = np.random.default_rng(11)
    H, J, _, _ = _sole_problem(biped, rng)
    nv, m = H.shape[0], J.shape[0]
    if kind == "dense":
        X = rng.normal(size=(nv, nv))
        H = X @ X.T / nv + 0.2 * np.eye(nv)
    n = np.tile([0.0, 0.0, 1.0], (m, 1))
    if not flat:
        n = n + rng.normal(size=(m, 3)) * 0.2
        n /= np.linalg.norm(n, axis=1, keepdims=True)
    v, dfb = rng.normal(size=nv) * 0.3, rng.normal(size=nv) * 0.05
    bias = rng.uniform(-0.01, 0.05, m)
    # reference (dense numpy)
    R = contact_frames(n)
    rows = np.einsum("mia,mib->mab", R, J).reshape(3 * m, nv)
    Q_ref = rows @ np.linalg.solve(H, rows.T)
    v_free_ref = v + np.linalg.solve(H, dfb)
    target_ref = normal_target(rows[2::3] @ v, lam, bias)
    q_ref = rows @ v_free_ref
    q_ref[2::3] -= target_ref
    # kernel
    solver = ImpulseSolver(0.5, lam)
    ws = solver._workspace(m, nv)
    L, GT, first, v_free, q, Q, target, R_ws, _ = ws
    R_ws[:] = R
    ok = contact._setup(H, J, R_ws, flat, v, dfb, bias, lam, 3, L, GT, first, v_free, q, Q, target)
    assert ok
    scale = np.abs(Q_ref).max()
    np.testing.assert_allclose(Q, Q_ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_array_equal(Q, Q.T)  # exactly symmetric (a Gram matrix)
    np.testing.assert_allclose(v_free, v_free_ref, rtol=0, atol=1e-12 * np.abs(v_free_ref).max())
    np.testing.assert_allclose(target, target_ref, rtol=1e-12, atol=0)
    np.testing.assert_allclose(q, q_ref, rtol=0, atol=1e-12 * np.abs(q_ref).max())
    Hr = H[::-1, ::-1]
    np.testing.assert_allclose(L @ L.T, Hr, rtol=0, atol=1e-13 * np.abs(H).max())
    # the envelope: no entry of L left of its row's first nonzero in Hr
    outside = np.arange(nv)[None, :] < np.argmax(Hr != 0.0, axis=1)[:, None]
    assert np.all(L[outside] == 0.0)
    assert np.array_equal(first, np.argmax(Hr != 0.0, axis=1))
    if kind == "tree":  # the zeros between limbs: 148 for limbs of 6, 6, 4, 4 joints
        assert outside.sum() == 6 * 6 + 2 * (6 + 6) * 4 + 4 * 4
    f = rng.normal(size=3 * m)
    v_plus, f_C, f_W = np.empty(nv), np.empty((m, 3)), np.empty((m, 3))
    contact._finish(L, GT, v_free, f, R_ws, flat, 3, v_plus, f_C, f_W)
    if flat:
        f_W = f_C
    v_ref = v_free_ref + np.linalg.solve(H, rows.T @ f)  # Eq 66
    np.testing.assert_allclose(v_plus, v_ref, rtol=0, atol=1e-12 * np.abs(v_ref).max())
    np.testing.assert_array_equal(f_C, f.reshape(m, 3))
    np.testing.assert_allclose(f_W, np.einsum("mij,mj->mi", R, f_C), rtol=0, atol=1e-15)


@pytest.mark.parametrize("seed", range(6))
def test_interior_point_agrees_with_clarabel(seed):
    """Random two-foot problems: the compiled interior point's certified v_+ is Clarabel's.

    Both solve Eqs 69-71 to the relative KKT tolerance 1e-8; v_+ of such solutions agrees
    to ~sqrt(1e-8) relative (3e-5 V, as in test_random_problems_kkt_and_dual_reference),
    with Clarabel's and with the independent velocity-form reference at 1e-12.
    """
    rng = np.random.default_rng(100 + seed)
    H, J, normals, v, dfb, groups, p_W = _random_problem(rng, positions=True)
    mu, lam = 0.6, 0.4
    bias = rng.uniform(0.0, 0.05, J.shape[0])
    fast = ImpulseSolver(mu, lam, interior_point=True).solve(
        H, J, normals, v, dfb, bias, groups, p_W
    )
    slow = ImpulseSolver(mu, lam, stick_shortcut=False, active_set=False).solve(
        H, J, normals, v, dfb, bias, groups, p_W
    )
    assert fast.method == "interior_point" and slow.method == "clarabel"
    V = np.abs(fast.v_plus).max() + np.abs(v).max()
    P = np.abs(fast.impulse_W).max() + 1e-3
    assert_kkt(J, normals, v, fast, mu, lam, H, dfb, V, P, bias)
    np.testing.assert_allclose(fast.v_plus, slow.v_plus, atol=3e-5 * V)
    ref = _velocity_dual(H, J, normals, v, dfb, mu, fast.target)
    np.testing.assert_allclose(fast.v_plus, ref, atol=3e-5 * V)


def _box_slide():
    """The sliding box of test_sliding_on_cone_boundary as kernel data (Q_1, q_1, tol)."""
    mu, vt = 0.3, 1.0
    v = np.concatenate([vt * np.array([0.6, 0.8, 0.0]), np.zeros(3)])
    solver = ImpulseSolver(mu, 0.0)
    ws = solver._workspace(4, 6)
    L, GT, first, v_free, q, Q, target, R, _ = ws
    assert contact._setup(
        H_BOX, J_BOX, R, True, v, DFB_GRAVITY, np.zeros(4), 0.0, 3, L, GT, first, v_free, q, Q,
        target,
    )  # fmt: skip
    return solver, Q.copy(), q.copy(), 1e-8 * np.abs(q).max()


def test_certification_rejects_wrong_impulses():
    """A sliding solution certifies; the same impulses turned or scaled slightly do not.

    The interior point's certified slide of the box: turning one corner's friction by
    0.05 rad (still on its cone) breaks "friction opposes the slip" (Eq 80); scaling all
    impulses by 1 + 1e-4 breaks complementarity (Eq 84); the all-stick guess of the twist
    form (too little friction in total) is rejected too (status 2), the resting box's
    accepted (status 1).
    """
    solver, Q, q, tol = _box_slide()
    args = (tol, solver._mu_cone, solver._mu_dual, solver._w_factor)
    f, iterations, ok = contact._interior_point(Q, q, solver.friction, *args, 50, 2)
    assert ok and 3 <= iterations < 50

    def certified(f):
        return contact._stick_certified(f.reshape(4, 3), (Q @ f + q).reshape(4, 3), *args)

    assert certified(f)
    turned = f.reshape(4, 3).copy()
    c, s = np.cos(0.05), np.sin(0.05)
    turned[0, :2] = [c * turned[0, 0] - s * turned[0, 1], s * turned[0, 0] + c * turned[0, 1]]
    assert not certified(turned.ravel())
    assert not certified(f * (1.0 + 1e-4))
    # the twist form's all-stick guess: rejected for the slide, accepted at rest
    labels = np.zeros(4, dtype=np.int64)
    for v0, status in ((np.array([0.6, 0.8, 0.0, 0, 0, 0]), 2), (np.zeros(6), 1)):
        ws = solver._workspace(4, 6)
        L, GT, first, v_free, q1, Q1, target, R, _ = ws
        contact._setup(
            H_BOX, J_BOX, R, True, v0, DFB_GRAVITY, np.zeros(4), 0.0, 3, L, GT, first, v_free,
            q1, Q1, target,
        )  # fmt: skip
        tw = (np.zeros((12, 6)), np.zeros((6, 6)), np.zeros(6), np.zeros((4, 3)), np.zeros((4, 3)))
        tol1 = 1e-8 * np.abs(q1).max()
        got = contact._twist(
            Q1, q1, target, labels, CORNERS, R, True, tol1, *args[1:], *tw
        )  # fmt: skip
        assert got == status


def test_interior_point_without_certificate_falls_back_to_clarabel(monkeypatch):
    """An interior-point solve that never certifies (2 iterations) is not used: Clarabel is.

    Its iterates are only tested from the fourth on, so with 2 iterations it reports
    failure; the step is then Clarabel's, with the closed-form slide of the box.
    """
    solver, Q, q, tol = _box_slide()
    args = (tol, solver._mu_cone, solver._mu_dual, solver._w_factor)
    f, _, ok = contact._interior_point(Q, q, solver.friction, *args, 2, 2)
    assert not ok
    monkeypatch.setattr(contact, "_IPM_ITERATIONS", 2)
    mu, vt = 0.3, 1.0
    direction = np.array([0.6, 0.8, 0.0])
    v = np.concatenate([vt * direction, np.zeros(3)])
    slow = ImpulseSolver(mu, 0.0, max_active_set=1, interior_point=True)
    res = slow.solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY, None, np.zeros(4, dtype=int), CORNERS)
    assert res.method == "clarabel" and slow.num_interior_point == 0
    vt_plus = (vt - mu * G * h) / (1 + mu * mu)
    expected = np.concatenate([vt_plus * direction + [0, 0, mu * vt_plus], np.zeros(3)])
    np.testing.assert_allclose(res.v_plus, expected, atol=REL * vt)


def test_interior_point_zero_load_is_zero_impulse():
    """No load at all (q_1 = 0): the interior point returns the zero impulse at once."""
    solver = ImpulseSolver(0.5, 0.0)
    f, iterations, ok = contact._interior_point(
        np.eye(12), np.zeros(12), 0.5, 0.0, solver._mu_cone, solver._mu_dual, 1.0, 50, 2
    )
    assert ok and iterations == 0
    np.testing.assert_array_equal(f, 0.0)


def test_hot_path_rejects_indefinite_mass_matrix():
    """The unvalidated hot path raises ValueError (the plant's defined failure) for H < 0."""
    with pytest.raises(ValueError, match="positive definite"):
        ImpulseSolver(0.5, 0.0)._solve(-H_BOX, J_BOX, UP, np.zeros(6), DFB_GRAVITY, None)


def test_compiled_eigendecomposition_and_pseudo_inverse():
    """Jacobi eigh equals numpy's; the pseudo-inverse of a rank-4 PSD N has rank 4 (pinv).

    Tolerances 1e-12 relative: rounding of two eigen-solvers on well-conditioned 8x8
    matrices (measured 1e-15).
    """
    rng = np.random.default_rng(21)
    X = rng.normal(size=(8, 8))
    S = X + X.T
    lam, U = contact._jacobi_eigh(S)
    np.testing.assert_allclose(lam, np.linalg.eigvalsh(S), rtol=0, atol=1e-12 * np.abs(lam).max())
    np.testing.assert_allclose(U @ np.diag(lam) @ U.T, S, rtol=0, atol=1e-12 * np.abs(S).max())
    np.testing.assert_allclose(U.T @ U, np.eye(8), rtol=0, atol=1e-13)
    B = rng.normal(size=(4, 8))
    N = B.T @ B  # PSD of rank 4: not invertible
    N_inv, rank = contact._pinv_kernel(N)
    assert rank == 4
    np.testing.assert_allclose(N_inv, np.linalg.pinv(N), rtol=0, atol=1e-12 * np.abs(N_inv).max())
    N_inv, rank = contact._pinv_kernel(N + np.eye(8))
    assert rank == 8
    np.testing.assert_allclose(N_inv @ (N + np.eye(8)), np.eye(8), rtol=0, atol=1e-12)


def test_separating_points_get_the_zero_impulse_exactly():
    """A box leaving the ground: the zero impulse certifies at once (no solve), v_+ = v_free.

    Every point's velocity w = q_1 is in its dual cone (it separates), which is the whole
    KKT certificate of f = 0 (Eqs 82-84); Clarabel's solution of the same is zero to its
    tolerance only.
    """
    v = np.array([0.3, -0.2, 0.5, 0.4, -0.1, 0.2])  # up at 0.5 m/s, a little rotation
    res = ImpulseSolver(0.5, 0.3).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    assert res.method == "stick"
    np.testing.assert_array_equal(res.impulse_W, 0.0)
    np.testing.assert_allclose(
        res.v_plus, v + np.linalg.solve(H_BOX, DFB_GRAVITY), rtol=0, atol=1e-15
    )
    slow = ImpulseSolver(0.5, 0.3, stick_shortcut=False).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
    assert slow.method == "clarabel"
    np.testing.assert_allclose(slow.v_plus, res.v_plus, rtol=0, atol=REL)
