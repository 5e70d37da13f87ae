"""Tests of biped_drake.control.foot_wrench_qp: the foot-wrench QP of Eqs 17-36.

References are independent of the module: the paper's A' (Eq 29) and K~ (Eq 14) typed out
here, Drake's SpatialForce, corner-force centers of pressure, Clarabel, and an exact dual
solve of the QP (its dual is a nonnegative least-squares problem when b = 0, solved by
Lawson-Hanson below).
"""

import logging
import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.solvers import ClarabelSolver, MathematicalProgramResult

from biped_drake.control.foot_wrench_qp import (
    FOOT_HALF_LENGTH,
    FOOT_HALF_WIDTH,
    FootWrenchQP,
    foot_constraint_matrix,
    wrench_about_com,
    wrench_map,
)
from biped_drake.report.metrics import zmp

MASS = 28.744  # [kg], Table 2
G = 9.81  # [m/s^2]
WEIGHT = MASS * G  # [N]
MU, MU_YAW = 0.8, 0.05  # [-], [m]; not given by the paper, typical values
DX, DY = FOOT_HALF_LENGTH, FOOT_HALF_WIDTH  # [m], 0.2 x 0.1 m sole
EPS = 1e-3
R_RIGHT = np.array([0.0, -0.1, -0.6])  # [m], right foot center relative to the COM
R_LEFT = np.array([0.0, 0.1, -0.6])
I3, ONES6 = np.eye(3), np.ones(6)
I3.setflags(write=False)
ONES6.setflags(write=False)

# Tolerances (with the solver's: Clarabel, gap/feasibility tolerances 1e-11 on a problem whose
# forces are ~300 N).
TOL_FEAS = 1e-8  # [N, N m] constraint violation: 1e-11 relative x ~1e3 scale, with margin
TOL_WRENCH = 1e-6  # [N, N m] realized wrench when u_E* is feasible (J* = 0). The stopping
# rule alone guarantees J <= ~1e-11, i.e. |K f - u| <= sqrt(2e-11) ~ 4.5e-6, but the last
# interior-point steps converge superlinearly: measured <= 1e-10 on feasible demands.
TOL_F = 1e-4  # [N, N m] f_A against the exact optimum: the internal-force direction has
# curvature only eps, so an objective error dJ moves it by sqrt(2 dJ / eps); measured <= 4e-6.


# ----------------------------------------------------------------------------------------------
# Independent references
# ----------------------------------------------------------------------------------------------


def skew(a):
    """[a x] built column by column from cross products with the unit vectors."""
    return np.column_stack([np.cross(a, e) for e in np.eye(3)])


def Rz(t):
    return RotationMatrix.MakeZRotation(t).matrix()


def random_rotation(rng):
    """Uniformly random rotation (normalized Gaussian quaternion)."""
    q = rng.normal(size=4)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()


def paper_A_prime(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY):
    """Eq 29 as printed, acting on [f; n] of one foot in its own frame."""
    return np.array(
        [
            [1, 0, -mu, 0, 0, 0],
            [-1, 0, -mu, 0, 0, 0],
            [0, 1, -mu, 0, 0, 0],
            [0, -1, -mu, 0, 0, 0],
            [0, 0, 1, 0, 0, 0],
            [0, 0, -1, 0, 0, 0],
            [0, 0, -d_y, 1, 0, 0],
            [0, 0, -d_y, -1, 0, 0],
            [0, 0, -d_x, 0, 1, 0],
            [0, 0, -d_x, 0, -1, 0],
            [0, 0, -mu_yaw, 0, 0, 1],
            [0, 0, -mu_yaw, 0, 0, -1],
        ],
        dtype=float,
    )


def paper_K(r_R, r_L):
    """Eq 14."""
    Z, I3 = np.zeros((3, 3)), np.eye(3)
    return np.block([[I3, Z, I3, Z], [skew(r_R), I3, skew(r_L), I3]])


def paper_limits(support_R, support_L, R_WR=I3, R_WL=I3, **params):
    """A (24, 12) and b (24,) of Eqs 28-34, limits applied to R_WF^T f and R_WF^T n."""
    A = np.zeros((24, 12))
    for k, R in enumerate((R_WR, R_WL)):
        T = np.zeros((6, 6))
        T[:3, :3] = T[3:, 3:] = R.T
        A[12 * k : 12 * k + 12, 6 * k : 6 * k + 6] = paper_A_prime(**params) @ T
    b = np.zeros(24)
    b[4] = np.inf if support_R else 0.0  # the 5th row of each foot (errata of Eq 31)
    b[16] = np.inf if support_L else 0.0
    return A, b


def paper_cost(f, u, r_R, r_L, eps=EPS, weights=ONES6, C2=None):
    """J_main + eps J_sub (Eqs 22-24) with C2 of Eq 27 unless given."""
    if C2 is None:
        C2 = np.block([[np.eye(6), -np.eye(6)], [-np.eye(6), np.eye(6)]])
    e = paper_K(r_R, r_L) @ f - u
    return 0.5 * e @ np.diag(weights) @ e + eps * 0.5 * f @ C2 @ f


def nnls(E, f, max_iter=500):
    """Lawson-Hanson: argmin ||E lam - f|| over lam >= 0 (exact active-set method)."""
    n = E.shape[1]
    lam = np.zeros(n)
    passive = np.zeros(n, bool)
    w = E.T @ f
    tol = 1e-12 * np.linalg.norm(E) * np.linalg.norm(f)  # round-off level of E^T (f - E lam)
    for _ in range(max_iter):
        if passive.all() or np.max(w[~passive], initial=-np.inf) <= tol:
            return lam
        passive[np.argmax(np.where(passive, -np.inf, w))] = True
        while True:
            z = np.zeros(n)
            z[passive] = np.linalg.lstsq(E[:, passive], f, rcond=None)[0]
            if np.all(z[passive] > 0.0):
                lam = z
                break
            m = passive & (z <= 0.0)
            alpha = np.min(lam[m] / (lam[m] - z[m]))
            lam = lam + alpha * (z - lam)
            passive &= lam > 1e-15
        w = E.T @ (f - E @ lam)
    raise RuntimeError("nnls did not converge")


def exact_qp(
    u,
    r_R,
    r_L,
    support_R,
    support_L,
    R_WR=I3,
    R_WL=I3,
    eps=EPS,
    weights=ONES6,
    **params,
):
    """Exact optimum of Eqs 35-36 (swing foot removed: its limits pin it to zero).

    With Q = L L^T positive definite and b = 0 on every finite row, the dual of
    min 1/2 f^T Q f - c0^T f s.t. A f <= 0 is min_{lam >= 0} |L^-1 (A^T lam - c0)|^2, an NNLS
    problem; f = Q^-1 (c0 - A^T lam). Returns f (12,) and the multipliers of the kept rows.
    """
    A, b = paper_limits(support_R, support_L, R_WR, R_WL, **params)
    keep = np.r_[np.full(6, support_R), np.full(6, support_L)]
    rows = np.r_[np.full(12, support_R), np.full(12, support_L)] & np.isfinite(b)
    K = paper_K(r_R, r_L)[:, keep]
    C2 = np.block([[np.eye(6), -np.eye(6)], [-np.eye(6), np.eye(6)]])
    Q = K.T @ np.diag(weights) @ K + (eps * C2 if support_R and support_L else 0.0)
    c0 = K.T @ np.diag(weights) @ u
    A_k = A[np.ix_(rows, keep)]
    assert np.all(b[rows] == 0.0)
    L = np.linalg.cholesky(Q)
    lam = nnls(np.linalg.solve(L, A_k.T), np.linalg.solve(L, c0))
    f = np.zeros(12)
    f[keep] = np.linalg.solve(Q, c0 - A_k.T @ lam)
    # Certificate: primal feasibility, dual feasibility (lam >= 0 by NNLS), complementarity.
    slack = -A_k @ f[keep]
    scale = max(1.0, np.abs(f).max())
    assert slack.min() > -1e-9 * scale
    assert np.abs(lam * slack).max() < 1e-9 * scale**2
    return f, lam


def max_violation(f, support_R, support_L, R_WR=I3, R_WL=I3, **params):
    A, b = paper_limits(support_R, support_L, R_WR, R_WL, **params)
    return float(np.max(A @ f - b))


def random_feasible_points(rng, n, support_R, support_L, R_WR=I3, R_WL=I3):
    """n random f_A (12,) inside the limits: sampled in each foot frame, rotated to world."""
    pts = np.zeros((n, 12))
    for k, (s, R) in enumerate(((support_R, R_WR), (support_L, R_WL))):
        if not s:
            continue
        fz = rng.uniform(0.0, 1.5 * WEIGHT, n)
        u = rng.uniform(-1.0, 1.0, (n, 5))
        f_F = np.column_stack([MU * fz * u[:, 0], MU * fz * u[:, 1], fz])
        n_F = np.column_stack([DY * fz * u[:, 2], DX * fz * u[:, 3], MU_YAW * fz * u[:, 4]])
        pts[:, 6 * k : 6 * k + 3] = f_F @ R.T
        pts[:, 6 * k + 3 : 6 * k + 6] = n_F @ R.T
    return pts


@pytest.fixture(params=[True, False], ids=["active_set", "clarabel"])
def qp(request):
    """The QP with its exact active-set layer, and without it (every solve by the program)."""
    return FootWrenchQP(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS, active_set=request.param)


@pytest.fixture
def clarabel_qp():
    """The QP solved by its MathematicalProgram and Clarabel only (the solver's failure path)."""
    return FootWrenchQP(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS, active_set=False)


# ----------------------------------------------------------------------------------------------
# Wrench map, limits, ZMP
# ----------------------------------------------------------------------------------------------


def test_wrench_map_matches_eq14_and_drake_spatial_force_shift():
    """K~ equals Eq 14, and K~ f_A equals the foot wrenches shifted to the COM by Drake."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        r_R, r_L = rng.normal(size=(2, 3))
        f_A = rng.normal(size=12) * 50
        np.testing.assert_array_equal(wrench_map(r_R, r_L), paper_K(r_R, r_L))
        total = np.zeros(6)
        for k, r in enumerate((r_R, r_L)):
            F = SpatialForce(tau=f_A[6 * k + 3 : 6 * k + 6], f=f_A[6 * k : 6 * k + 3])
            F_C = F.Shift(-r)  # from the foot center to the COM (p_FC = -r)
            total += np.r_[F_C.translational(), F_C.rotational()]
        # 1e-12: round-off on ~100 N m products.
        np.testing.assert_allclose(wrench_about_com(f_A, r_R, r_L), total, atol=1e-12)
        np.testing.assert_allclose(paper_K(r_R, r_L) @ f_A, total, atol=1e-12)


def test_foot_constraint_matrix_is_eq29_in_foot_frame():
    """foot_constraint_matrix equals Eq 29, and A' diag(R^T, R^T) for a rotated foot."""
    np.testing.assert_array_equal(foot_constraint_matrix(MU, MU_YAW, DX, DY), paper_A_prime())
    R = random_rotation(np.random.default_rng(8))
    T = np.zeros((6, 6))
    T[:3, :3] = T[3:, 3:] = R.T
    np.testing.assert_allclose(
        foot_constraint_matrix(MU, MU_YAW, DX, DY, R), paper_A_prime() @ T, atol=1e-15
    )


def test_zmp_is_center_of_pressure_of_corner_forces():
    """The ZMP of foot wrenches made of sole-corner forces is their center of pressure."""
    rng = np.random.default_rng(9)
    corners_F = np.array([[s * DX, t * DY, 0.0] for s in (-1, 1) for t in (-1, 1)])
    for _ in range(20):
        f_A = np.zeros(12)
        pts, wts = [], []
        centers = []
        for k in range(2):
            c = np.r_[rng.uniform(-0.3, 0.3, 2), 0.0]
            R = Rz(rng.uniform(-1, 1))
            centers.append(c)
            for p_F in corners_F:
                p = c + R @ p_F
                fz = rng.uniform(0, 100)
                force = np.r_[rng.uniform(-20, 20, 2), fz]  # tangential parts allowed
                f_A[6 * k : 6 * k + 3] += force
                f_A[6 * k + 3 : 6 * k + 6] += np.cross(p - c, force)
                pts.append(p)
                wts.append(fz)
        cop = np.average(pts, axis=0, weights=wts)
        # 1e-12 m: round-off.
        np.testing.assert_allclose(zmp(np.stack(centers), f_A.reshape(2, 6)), cop, atol=1e-12)
    assert np.all(np.isnan(zmp(np.zeros((2, 3)), np.zeros((2, 6)))))  # no normal force


# ----------------------------------------------------------------------------------------------
# (a) feasible demands are realized
# ----------------------------------------------------------------------------------------------


def test_qp_double_support_realizes_feasible_wrench(qp):
    """M g up, small horizontal force and moments, both feet: K~ f_A = u_E* to 1e-6."""
    u = np.array([8.0, -5.0, WEIGHT, 3.0, -4.0, 1.0])
    f = qp.solve(u, R_RIGHT, R_LEFT, True, True)
    np.testing.assert_allclose(paper_K(R_RIGHT, R_LEFT) @ f, u, atol=TOL_WRENCH)
    assert max_violation(f, True, True) <= TOL_FEAS
    assert qp.last_info.success and not qp.last_info.used_fallback
    np.testing.assert_allclose(qp.last_info.wrench, paper_K(R_RIGHT, R_LEFT) @ f, atol=1e-12)
    # the realizable demand leaves only the (zero) balance term: the feet carry equal wrenches
    np.testing.assert_allclose(f[:6], f[6:], atol=TOL_F)


@pytest.mark.parametrize("side", ["right", "left"])
def test_qp_single_support_realizes_feasible_wrench(qp, side):
    """One foot, a stance wrench inside its limits: K~ f_A = u_E* to 1e-6, the other is 0."""
    f_foot = np.array([10.0, -6.0, WEIGHT, 0.3 * DY * WEIGHT, -0.5 * DX * WEIGHT, 0.2])
    f_true = np.r_[f_foot, np.zeros(6)] if side == "right" else np.r_[np.zeros(6), f_foot]
    u = paper_K(R_RIGHT, R_LEFT) @ f_true
    f = qp.solve(u, R_RIGHT, R_LEFT, side == "right", side == "left")
    np.testing.assert_allclose(paper_K(R_RIGHT, R_LEFT) @ f, u, atol=TOL_WRENCH)
    np.testing.assert_allclose(f, f_true, atol=TOL_WRENCH)  # K_R is invertible: f is unique
    assert max_violation(f, side == "right", side == "left") <= TOL_FEAS


# ----------------------------------------------------------------------------------------------
# (b) infeasible demands: feasibility, cost, exact optimum
# ----------------------------------------------------------------------------------------------

INFEASIBLE = {
    # friction: horizontal force 1.3 mu M g
    "friction_double": (np.array([1.3 * MU * WEIGHT, 20.0, WEIGHT, 0, 0, 0]), True, True),
    # ZMP: pitch moment beyond both soles (forward ZMP 0.4 m beyond the foot centers)
    "zmp_double": (np.array([0, 0, WEIGHT, 0, -0.4 * WEIGHT, 0]), True, True),
    # single support: roll moment of the COM above the midpoint between the feet
    "zmp_single": (np.array([5.0, 0, WEIGHT, 0, 0, 0]), True, False),
    # pulling the robot up (f_z < 0 demanded) and yaw beyond mu'
    "pull_yaw": (np.array([0, 0, -50.0, 0, 0, 30.0]), True, True),
    "yaw_single": (np.array([0, 0, WEIGHT, 0, 0, 2 * MU_YAW * WEIGHT]), False, True),
}


@pytest.mark.parametrize("case", sorted(INFEASIBLE))
def test_qp_infeasible_demand_gives_constrained_optimum(qp, case):
    """Infeasible u_E*: limits hold, cost <= any feasible point's, f = exact optimum."""
    u, s_R, s_L = INFEASIBLE[case]
    f = qp.solve(u, R_RIGHT, R_LEFT, s_R, s_L)
    # 1. feasibility, checked on its own
    assert max_violation(f, s_R, s_L) <= TOL_FEAS
    # 2. the demand is indeed not realizable
    # (single support: J_sub of the default mode vanishes at any feasible point)
    C2 = None if (s_R and s_L) else np.zeros((12, 12))
    J = paper_cost(f, u, R_RIGHT, R_LEFT, C2=C2)
    assert qp.last_info.cost_main > 1.0
    # 3. no constructed feasible point is cheaper (1e-9 relative: solver gap 1e-11 x margin)
    rng = np.random.default_rng(10)
    for p in random_feasible_points(rng, 3000, s_R, s_L):
        assert J <= paper_cost(p, u, R_RIGHT, R_LEFT, C2=C2) + 1e-9 * max(1.0, J)
    fallback = qp.fallback_distribution(u, R_RIGHT, R_LEFT, s_R, s_L)
    assert max_violation(fallback, s_R, s_L) <= 1e-12
    assert J <= paper_cost(fallback, u, R_RIGHT, R_LEFT, C2=C2) + 1e-9 * max(1.0, J)
    # 4. equals the exact optimum (NNLS dual, certificate checked inside exact_qp)
    f_ref, _ = exact_qp(u, R_RIGHT, R_LEFT, s_R, s_L)
    np.testing.assert_allclose(f, f_ref, atol=TOL_F)
    J_ref = paper_cost(f_ref, u, R_RIGHT, R_LEFT, C2=C2)
    assert abs(J - J_ref) <= 1e-9 * max(1.0, J_ref)  # relative gap 1e-11 with margin
    assert qp.last_info.cost == pytest.approx(J, rel=1e-12)


def test_qp_random_demands_match_exact_optimum(qp):
    """Seeded random demands, supports and foot yaws: f_A matches the exact optimum."""
    rng = np.random.default_rng(11)
    for _ in range(60):
        s_R, s_L = [(True, True), (True, False), (False, True)][rng.integers(3)]
        com = np.array([rng.normal(0, 0.05), rng.normal(0, 0.03), 0.6])
        r_R = np.array([rng.uniform(-0.15, 0.15), -0.1, 0.0]) - com
        r_L = np.array([rng.uniform(-0.15, 0.15), 0.1, 0.0]) - com
        R_WR, R_WL = Rz(rng.normal(0, 0.3)), Rz(rng.normal(0, 0.3))
        u = np.r_[rng.normal(0, 0.4 * WEIGHT, 2), WEIGHT + rng.normal(0, 30), rng.normal(0, 10, 3)]
        f = qp.solve(u, r_R, r_L, s_R, s_L, R_WR, R_WL)
        f_ref, _ = exact_qp(u, r_R, r_L, s_R, s_L, R_WR, R_WL)
        assert max_violation(f, s_R, s_L, R_WR, R_WL) <= TOL_FEAS
        np.testing.assert_allclose(f, f_ref, atol=TOL_F)
        np.testing.assert_allclose(paper_K(r_R, r_L) @ f, paper_K(r_R, r_L) @ f_ref, atol=1e-5)


def test_qp_zmp_of_solution_stays_in_each_sole(qp):
    """Each foot's center of pressure (-n_y/f_z, n_x/f_z) lies inside its 0.2 x 0.1 m sole."""
    u = np.array([30.0, -20.0, WEIGHT, 15.0, -40.0, 2.0])  # beyond the soles: ZMP limits bind
    f = qp.solve(u, R_RIGHT, R_LEFT, True, True)
    for k in range(2):
        fz, n = f[6 * k + 2], f[6 * k + 3 : 6 * k + 6]
        assert abs(-n[1] / fz) <= DX + 1e-10 and abs(n[0] / fz) <= DY + 1e-10
    p = zmp(np.stack([R_RIGHT, R_LEFT]) + [0.0, 0.0, 0.6], f.reshape(2, 6))
    assert abs(p[0]) <= DX + 1e-10 and abs(p[1]) <= 0.1 + DY + 1e-10


# ----------------------------------------------------------------------------------------------
# (c) swing foot, (d) balance, (e) yawed foot
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("s_R, s_L", [(True, False), (False, True)])
def test_qp_swing_foot_wrench_is_exactly_zero(qp, s_R, s_L):
    """The swing foot (z = 0) gets exactly 0.0 in all six components, even if infeasible."""
    for u in (np.array([5.0, 1.0, WEIGHT, 1.0, 2.0, 0.1]), INFEASIBLE["friction_double"][0]):
        f = qp.solve(u, R_RIGHT, R_LEFT, s_R, s_L)
        swing = f[6:] if s_R else f[:6]
        assert np.all(swing == 0.0)
        assert np.any(f != 0.0)


def test_qp_no_support_gives_zero(qp):
    """With no supporting foot f_A = 0 (the only point satisfying the limits)."""
    f = qp.solve(np.array([0, 0, WEIGHT, 0, 0, 0]), R_RIGHT, R_LEFT, False, False)
    assert np.all(f == 0.0) and qp.last_info.status == "no_support"


@pytest.mark.parametrize("fx", [0.0, 30.0, 1.4 * MU * WEIGHT])
def test_qp_symmetric_feet_share_load_equally(qp, fx):
    """Mirror-symmetric feet and demand: equal normal loads, mirrored wrenches (eps term)."""
    r_R, r_L = np.array([0.02, -0.1, -0.6]), np.array([0.02, 0.1, -0.6])
    u = np.array([fx, 0.0, WEIGHT, 0.0, -5.0, 0.0])
    f = qp.solve(u, r_R, r_L, True, True)
    mirror = np.array([1, -1, 1, -1, 1, -1], dtype=float)  # y -> -y on forces and moments
    np.testing.assert_allclose(f[2], f[8], atol=TOL_F)
    np.testing.assert_allclose(f[:6], mirror * f[6:], atol=TOL_F)
    # Without eps the split is not unique: an unequal split with the same J_main = J_main*.
    if fx == 0.0:
        delta = np.zeros(12)
        delta[[2, 8]] = 20.0, -20.0  # 20 N moved to the right foot: roll moment -4 N m ...
        delta[[3, 9]] = 2.0  # ... cancelled by both soles
        np.testing.assert_allclose(paper_K(r_R, r_L) @ delta, 0.0, atol=1e-12)
        assert max_violation(f + delta, True, True) <= TOL_FEAS
        zero = np.zeros((12, 12))
        assert paper_cost(f + delta, u, r_R, r_L, C2=zero) == pytest.approx(
            paper_cost(f, u, r_R, r_L, C2=zero), abs=1e-9
        )  # same J_main (= 0)
        dJ = paper_cost(f + delta, u, r_R, r_L) - paper_cost(f, u, r_R, r_L)
        assert dJ == pytest.approx(EPS * 0.5 * 40.0**2, rel=1e-6)  # only eps J_sub tells


def test_qp_eps_barely_changes_main_index():
    """J_main*(eps=0) <= J_main(f_eps) <= J_main*(0) + eps J_sub(f_0) (Eq 24 optimality)."""
    u = np.array([0.9 * MU * WEIGHT, 40.0, WEIGHT, 10.0, -60.0, 3.0])
    qp0 = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, eps=0.0)
    qpe = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, eps=EPS)
    f0 = qp0.solve(u, R_RIGHT, R_LEFT, True, True)
    fe = qpe.solve(u, R_RIGHT, R_LEFT, True, True)
    zero = np.zeros((12, 12))
    J0 = paper_cost(f0, u, R_RIGHT, R_LEFT, C2=zero)
    Je = paper_cost(fe, u, R_RIGHT, R_LEFT, C2=zero)
    J_sub0 = paper_cost(f0, u, R_RIGHT, R_LEFT, eps=1.0) - J0
    assert J0 > 1.0  # the demand is infeasible
    tol = 1e-9 * J0  # relative solver gap 1e-11 on J ~ 1e3, with margin
    assert J0 - tol <= Je <= J0 + EPS * J_sub0 + tol


def test_qp_yawed_foot_friction_pyramid_in_foot_frame(qp):
    """Yaw 45 deg: a world-x force of 1.3 mu f_z is inside the foot-frame pyramid, realized."""
    f_true = np.r_[1.3 * MU * WEIGHT, 0.0, WEIGHT, 0.0, 0.0, 0.0, np.zeros(6)]
    u = paper_K(R_RIGHT, R_LEFT) @ f_true
    f = qp.solve(u, R_RIGHT, R_LEFT, True, False, R_WR=Rz(math.pi / 4))
    np.testing.assert_allclose(f, f_true, atol=TOL_WRENCH)
    assert max_violation(f, True, False, R_WR=Rz(math.pi / 4)) <= TOL_FEAS
    f_flat = qp.solve(u, R_RIGHT, R_LEFT, True, False)  # unyawed: |f_x| <= mu f_z binds
    assert qp.last_info.cost_main > 1.0
    assert abs(f_flat[0]) <= MU * f_flat[2] + TOL_FEAS


def test_qp_yawed_foot_zmp_limits_in_foot_frame(qp):
    """Yaw 90 deg: the sole's long axis is world y, so |n_x| may reach d_x f_z (not d_y)."""
    f_true = np.r_[np.zeros(6), 0.0, 0.0, WEIGHT, 0.08 * WEIGHT, 0.0, 0.0]
    u = paper_K(R_RIGHT, R_LEFT) @ f_true
    f = qp.solve(u, R_RIGHT, R_LEFT, False, True, R_WL=Rz(math.pi / 2))
    np.testing.assert_allclose(f, f_true, atol=TOL_WRENCH)
    f_flat = qp.solve(u, R_RIGHT, R_LEFT, False, True)
    assert abs(f_flat[9]) <= DY * f_flat[8] + TOL_FEAS  # clipped to the narrow half-width
    assert qp.last_info.cost_main > 1.0
    # tilted feet (roll/pitch): limits on R^T f, R^T n, against the exact optimum
    R_WR = RotationMatrix(AngleAxis(0.2, np.array([1.0, 0.3, 0.0]) / math.hypot(1.0, 0.3)))
    R_WR = R_WR.matrix()
    R_WL = Rz(0.5) @ RotationMatrix.MakeYRotation(0.1).matrix()
    u = np.array([60.0, -40.0, WEIGHT, 20.0, -10.0, 5.0])
    f = qp.solve(u, R_RIGHT, R_LEFT, True, True, R_WR, R_WL)
    assert max_violation(f, True, True, R_WR, R_WL) <= TOL_FEAS
    np.testing.assert_allclose(
        f, exact_qp(u, R_RIGHT, R_LEFT, True, True, R_WR, R_WL)[0], atol=TOL_F
    )


def test_qp_f_z_max_bounds_the_normal_force():
    """With f_z_max the supporting foot's normal force stays <= f_z_max."""
    qp = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, f_z_max=100.0)
    f = qp.solve(np.array([0, 0, WEIGHT, 0, 0, 0]), R_RIGHT, R_LEFT, True, False)
    assert f[2] == pytest.approx(100.0, abs=TOL_FEAS)
    assert max_violation(f, True, False) <= TOL_FEAS  # paper limits with z = inf ...
    assert f[2] <= 100.0 + TOL_FEAS  # ... and the bound row
    assert qp.last_info.max_violation <= TOL_FEAS


def test_qp_paper_sub_index_in_single_support_is_ridge_regression():
    """sub_index_in_single_support=True keeps Eq 27: f = (K^T C1 K + eps I)^-1 K^T C1 u."""
    qp = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, eps=0.05, sub_index_in_single_support=True)
    u = paper_K(R_RIGHT, R_LEFT) @ np.r_[5.0, 2.0, WEIGHT, 1.0, -1.0, 0.1, np.zeros(6)]
    f = qp.solve(u, R_RIGHT, R_LEFT, True, False)
    K = paper_K(R_RIGHT, R_LEFT)[:, :6]
    ridge = np.linalg.solve(K.T @ K + 0.05 * np.eye(6), K.T @ u)  # limits inactive here
    np.testing.assert_allclose(f[:6], ridge, atol=1e-6)  # solver accuracy on a ~300 N answer
    assert np.linalg.norm(K @ f[:6] - u) > 1e-3  # the bias the default mode removes


# ----------------------------------------------------------------------------------------------
# (f) program reuse, (g) bad inputs, (h) failure path
# ----------------------------------------------------------------------------------------------


def test_qp_reuses_one_program(qp):
    """Repeated solves with changing data keep one program with 12 variables and 2 bindings."""
    prog = qp.program
    rng = np.random.default_rng(13)
    for i in range(50):
        s_R, s_L = [(True, True), (True, False), (False, True)][i % 3]
        u = np.r_[rng.normal(0, 100, 2), WEIGHT, rng.normal(0, 10, 3)]
        qp.solve(u, R_RIGHT, R_LEFT, s_R, s_L, Rz(rng.normal()), Rz(rng.normal()))
        assert qp.program is prog
        assert prog.num_vars() == 12
        assert len(prog.GetAllCosts()) == 1 and len(prog.quadratic_costs()) == 1
        assert len(prog.GetAllConstraints()) == 1 and len(prog.linear_constraints()) == 1
        assert prog.linear_constraints()[0].evaluator().num_constraints() == 24
    assert qp.num_solves == 50 and qp.num_failures == 0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(mu=-0.1), "mu"),
        (dict(mu=np.nan), "mu"),
        (dict(mu_yaw=-1e-3), "mu_yaw"),
        (dict(d_x=0.0), "d_x"),
        (dict(d_y=-0.05), "d_y"),
        (dict(eps=-1e-6), "eps"),
        (dict(weights=(1, 1, 1, 1, 1, 0)), "weights"),
        (dict(weights=(1, 1, 1, 1, 1)), "weights"),
        (dict(weights=(1, 1, 1, 1, 1, np.inf)), "weights"),
        (dict(f_z_max=0.0), "f_z_max"),
        (dict(mu="high"), "mu"),
    ],
)
def test_qp_constructor_rejects_bad_parameters(kwargs, name):
    """Invalid parameters raise ValueError naming the argument."""
    args = dict(mu=MU, mu_yaw=MU_YAW)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        FootWrenchQP(**args)


@pytest.mark.parametrize(
    "index, value, name",
    [
        (0, np.r_[0, 0, np.nan, 0, 0, 0], "u_star"),
        (0, np.zeros(5), "u_star"),
        (1, np.zeros(2), "r_R"),
        (2, [0, np.inf, 0], "r_L"),
        (5, np.diag([1.0, -1.0, 1.0]), "R_WR"),
        (6, np.eye(4), "R_WL"),
        (6, 1.01 * np.eye(3), "R_WL"),
    ],
)
def test_qp_solve_rejects_bad_inputs(qp, index, value, name):
    """Non-finite, misshaped or non-rotation solve inputs raise ValueError naming them."""
    args = [np.r_[0, 0, WEIGHT, 0, 0, 0], R_RIGHT, R_LEFT, True, True, np.eye(3), np.eye(3)]
    args[index] = value
    with pytest.raises(ValueError, match=name):
        qp.solve(*args)


def test_qp_solve_rejects_non_bool_support(qp):
    """Support flags must be bool (or 0/1): anything else raises TypeError naming it."""
    u = np.r_[0, 0, WEIGHT, 0, 0, 0]
    with pytest.raises(TypeError, match="support_L"):
        qp.solve(u, R_RIGHT, R_LEFT, True, "yes")
    with pytest.raises(TypeError, match="support_R"):
        qp.solve(u, R_RIGHT, R_LEFT, 2, True)


class _FailingSolver:
    """Stands in for Clarabel and returns a result that reports no success."""

    def Solve(self, prog, initial_guess, options):  # noqa: N802 (Drake's name)
        return MathematicalProgramResult()


def test_qp_failure_falls_back_and_reports(clarabel_qp, monkeypatch, caplog):
    """A failed solve returns the feasible closed-form fallback, counts it and warns."""
    qp = clarabel_qp
    monkeypatch.setattr(qp, "_solver", _FailingSolver())
    u = np.array([50.0, 0.0, WEIGHT, 0.0, 0.0, 0.0])
    r_R, r_L = np.array([0.05, -0.1, -0.6]), np.array([-0.05, 0.1, -0.6])
    with caplog.at_level(logging.WARNING, logger="biped_drake.control.foot_wrench_qp"):
        f = qp.solve(u, r_R, r_L, True, True)
    assert qp.num_failures == 1 and qp.last_info.used_fallback and not qp.last_info.success
    assert "solver failed" in caplog.text
    np.testing.assert_array_equal(f, qp.fallback_distribution(u, r_R, r_L, True, True))
    assert max_violation(f, True, True) <= 1e-12
    # Lever rule: the COM (origin) is midway between the feet -> equal shares of M g.
    assert f[2] == pytest.approx(WEIGHT / 2, rel=1e-12) and f[8] == pytest.approx(WEIGHT / 2)
    np.testing.assert_allclose(qp.last_info.wrench, paper_K(r_R, r_L) @ f, atol=1e-12)


def test_qp_real_solver_failure_is_reported(clarabel_qp, caplog):
    """Clarabel stopped at one iteration (iteration limit) triggers the fallback and warning."""
    qp = clarabel_qp
    qp._options.SetOption(ClarabelSolver.id(), "max_iter", 1)  # private: inject a failure
    u = INFEASIBLE["friction_double"][0]
    with caplog.at_level(logging.WARNING, logger="biped_drake.control.foot_wrench_qp"):
        f = qp.solve(u, R_RIGHT, R_LEFT, True, True)
    assert qp.num_failures == 1 and qp.last_info.used_fallback
    assert qp.last_info.status == "MaxIterations"
    assert "MaxIterations" in caplog.text
    assert max_violation(f, True, True) <= 1e-12


def test_fallback_distribution_is_feasible_for_tilted_feet():
    """The fallback satisfies every limit (foot frames, f_z_max) for random tilted feet."""
    qp = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, f_z_max=200.0)
    rng = np.random.default_rng(14)
    for _ in range(100):
        s_R, s_L = [(True, True), (True, False), (False, True)][rng.integers(3)]
        R_WR = RotationMatrix(AngleAxis(rng.uniform(0, 0.5), [1.0, 0.0, 0.0])).matrix() @ Rz(1)
        R_WL = RotationMatrix(AngleAxis(rng.uniform(0, 0.5), [0.0, 1.0, 0.0])).matrix()
        u = np.r_[rng.normal(0, 50, 2), rng.uniform(-50, 400), rng.normal(0, 5, 3)]
        r_R, r_L = rng.normal(0, 0.2, (2, 3))
        f = qp.fallback_distribution(u, r_R, r_L, s_R, s_L, R_WR, R_WL)
        A, b = paper_limits(s_R, s_L, R_WR, R_WL)
        b[[4, 16]] = np.minimum(b[[4, 16]], 200.0)
        assert np.max(A @ f - b) <= 1e-12  # only round-off: the point is on the sole normal
        uncapped = FootWrenchQP(mu=MU, mu_yaw=MU_YAW).fallback_distribution(
            u, r_R, r_L, s_R, s_L, R_WR, R_WL
        )
        # the world vertical force is the demand max(u_z, 0) (1e-12: round-off on ~400 N)
        assert uncapped[2] + uncapped[8] == pytest.approx(max(u[2], 0.0), abs=1e-12)


def test_fallback_lever_rule_balances_roll_moment():
    """The double-support fallback split cancels the moment of M g about the COM."""
    qp = FootWrenchQP(mu=MU, mu_yaw=MU_YAW)
    r_R, r_L = np.array([0.0, -0.05, -0.6]), np.array([0.0, 0.15, -0.6])  # COM nearer right
    f = qp.fallback_distribution(np.r_[0, 0, WEIGHT, 0, 0, 0], r_R, r_L, True, True)
    assert f[2] == pytest.approx(0.75 * WEIGHT, rel=1e-12)  # lever rule: 0.15 / 0.2
    np.testing.assert_allclose(paper_K(r_R, r_L) @ f, [0, 0, WEIGHT, 0, 0, 0], atol=1e-12)


# ----------------------------------------------------------------------------------------------
# (i) the exact active-set layer before the solver
# ----------------------------------------------------------------------------------------------

TOL_EXACT = 1e-8  # [N, N m] two exact answers (active set vs NNLS dual): round-off on ~300 N
# amplified by cond(Q) ~ 1e4 (the eps-curvature direction); measured <= 1.2e-10.


def random_problem(rng, support):
    """Seeded walking-like data: foot centers about the COM, yawed feet, a demand u_E* (half
    of them the wrench of a random point inside the limits, so feasible).
    """
    com = np.array([rng.normal(0, 0.05), rng.normal(0, 0.03), 0.6])
    r_R = np.array([rng.uniform(-0.15, 0.15), -0.1, 0.0]) - com
    r_L = np.array([rng.uniform(-0.15, 0.15), 0.1, 0.0]) - com
    R_WR, R_WL = Rz(rng.normal(0, 0.3)), Rz(rng.normal(0, 0.3))
    if rng.random() < 0.5:  # feasible: the wrench of a random point inside the limits
        f_true = random_feasible_points(rng, 1, *support, R_WR, R_WL)[0]
        return paper_K(r_R, r_L) @ f_true, r_R, r_L, R_WR, R_WL, True
    # mostly infeasible: large horizontal forces and moments
    u = np.r_[rng.normal(0, 0.4 * WEIGHT, 2), WEIGHT + rng.normal(0, 30), rng.normal(0, 10, 3)]
    return u, r_R, r_L, R_WR, R_WL, False


@pytest.mark.parametrize("support", [(True, True), (True, False), (False, True)])
def test_active_set_layer_equals_clarabel_and_exact_optimum(support):
    """Per support phase, seeded feasible and infeasible demands: the layer certifies every
    one, equals the exact (NNLS dual) optimum and Clarabel's answer, and holds every limit.
    """
    fast = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS)
    slow = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS, active_set=False)
    rng = np.random.default_rng(20 + 2 * support[0] + support[1])
    num_feasible = compared = 0
    for _ in range(150):
        u, r_R, r_L, R_WR, R_WL, feasible = random_problem(rng, support)
        f = fast.solve(u, r_R, r_L, *support, R_WR, R_WL)
        info = fast.last_info
        assert info.status == "active_set" and info.success and not info.used_fallback
        f_ref, _ = exact_qp(u, r_R, r_L, *support, R_WR, R_WL)
        np.testing.assert_allclose(f, f_ref, atol=TOL_EXACT)
        # 1e-9 [N]: the certificate's 1e-12 relative feasibility on forces ~1e3 N
        assert max_violation(f, *support, R_WR, R_WL) <= 1e-9
        if feasible and not all(support):  # K_stance invertible: realized exactly
            num_feasible += 1  # (in double support eps J_sub trades against J_main)
            np.testing.assert_allclose(paper_K(r_R, r_L) @ f, u, atol=1e-9)  # round-off
        f_slow = slow.solve(u, r_R, r_L, *support, R_WR, R_WL)
        if slow.last_info.used_fallback:  # Clarabel failed (InsufficientProgress): no answer
            continue
        compared += 1
        np.testing.assert_allclose(f, f_slow, atol=TOL_F)  # Clarabel's accuracy (class notes)
        J, J_slow = info.cost, slow.last_info.cost
        assert abs(J - J_slow) <= 1e-9 * max(1.0, J_slow)  # Clarabel's relative gap 1e-11
        assert J <= J_slow + 1e-12 * max(1.0, J_slow)  # exact: never worse than the solver
    assert num_feasible > 50 or all(support)
    assert compared >= 140  # Clarabel fails on a few near-boundary feasible demands
    stats = fast.solver_stats()
    assert stats["clarabel"] == 0 and stats["guess"] + stats["active_set"] == 150


@pytest.mark.parametrize("variant", ["f_z_max", "tilted", "paper_sub"])
def test_active_set_layer_equals_clarabel_on_other_limits(variant):
    """With a finite f_z_max (b != 0), tilted feet, or Eq 27 kept in single support, the
    layer's answers hold every limit and equal Clarabel's (same cost to 1e-9 relative).
    """
    kw = dict(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS)
    if variant == "f_z_max":
        kw["f_z_max"] = 0.6 * WEIGHT  # binds in single support and in uneven double support
    if variant == "paper_sub":
        kw.update(eps=0.05, sub_index_in_single_support=True)
    fast, slow = FootWrenchQP(**kw), FootWrenchQP(**kw, active_set=False)
    rng = np.random.default_rng(30)
    compared = 0
    for k in range(150):
        support = [(True, True), (True, False), (False, True)][k % 3]
        u, r_R, r_L, R_WR, R_WL, _ = random_problem(rng, support)
        if variant == "tilted":
            R_WR = RotationMatrix(AngleAxis(rng.uniform(0, 0.4), [1.0, 0.0, 0.0])).matrix() @ R_WR
            R_WL = RotationMatrix(AngleAxis(rng.uniform(0, 0.4), [0.0, 1.0, 0.0])).matrix() @ R_WL
        f = fast.solve(u, r_R, r_L, *support, R_WR, R_WL)
        A, b = paper_limits(*support, R_WR, R_WL)
        b[[4, 16]] = np.minimum(b[[4, 16]], kw.get("f_z_max", np.inf))
        assert np.max(A @ f - b) <= 1e-9  # [N]: 1e-12 relative on ~1e3 N
        assert fast.last_info.status == "active_set"
        f_slow = slow.solve(u, r_R, r_L, *support, R_WR, R_WL)
        if slow.last_info.used_fallback:  # Clarabel can fail (InsufficientProgress): no reference
            continue
        compared += 1
        J, J_slow = fast.last_info.cost, slow.last_info.cost
        assert abs(J - J_slow) <= 1e-9 * max(1.0, J_slow)
        assert J <= J_slow + 1e-12 * max(1.0, J_slow)
        np.testing.assert_allclose(f, f_slow, atol=TOL_F)
    assert compared >= 145 and fast.solver_stats()["clarabel"] == 0


def test_solver_stats_count_each_path():
    """solver_stats counts no-support, guess, active-set and Clarabel answers; a singular Q
    (eps = 0 in double support) is left to Clarabel, whose answer holds every limit.
    """
    qp = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS)
    u_bad = INFEASIBLE["friction_double"][0]
    qp.solve(u_bad, R_RIGHT, R_LEFT, False, False)
    u_inside = paper_K(R_RIGHT, R_LEFT) @ np.r_[0.0, 0.0, WEIGHT, np.zeros(9)]
    qp.solve(u_inside, R_RIGHT, R_LEFT, True, False)  # no limit binds: the empty guess holds
    qp.solve(u_bad, R_RIGHT, R_LEFT, True, True)  # rows bind: the active-set method
    qp.solve(u_bad, R_RIGHT, R_LEFT, True, True)  # same problem: the previous set certifies
    assert qp.solver_stats() == {"no_support": 1, "guess": 2, "active_set": 1, "clarabel": 0}
    assert qp.num_solves == 4
    singular = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, eps=0.0)
    f = singular.solve(u_bad, R_RIGHT, R_LEFT, True, True)
    assert singular.solver_stats()["clarabel"] == 1 and singular.last_info.status == "Solved"
    assert max_violation(f, True, True) <= TOL_FEAS


def test_active_set_layer_failure_path_uses_program_and_fallback(monkeypatch, caplog):
    """When the layer does not certify (singular Q) and the solver fails, the fallback holds."""
    qp = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, eps=0.0)
    monkeypatch.setattr(qp, "_solver", _FailingSolver())
    u = np.array([50.0, 0.0, WEIGHT, 0.0, 0.0, 0.0])
    with caplog.at_level(logging.WARNING, logger="biped_drake.control.foot_wrench_qp"):
        f = qp.solve(u, R_RIGHT, R_LEFT, True, True)
    assert qp.num_failures == 1 and qp.last_info.used_fallback and "solver failed" in caplog.text
    np.testing.assert_array_equal(f, qp.fallback_distribution(u, R_RIGHT, R_LEFT, True, True))


def test_qp_program_is_updated_when_solved():
    """After a Clarabel solve the program's cost at df = f - f0 is J(f) and its limits hold."""
    qp = FootWrenchQP(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS, active_set=False)
    rng = np.random.default_rng(40)
    for k in range(10):
        support = [(True, True), (True, False), (False, True)][k % 3]
        u, r_R, r_L, R_WR, R_WL, _ = random_problem(rng, support)
        f = qp.solve(u, r_R, r_L, *support, R_WR, R_WL)
        df = f - qp._f0
        cost = qp.program.quadratic_costs()[0].evaluator().Eval(df)[0]
        C2 = None if all(support) else np.zeros((12, 12))
        J = paper_cost(f, u, r_R, r_L, C2=C2)  # the program's objective is J itself (notes)
        assert cost == pytest.approx(J, rel=1e-9, abs=1e-9)  # round-off of J ~ 1e3 (N^2)
        limits = qp.program.linear_constraints()[0].evaluator()
        assert np.max(limits.Eval(df) - limits.upper_bound()) <= TOL_FEAS


@pytest.mark.parametrize("active_set", [True, False], ids=["active_set", "clarabel"])
def test_double_support_box_is_the_smaller_qp_in_double_support_only(active_set):
    """double_support_box (d_x', d_y'): in double support the QP is exactly the QP of a sole
    with that box (Eqs 20-21 with d_x', d_y'), in single support the one with (d_x, d_y);
    seeded walking-like demands, half of them infeasible (the boxes bind)."""
    box = (0.05, 0.025)
    kw = dict(mu=MU, mu_yaw=MU_YAW, eps=EPS, active_set=active_set)
    both = FootWrenchQP(d_x=DX, d_y=DY, double_support_box=box, **kw)
    small = FootWrenchQP(d_x=box[0], d_y=box[1], **kw)
    full = FootWrenchQP(d_x=DX, d_y=DY, **kw)
    assert both.double_support_box == box and full.double_support_box == (DX, DY)
    rng = np.random.default_rng(50)
    binds = 0
    for support in [(True, True), (True, False), (False, True)] * 30:
        u, r_R, r_L, R_WR, R_WL, _ = random_problem(rng, support)
        f = both.solve(u, r_R, r_L, *support, R_WR, R_WL)
        same = small if all(support) else full
        f_same = same.solve(u, r_R, r_L, *support, R_WR, R_WL)
        if both.last_info.used_fallback or same.last_info.used_fallback:
            continue  # Clarabel's rare InsufficientProgress (test above): no answer to compare
        # the same problem data through the same path: equal to round-off (1e-9 N)
        np.testing.assert_allclose(f, f_same, atol=1e-9)
        if all(support):  # each sole's ZMP inside the small box, in the sole's frame
            for k, R in ((0, R_WR), (1, R_WL)):
                f_F, n_F = R.T @ f[6 * k : 6 * k + 3], R.T @ f[6 * k + 3 : 6 * k + 6]
                assert abs(n_F[0]) <= box[1] * f_F[2] + 1e-9
                assert abs(n_F[1]) <= box[0] * f_F[2] + 1e-9
                binds += abs(n_F[1]) > box[0] * f_F[2] - 1e-6
    assert binds > 5  # the small box was active: the check above was not vacuous


@pytest.mark.parametrize("box", [(0.2, 0.02), (0.05, 0.06), (0.0, 0.02), (0.05,), "ab", None])
def test_double_support_box_must_fit_the_sole(box):
    """A box larger than the single-support one, non-positive, or not two numbers: ValueError
    naming double_support_box (None is the default: the single-support box)."""
    if box is None:
        assert FootWrenchQP(mu=MU, mu_yaw=MU_YAW).double_support_box == (DX, DY)
        return
    with pytest.raises(ValueError, match="double_support_box"):
        FootWrenchQP(mu=MU, mu_yaw=MU_YAW, double_support_box=box)


@pytest.mark.parametrize("case", sorted(INFEASIBLE))
@pytest.mark.parametrize("active_set", [True, False], ids=["active_set", "clarabel"])
def test_qp_weights_of_one_solve_equal_a_qp_built_with_them(case, active_set):
    """solve(..., weights=w) is the QP built with C1 = diag(w) (Eq 26; the posture's hip
    strategy lowers w4, w5 while a step answers a push), bitwise from the same (fresh) warm
    start; weights=None is the built one's. Infeasible demands, where the weights decide
    the compromise."""
    u, s_R, s_L = INFEASIBLE[case]
    w = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 1.0])

    def fresh(weights=(1.0,) * 6):
        return FootWrenchQP(mu=MU, mu_yaw=MU_YAW, d_x=DX, d_y=DY, eps=EPS, weights=weights,
                            active_set=active_set)  # fmt: skip

    f_ref = fresh(w).solve(u, R_RIGHT, R_LEFT, s_R, s_L)
    np.testing.assert_array_equal(fresh().solve(u, R_RIGHT, R_LEFT, s_R, s_L, weights=w), f_ref)
    default = fresh().solve(u, R_RIGHT, R_LEFT, s_R, s_L)
    np.testing.assert_array_equal(
        fresh().solve(u, R_RIGHT, R_LEFT, s_R, s_L, weights=None), default
    )
    if case != "pull_yaw":  # its optimum (no force at all) is every weighting's
        assert np.abs(default - f_ref).max() > 1e-3  # the weights matter for this demand
    with pytest.raises(ValueError, match="weights must be > 0"):
        fresh().solve(u, R_RIGHT, R_LEFT, s_R, s_L, weights=[1.0, 1.0, 1.0, 0.0, 1.0, 1.0])
