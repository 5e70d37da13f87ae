"""Small dense linear algebra kernels, each written once (floor 2: numpy, math, `_jit`).

The contact solver, the posture QP's active set and the whole-body controller factor and
solve systems of 6 to 26 unknowns thousands of times a second. Called from compiled code
(numba), numba's own ``np.linalg`` (LAPACK through SciPy) and ``@`` cover the general
operations (inverse, eigen-decomposition, products); the kernels here are the ones that are
faster written out for these sizes, or that need a behaviour LAPACK does not offer:

- `cholesky`: L L^T = A into a preallocated L, with a relative pivot test (returns False
  on a non-positive-definite A instead of raising) or a pivot floor (the dynamic
  regularization of interior-point Newton matrices, singular to rounding at the optimum);
- `forward`, `backward_t`, `chol_solve`: triangular solves with L and L^T, in place;
- `lu_solve`: Gaussian elimination with partial pivoting, in place, False on a tiny pivot;
- `spd_inverse`: the inverse of a symmetric positive-definite matrix from its Cholesky
  factor, checked (N N^-1 = I to 1e-9), never raising; `psd_pinv`: the pseudo-inverse of a
  PSD matrix with a relative eigenvalue cut (np.linalg.eigh).

Kept hand-written because measured faster (`python benchmarks/linalg.py`, one run, N = 12
and 26): Cholesky + solve 0.54 / 2.8 us against 3.8 / 13.9 us for numba's
np.linalg.cholesky + solve (LAPACK's per-call overhead dominates at these sizes). The
inverse: np.linalg.inv is 2.3-3x faster but raises on matrices singular to rounding that
pass the Cholesky test (they occur on walk steps), so it is not used. Products: ``@``
(1.8-2.2x faster than loops at these sizes).
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel

__all__ = [
    "backward_t",
    "chol_solve",
    "cholesky",
    "forward",
    "lu_solve",
    "psd_pinv",
    "spd_inverse",
]


@kernel
def cholesky(A, L, pivot_rtol=0.0, floor=0.0) -> bool:  # pragma: no cover - compiled
    """Write the lower Cholesky factor of the symmetric A (n, n) into L; return success.

    pivot_rtol: a pivot s_j must exceed pivot_rtol * A[j, j] (0: s_j > 0), else return
    False (A not numerically positive definite; L partly written). floor > 0 instead
    replaces every pivot below floor * max(diag A) by that value (never fails). The upper
    triangle of L is zeroed.
    """
    n = A.shape[0]
    delta = 0.0
    if floor > 0.0:
        for j in range(n):
            delta = max(delta, A[j, j])
        delta = max(floor * delta, 1e-300)
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if floor > 0.0:
            p = math.sqrt(s if s > delta else delta)
        else:
            if not s > pivot_rtol * A[j, j]:
                return False
            p = math.sqrt(s)
        L[j, j] = p
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / p
        for i in range(j):
            L[i, j] = 0.0
    return True


@kernel
def forward(L, rhs, out) -> None:  # pragma: no cover - compiled
    """Solve L out = rhs for lower-triangular L (n, n); out may be rhs itself."""
    n = L.shape[0]
    for i in range(n):
        t = rhs[i]
        for k in range(i):
            t -= L[i, k] * out[k]
        out[i] = t / L[i, i]


@kernel
def backward_t(L, rhs, out) -> None:  # pragma: no cover - compiled
    """Solve L^T out = rhs for lower-triangular L (n, n); out may be rhs itself."""
    n = L.shape[0]
    for i in range(n - 1, -1, -1):
        t = rhs[i]
        for k in range(i + 1, n):
            t -= L[k, i] * out[k]
        out[i] = t / L[i, i]


@kernel
def chol_solve(L, rhs, out) -> None:  # pragma: no cover - compiled
    """Solve L L^T out = rhs (L lower triangular, from `cholesky`); out may be rhs."""
    forward(L, rhs, out)
    backward_t(L, out, out)


@kernel
def lu_solve(A, y, pivot_rtol) -> bool:  # pragma: no cover - compiled
    """Solve A z = y in place (y <- z, A <- its LU factors) with partial pivoting.

    Return False (A, y partly overwritten) if a pivot is below pivot_rtol * max|A| or is
    not finite.
    """
    n = A.shape[0]
    amax = 0.0
    for i in range(n):
        for j in range(n):
            a = abs(A[i, j])
            if a > amax:
                amax = a
    tiny = pivot_rtol * amax
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            a = abs(A[i, k])
            if a > big:
                big = a
                p = i
        if not (big > tiny and big < np.inf):
            return False
        if p != k:
            for j in range(n):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
            t = y[k]
            y[k] = y[p]
            y[p] = t
        piv = A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] / piv
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                y[i] -= f * y[k]
    for k in range(n - 1, -1, -1):
        s = y[k]
        for j in range(k + 1, n):
            s -= A[k, j] * y[j]
        y[k] = s / A[k, k]
    return True


@kernel
def spd_inverse(N):  # pragma: no cover - compiled
    """Return (N^-1, ok) of a symmetric N: ok if N is positive definite (`cholesky`) and
    N N^-1 = I to 1e-9 (numerically invertible); never raises (the inverse is solved from
    the Cholesky factor, column by column: LAPACK's inv raises on a matrix that passes the
    Cholesky test but is singular to rounding, e.g. two contact points on one link)."""
    n = N.shape[0]
    L = np.empty((n, n))
    Ni = np.zeros((n, n))
    if not cholesky(N, L, 0.0, 0.0):
        return Ni, False
    e = np.zeros(n)
    x = np.empty(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        chol_solve(L, e, x)
        Ni[:, j] = x
    E = N @ Ni
    for i in range(n):
        for j in range(n):
            if not abs(E[i, j] - (1.0 if i == j else 0.0)) < 1e-9:  # (False on NaN)
                return Ni, False
    return Ni, True


@kernel
def psd_pinv(N, rank_tol):  # pragma: no cover - compiled
    """Return (pseudo-inverse of the symmetric PSD N, its numerical rank); never raises on a
    singular N: the inverse (`spd_inverse`) if N is numerically invertible, else the
    eigenvalue decomposition (np.linalg.eigh) keeping the eigenvalues above rank_tol * the
    largest."""
    n = N.shape[0]
    Ni, ok = spd_inverse(N)
    if ok:
        return Ni, n
    lam, U = np.linalg.eigh(N)
    keep = lam > rank_tol * max(lam[n - 1], 1e-300)
    rank = int(keep.sum())
    if rank == 0:
        return np.zeros((n, n)), 0
    V = U[:, keep]
    return (V / lam[keep]) @ V.T, rank
