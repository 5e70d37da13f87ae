"""contact.problem: geometry, normal target, the compiled assembly (Eqs 65-71), KKT residuals.

Also the shared cases of the tests/test_contact_*.py files (imported from here): a
hand-built free box with the paper's velocity v = [v_B, omega_B] and the base at the COM, so
H = blockdiag(m I3, I_W) and the Jacobian of a body point at world offset r from the COM is
J = [I3, -[r]x] (v_p = v_B + omega x r); random two-foot problems; the KKT assertion.
"""

import numpy as np
import pytest

from biped_drake.contact import (
    ImpulseSolver,
    contact_frames,
    contact_geometry,
    kkt_residuals,
    normal_target,
    penetration_bias,
    point_twist_rows,
    problem,
)
from biped_drake.model.terrain import Flat

M = 1.0  # [kg], models/box.urdf
A, B, C = 0.2, 0.1, 0.05  # [m] box size
I_BOX = M / 12.0 * np.diag([B * B + C * C, A * A + C * C, A * A + B * B])  # [kg m^2]
H_BOX = np.block([[M * np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), I_BOX]])
CORNERS = np.array([[sx * A / 2, sy * B / 2, -C / 2] for sx in (-1, 1) for sy in (-1, 1)])
UP = np.tile([0.0, 0.0, 1.0], (4, 1))
G = 9.81  # [m/s^2]
h = 2.0**-10  # [s]
DFB_GRAVITY = h * np.array([0.0, 0.0, -M * G, 0.0, 0.0, 0.0])  # Eq 66: h (u - b), b = m g
ONE_BODY = np.zeros(4, dtype=int)  # the box's corners as one rigid group

# The box sliding fast (all 4 corners on the cone boundary), in closed form: with the
# velocity-level cone, Eqs 79-84 give w_n = mu |v_t+| (the box "glides") and f_t = -mu f_n,
# so v_t+ = (v_t - mu g h) / (1 + mu^2) and v_z+ = mu v_t+.
SLIDE_MU, SLIDE_VT = 0.3, 1.0  # [-], [m/s]
SLIDE_DIRECTION = np.array([0.6, 0.8, 0.0])
SLIDE_V = np.concatenate([SLIDE_VT * SLIDE_DIRECTION, np.zeros(3)])
_VT_PLUS = (SLIDE_VT - SLIDE_MU * G * h) / (1 + SLIDE_MU**2)  # [m/s]
SLIDE_V_PLUS = np.concatenate(
    [_VT_PLUS * SLIDE_DIRECTION + [0.0, 0.0, SLIDE_MU * _VT_PLUS], np.zeros(3)]
)

# Clarabel's tolerances are 1e-8 on the scaled problem (|q|_max = 1): KKT residuals scale
# with the step's velocity V [m/s] and impulse P [N s] scales. 1e-6 relative leaves margin.
REL = 1e-6


def skew(r):
    """[r]x (an independent reference, not the package's)."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def box_jacobians(offsets):
    """J (m,3,6) of body points at world offsets r from the COM: [I3, -[r]x]."""
    return np.array([np.hstack([np.eye(3), -skew(r)]) for r in offsets])


J_BOX = box_jacobians(CORNERS)


def kkt_tolerances(V, P):
    """Per-condition tolerances for velocity scale V [m/s] and impulse scale P [N s]."""
    return {
        "eq79": REL * P,
        "eq80": REL * P * V,
        "eq81": REL * P * V,
        "eq82": REL * P,
        "eq83": REL * V,
        "eq84": REL * max(P * V, V),
        "eq66": 1e-12 * P,  # v_+ is computed from the impulses: rounding only
    }


def assert_kkt(J, n, v_minus, res, mu, lam, H, dfb, V, P, bias=None):
    """All KKT residuals (Eqs 66, 79-84) within solver accuracy for velocity/impulse scales."""
    r = kkt_residuals(J, n, v_minus, res.v_plus, res.impulse_W, mu, lam, bias, H, dfb)
    tol = kkt_tolerances(V, P)
    for key, value in r.items():
        assert value <= tol[key], f"{key} residual {value:.3e} > {tol[key]:.3e}"


def random_problem(rng, nv=14, m=6):
    """A random SPD H and point Jacobians of points on two rigid 'feet' (singular Q_1).

    Returns (H, J, normals, v, dfb, groups, p_W): each point's foot (groups) and position
    p_W (the foot's reference point plus the point's offset r: J_i = [I, -[r x]] Jf).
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
    return H, J, normals, v, dfb, np.repeat([0, 1], m // 2), np.array(p_W)


def velocity_dual(H, J, normals, v, dfb, mu, target):
    """Independent reference: v_+ = argmin |v - v_free|_H s.t. J_C v + c in the dual cone."""
    from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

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


# ---------------------------------------------------------------------- geometry and target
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


# ---------------------------------------------------------------------- compiled assembly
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
    return robot.mass_matrix(x, kin), robot.point_jacobians(kin, links, p)


@pytest.mark.parametrize("kind", ["tree", "dense"])
@pytest.mark.parametrize("flat, lam", [(True, 0.0), (False, 0.5)])
def test_setup_kernel_matches_dense_linear_algebra(biped, kind, flat, lam):
    """The compiled setup gives Eqs 70-71 (Q_1, q_1, v_free, target) and v_+ of Eq 66.

    A private-kernel test against an independent reference: numpy's dense solves on the
    same data. "tree": the biped's mass matrix, whose zeros left of each row's first
    nonzero (between limbs, in the reversed order) the Cholesky factor must keep exactly
    (no fill-in); "dense": a random SPD H. Tolerance 1e-12 relative: rounding of two
    different factorizations of a matrix with condition number ~1e4.
    """
    rng = np.random.default_rng(11)
    H, J = _sole_problem(biped, rng)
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
    L, GT, first = np.zeros((nv, nv)), np.zeros((3 * m, nv)), np.zeros(nv, dtype=np.int64)
    v_free, q, Q, target = np.zeros(nv), np.zeros(3 * m), np.zeros((3 * m, 3 * m)), np.zeros(m)
    assert problem._setup(H, J, R, flat, v, dfb, bias, lam, 3, L, GT, first, v_free, q, Q, target)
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
    problem._finish(L, GT, v_free, f, R, flat, 3, v_plus, f_C, f_W)
    if flat:
        f_W = f_C
    v_ref = v_free_ref + np.linalg.solve(H, rows.T @ f)  # Eq 66
    np.testing.assert_allclose(v_plus, v_ref, rtol=0, atol=1e-12 * np.abs(v_ref).max())
    np.testing.assert_array_equal(f_C, f.reshape(m, 3))
    np.testing.assert_allclose(f_W, np.einsum("mij,mj->mi", R, f_C), rtol=0, atol=1e-15)


# ---------------------------------------------------------------------- KKT residuals
def _from_impulses(v_minus, f_W):
    """v_+ of Eq 66 for the box's corner impulses f_W (4,3): v_- + H^-1 (dfb + K f)."""
    return v_minus + np.linalg.solve(H_BOX, DFB_GRAVITY + np.einsum("mia,mi->a", J_BOX, f_W))


def _turned(f_W, corner, angle):
    """f_W with one corner's friction turned by angle [rad] about the normal (same |f_t|)."""
    out = f_W.copy()
    c, s = np.cos(angle), np.sin(angle)
    x, y = out[corner, :2]
    out[corner, :2] = [c * x - s * y, s * x + c * y]
    return out


def _internal_pair(f_W, tangential):
    """f_W plus internal forces between the box's diagonal corners (same wrench, same v_+).

    tangential: a pair along the diagonal 0-3 of 0.01 N s; else normal impulses -0.01 at
    corners 0, 3 and +0.01 at 1, 2 (zero net force and moment about the COM).
    """
    out = f_W.copy()
    if tangential:
        d = (CORNERS[3] - CORNERS[0]) / np.linalg.norm(CORNERS[3] - CORNERS[0])
        out[0] -= 0.01 * d
        out[3] += 0.01 * d
    else:
        out[:, 2] += 0.01 * np.array([-1.0, 1.0, 1.0, -1.0])
    return out


@pytest.mark.parametrize(
    "case, flagged",
    [
        ("scaled", "eq84"),  # slide: all impulses 1e-3 too large
        ("turned", "eq84"),  # slide: one corner's friction turned 0.05 rad (still on the cone)
        ("stale", "eq66"),  # slide: impulses changed, v_+ not
        ("pair_out_of_cone", "eq79"),  # stick: an internal friction pair leaves a cone
        ("pair_pulling", "eq82"),  # stick: an internal normal pair pulls at two corners
    ],
)
def test_kkt_residuals_flag_wrong_impulses(case, flagged):
    """kkt_residuals passes a certified solution and flags it perturbed, beyond tolerance.

    The certified slide (closed form, active set) and stick of the box; each perturbation
    keeps v_+ consistent with the impulses (Eq 66) except "stale". The flagged residual
    must exceed 10x its tolerance (measured 25x to 3e5x: a clear flag, not rounding).
    """
    if case in ("scaled", "turned", "stale"):
        mu, v, V, P = SLIDE_MU, SLIDE_V, SLIDE_VT, M * SLIDE_VT
        res = ImpulseSolver(mu, 0.0).solve(
            H_BOX, J_BOX, UP, v, DFB_GRAVITY, None, ONE_BODY, CORNERS
        )
        assert res.method == "active_set"
    else:
        mu, v, V, P = 0.8, np.array([0.005, -0.002, -0.01, 0.0, 0.0, 0.0]), 0.01, 0.02
        res = ImpulseSolver(mu, 0.0).solve(H_BOX, J_BOX, UP, v, DFB_GRAVITY)
        assert res.method == "stick"
    assert_kkt(J_BOX, UP, v, res, mu, 0.0, H_BOX, DFB_GRAVITY, V, P)
    f = res.impulse_W
    if case == "scaled":
        wrong = f * (1.0 + 1e-3)
    elif case == "turned":
        wrong = _turned(f, 0, 0.05)
    elif case == "stale":
        wrong = f * (1.0 + 1e-3)
    else:
        wrong = _internal_pair(f, tangential=case == "pair_out_of_cone")
    v_plus = res.v_plus if case == "stale" else _from_impulses(v, wrong)
    r = kkt_residuals(J_BOX, UP, v, v_plus, wrong, mu, 0.0, None, H_BOX, DFB_GRAVITY)
    tol = kkt_tolerances(V, P)
    assert r[flagged] > 10.0 * tol[flagged], f"{flagged} residual {r[flagged]:.3e}"


# ---------------------------------------------------------------------- input checks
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
