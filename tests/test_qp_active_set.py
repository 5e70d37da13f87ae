"""Tests of biped_drake.control.qp_active_set: the certified exact active-set QP solver.

References are independent of the module: QPs built from their optimality conditions (the
optimum and its multipliers known in closed form), an exact dual solve by SciPy's NNLS
(Lawson-Hanson), Clarabel through a MathematicalProgram, and numpy's dense KKT solve.
"""

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions
from scipy.optimize import nnls

from biped_drake.control import qp_active_set as qpa
from biped_drake.control.foot_wrench_qp import foot_constraint_matrix, wrench_map

MASS = 28.744  # [kg], Table 2
WEIGHT = MASS * 9.81  # [N]
MU, MU_YAW = 0.8, 0.05  # [-], [m]; typical values
EPS = 1e-3
R_RIGHT = np.array([0.0, -0.1, -0.6])  # [m], right foot center relative to the COM
R_LEFT = np.array([0.0, 0.1, -0.6])

TOL_EXACT = 1e-8  # [N, N m] two exact answers (active set vs NNLS dual): round-off on ~300 N
# amplified by cond(Q) ~ 1e4 (the eps-curvature direction); measured <= 1.2e-10.


# ----------------------------------------------------------------------------------------------
# Problems and independent references
# ----------------------------------------------------------------------------------------------


def constructed_qp(rng, n, m, q, cond):
    """A seeded QP whose optimum is known: Q with condition number cond, rows W (q of m)
    active at x* with multipliers in [0.5, 2], the others 0.1-1 slack (one of them b = inf),
    c = Q x* + A^T lam* (stationarity). Returns Q, c, A, b, x*, lam*, the active mask.
    """
    U, _ = np.linalg.qr(rng.normal(size=(n, n)))
    Q = (U * np.geomspace(1.0, cond, n)) @ U.T
    Q = 0.5 * (Q + Q.T)
    A = rng.normal(size=(m, n))
    x = rng.normal(size=n)
    active = np.zeros(m, dtype=bool)
    active[rng.choice(m, q, replace=False)] = True
    lam = np.where(active, rng.uniform(0.5, 2.0, m), 0.0)
    b = A @ x + np.where(active, 0.0, rng.uniform(0.1, 1.0, m))
    b[np.flatnonzero(~active)[0]] = np.inf  # a row that never binds
    return Q, Q @ x + A.T @ lam, A, b, x, lam, active


def double_support_qp(u):
    """Q, c, A, b of the foot-wrench QP (Eqs 35-36) in double support with unit weights."""
    K = wrench_map(R_RIGHT, R_LEFT)
    C2 = np.block([[np.eye(6), -np.eye(6)], [-np.eye(6), np.eye(6)]])
    A = np.zeros((24, 12))
    A[:12, :6] = A[12:, 6:] = foot_constraint_matrix(MU, MU_YAW, 0.1, 0.05)
    b = np.zeros(24)
    b[[4, 16]] = np.inf  # f_z <= z = inf (Eqs 33-34)
    return K.T @ K + EPS * C2, K.T @ u, A, b


def dual_optimum(Q, c, A, b):
    """Exact optimum when every finite b is 0: with Q = L L^T the dual is the NNLS problem
    min_{lam >= 0} |L^-1 (A^T lam - c)|, and x = Q^-1 (c - A^T lam)."""
    rows = np.isfinite(b)
    assert np.all(b[rows] == 0.0)
    L = np.linalg.cholesky(Q)
    lam_rows, _ = nnls(np.linalg.solve(L, A[rows].T), np.linalg.solve(L, c), maxiter=1000)
    return np.linalg.solve(Q, c - A[rows].T @ lam_rows)


def clarabel_optimum(Q, c, A, b):
    """The QP solved by Clarabel through a MathematicalProgram (tolerances 1e-10)."""
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(Q.shape[0])
    prog.AddQuadraticCost(Q, -c, x, is_convex=True)
    prog.AddLinearConstraint(A, np.full(b.shape, -np.inf), b, x)
    options = SolverOptions()
    for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        options.SetOption(ClarabelSolver.id(), key, 1e-10)
    result = ClarabelSolver().Solve(prog, None, options)
    assert result.is_success()
    return result.GetSolution(x)


def kkt_numpy(Q, c, A, b, rows):
    """x, lam of the KKT system with the given rows as equalities (dense numpy solve)."""
    n, W = Q.shape[0], np.flatnonzero(rows)
    M = np.block([[Q, A[W].T], [A[W], np.zeros((W.size, W.size))]])
    sol = np.linalg.solve(M, np.r_[c, b[W]])
    lam = np.zeros(A.shape[0])
    lam[W] = sol[n:]
    return sol[:n], lam


def solve(Q, c, A, b, guess=None):
    """Run solve_qp; return (code, x, lam, guess after the call)."""
    guess = np.zeros(A.shape[0], dtype=bool) if guess is None else guess.copy()
    x, lam = np.empty(Q.shape[0]), np.empty(A.shape[0])
    code = qpa.solve_qp(Q, c, A, b, guess, x, lam)
    return code, x, lam, guess


# ----------------------------------------------------------------------------------------------
# Optimum
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "n, m, q, cond", [(6, 12, 0, 1e2), (6, 12, 3, 1e3), (12, 24, 3, 1e4), (12, 24, 12, 1e2)]
)
def test_solve_qp_finds_constructed_optimum(n, m, q, cond):
    """Seeded QPs with a known optimum: the certified answer is x*, lam*; its active set is
    stored in guess and accepted as it stands on the next call (GUESS)."""
    rng = np.random.default_rng(100 * n + q)
    for _ in range(20):
        Q, c, A, b, x_ref, lam_ref, active = constructed_qp(rng, n, m, q, cond)
        code, x, lam, guess = solve(Q, c, A, b)
        assert code == (qpa.GUESS if q == 0 else qpa.ACTIVE_SET)  # q = 0: the empty guess
        # 1e-12 x cond: round-off of an O(1) solution amplified by cond(Q) (and the KKT rows)
        tol = 1e-12 * cond * max(1.0, np.abs(x_ref).max())
        np.testing.assert_allclose(x, x_ref, atol=tol)
        np.testing.assert_allclose(lam, lam_ref, atol=tol * np.abs(c).max())
        if q:
            np.testing.assert_array_equal(guess, active)
        code2, x2, _, _ = solve(Q, c, A, b, guess)
        assert code2 == qpa.GUESS
        np.testing.assert_allclose(x2, x, atol=tol)  # the same rows (in index order)


def test_solve_qp_matches_clarabel_on_random_qps():
    """Random QPs (the origin feasible, many rows binding): every answer is certified, holds
    the limits and has Clarabel's cost (1e-9 relative) and point (1e-6)."""
    rng = np.random.default_rng(7)
    for k in range(100):
        n, m = (6, 12) if k % 2 else (12, 24)
        U, _ = np.linalg.qr(rng.normal(size=(n, n)))
        Q = (U * np.geomspace(1.0, 1e3, n)) @ U.T
        Q = 0.5 * (Q + Q.T)
        c, A, b = 10.0 * rng.normal(size=n), rng.normal(size=(m, n)), rng.uniform(0, 1, m)
        code, x, lam, _ = solve(Q, c, A, b)
        assert code in (qpa.GUESS, qpa.ACTIVE_SET)
        assert np.max(A @ x - b) <= 1e-12 * max(1.0, np.abs(x).max()) * np.abs(A).sum(1).max()
        x_ref = clarabel_optimum(Q, c, A, b)
        J, J_ref = 0.5 * x @ Q @ x - c @ x, 0.5 * x_ref @ Q @ x_ref - c @ x_ref
        # Clarabel's 1e-10 gap: its cost is above the exact one by at most ~1e-10 relative
        assert J <= J_ref + 1e-12 * max(1.0, abs(J_ref))
        assert abs(J - J_ref) <= 1e-9 * max(1.0, abs(J_ref))
        np.testing.assert_allclose(x, x_ref, atol=1e-6)  # sqrt(gap) x cond on O(1) answers


def test_singular_or_infeasible_qp_needs_solver():
    """A singular Q (no Cholesky factor) or an infeasible QP is left to a solver."""
    Q = np.diag([1.0, 0.0])
    A = np.array([[1.0, 0.0]])
    assert solve(Q, np.ones(2), A, np.ones(1))[0] == qpa.NEED_SOLVER
    A = np.array([[1.0], [-1.0]])  # x <= -1 and x >= 1
    assert solve(np.eye(1), np.zeros(1), A, np.array([-1.0, -1.0]))[0] == qpa.NEED_SOLVER


# ----------------------------------------------------------------------------------------------
# Guess and certificate (on the foot-wrench QP in double support)
# ----------------------------------------------------------------------------------------------


def test_active_set_wrong_guess_is_rejected():
    """A wrong active-set guess fails the certificate (a row missing, an extra row) and the
    method recovers the optimum; the right guess is accepted as it stands.
    """
    u = np.array([1.3 * MU * WEIGHT, 20.0, WEIGHT, 0, 0, 0])  # friction and ZMP limits bind
    Q, c, A, b = double_support_qp(u)
    f_ref = dual_optimum(Q, c, A, b)
    code, x, lam, right = solve(Q, c, A, b)
    assert code == qpa.ACTIVE_SET
    np.testing.assert_allclose(x, f_ref, atol=TOL_EXACT)
    assert 1 <= right.sum() <= 12
    assert qpa.certify(Q, c, A, b, *kkt_numpy(Q, c, A, b, right), 1e-12)
    code, x, lam, _ = solve(Q, c, A, b, right)
    assert code == qpa.GUESS  # accepted
    np.testing.assert_allclose(x, f_ref, atol=TOL_EXACT)
    slack = b - A @ f_ref
    missing = right.copy()
    missing[np.flatnonzero(right)[0]] = False
    extra = right.copy()
    extra[np.flatnonzero(np.isfinite(slack) & (slack > 1.0))[0]] = True  # clearly inactive
    for wrong in (missing, extra, np.zeros(24, dtype=bool)):
        assert not qpa.certify(Q, c, A, b, *kkt_numpy(Q, c, A, b, wrong), 1e-12)
        code, x, lam, guess = solve(Q, c, A, b, wrong)
        assert code == qpa.ACTIVE_SET
        np.testing.assert_allclose(x, f_ref, atol=TOL_EXACT)
        np.testing.assert_array_equal(guess, right)


def test_certificate_rejects_perturbed_optimum():
    """The certificate rejects the optimum moved off its face (primal), with a flipped
    multiplier (dual), or with a stationarity error of 1e-9 relative.
    """
    u = np.array([0, 0, WEIGHT, 0, -0.4 * WEIGHT, 0])  # ZMP 0.4 m ahead: beyond both soles
    Q, c, A, b = double_support_qp(u)
    _, x, lam, _ = solve(Q, c, A, b)
    assert qpa.certify(Q, c, A, b, x, lam, 1e-12)
    i = int(np.argmax(lam))
    assert lam[i] > 1.0
    x_out = x + 1e-6 * A[i] / np.linalg.norm(A[i])  # 1 um / 1e-6 N beyond the binding row
    assert not qpa.certify(Q, c, A, b, x_out, lam, 1e-12)
    lam_neg = lam.copy()
    lam_neg[i] = -lam[i]
    assert not qpa.certify(Q, c, A, b, x, lam_neg, 1e-12)
    c_off = c + 1e-9 * np.abs(c).max() * np.eye(12)[0]
    assert not qpa.certify(Q, c_off, A, b, x, lam, 1e-12)


def test_certificate_rejects_multiplier_on_slack_row():
    """Complementarity: a positive multiplier on a row with slack fails the certificate even
    when stationarity is restored by moving c."""
    rng = np.random.default_rng(8)
    Q, c, A, b, x, lam, active = constructed_qp(rng, 6, 12, 2, 10.0)
    assert qpa.certify(Q, c, A, b, x, lam, 1e-12)
    j = np.flatnonzero(~active & np.isfinite(b))[0]  # slack >= 0.1
    lam_bad = lam.copy()
    lam_bad[j] = 1.0
    assert not qpa.certify(Q, c + A[j], A, b, x, lam_bad, 1e-12)
