"""biped_drake.linalg: the small dense kernels against numpy's LAPACK (independent reference)."""

import numpy as np
import pytest

from biped_drake import linalg
from biped_drake.contact import point_twist_rows

SIZES = [1, 3, 6, 12, 26]  # the sizes the package solves: foot wrench QP (12), H (26)


def spd(rng, n, cond=1e3):
    """Return a seeded SPD matrix with condition number ~cond."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (Q * np.geomspace(1.0, cond, n)) @ Q.T


@pytest.mark.parametrize("n", SIZES)
def test_cholesky_and_solves_match_lapack(n):
    """L equals numpy's Cholesky factor; the solves give A x = b (to 1e-12 x cond relative)."""
    rng = np.random.default_rng(n)
    A = spd(rng, n)
    b = rng.normal(size=n)
    L = np.full((n, n), np.nan)  # the kernel must write every entry (upper triangle zeroed)
    assert linalg.cholesky(A, L, 0.0, 0.0)
    np.testing.assert_allclose(L, np.linalg.cholesky(A), rtol=0, atol=1e-12 * np.abs(L).max())
    x = np.empty(n)
    linalg.chol_solve(L, b, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-12 * 1e3)
    y = b.copy()
    linalg.forward(L, y, y)  # in place (out is rhs)
    np.testing.assert_allclose(L @ y, b, atol=1e-12)
    linalg.backward_t(L, y, y)
    np.testing.assert_allclose(y, x, rtol=0, atol=0)  # the same arithmetic as chol_solve


def test_cholesky_reports_indefinite_and_floors_pivots():
    """A non-PD matrix returns False; with a pivot floor the factor exists and L L^T = A + D,
    D >= 0 diagonal on the floored pivots only."""
    A = np.array([[1.0, 2.0], [2.0, 1.0]])  # eigenvalues 3, -1
    L = np.empty((2, 2))
    assert not linalg.cholesky(A, L, 0.0, 0.0)
    S = np.array([[4.0, 2.0], [2.0, 1.0]])  # PSD, singular: the second pivot is 0
    assert not linalg.cholesky(S, L, 1e-10, 0.0)  # relative pivot test
    assert linalg.cholesky(S, L, 0.0, 1e-6)
    D = L @ L.T - S
    np.testing.assert_allclose(D, np.diag([0.0, 4e-6]), atol=1e-15)


@pytest.mark.parametrize("n", SIZES)
def test_lu_solve_matches_lapack(n):
    """lu_solve (partial pivoting) solves a general seeded system like np.linalg.solve."""
    rng = np.random.default_rng(100 + n)
    A = rng.normal(size=(n, n)) + n * np.eye(n)
    b = rng.normal(size=n)
    y = b.copy()
    assert linalg.lu_solve(A.copy(), y, 1e-13)
    np.testing.assert_allclose(y, np.linalg.solve(A, b), rtol=1e-11)


def test_lu_solve_refuses_singular():
    """A singular (rank-deficient) or non-finite matrix returns False."""
    A = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert not linalg.lu_solve(A.copy(), np.ones(2), 1e-13)
    assert not linalg.lu_solve(np.array([[np.nan, 0.0], [0.0, 1.0]]), np.ones(2), 1e-13)


@pytest.mark.parametrize("n", [3, 12])
def test_inverse_and_pseudo_inverse(n):
    """spd_inverse of an SPD matrix is its inverse; of a singular PSD one it reports False;
    psd_pinv gives numpy's pinv (same eigenvalue cut) and the rank."""
    rng = np.random.default_rng(200 + n)
    A = spd(rng, n)
    Ni, ok = linalg.spd_inverse(A)
    assert ok
    np.testing.assert_allclose(Ni @ A, np.eye(n), atol=1e-10)
    B = rng.normal(size=(n, n - 1))
    P = B @ B.T  # PSD of rank n - 1
    _, ok = linalg.spd_inverse(P)
    assert not ok
    Pi, rank = linalg.psd_pinv(P, 1e-10)
    assert rank == n - 1
    np.testing.assert_allclose(Pi, np.linalg.pinv(P, rcond=1e-10, hermitian=True), atol=1e-9)
    Ai, rank = linalg.psd_pinv(A, 1e-10)
    assert rank == n
    np.testing.assert_allclose(Ai, np.linalg.inv(A), rtol=1e-9)


@pytest.mark.parametrize("n", [6, 8, 12])
def test_inverses_report_singular_matrices(n):
    """spd_inverse / psd_pinv match numpy's inv and pinv and report a singular N instead of
    raising, also the twist rows' N of two points of one link (singular, yet through the
    Cholesky test: LAPACK's inv raised there). Tolerances 1e-12 relative: rounding of two
    inversions of well-conditioned matrices (measured 1e-15)."""
    rng = np.random.default_rng(21 + n)
    B = rng.normal(size=(n // 2, n))
    N = B.T @ B  # PSD of rank n / 2: not invertible
    N_inv, rank = linalg.psd_pinv(N, 1e-10)
    assert rank == n // 2
    np.testing.assert_allclose(N_inv, np.linalg.pinv(N), rtol=0, atol=1e-12 * np.abs(N_inv).max())
    N_inv, rank = linalg.psd_pinv(N + np.eye(n), 1e-10)
    assert rank == n
    np.testing.assert_allclose(N_inv @ (N + np.eye(n)), np.eye(n), rtol=0, atol=1e-12)
    r = np.array([[0.1, 0.05, 0.0], [-0.1, -0.05, 0.0]])  # two points of one link
    E = point_twist_rows(r).reshape(-1, 6)
    _, ok = linalg.spd_inverse(E.T @ E)  # rank 5 of 6 (rotation about the line)
    assert not ok
    N_inv, rank = linalg.psd_pinv(E.T @ E, 1e-10)
    assert rank == 5
    ref = np.linalg.pinv(E.T @ E, rcond=1e-10)
    np.testing.assert_allclose(N_inv, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
