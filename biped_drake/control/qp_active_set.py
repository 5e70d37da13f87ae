"""A certified exact active-set solver for small dense strictly convex QPs.

    min_x 1/2 x^T Q x - c^T x   s.t.   A x <= b        (Q positive definite)

`solve_qp` tries the caller's guess of the active set first (the previous solve's, which
holds on most ticks of a walk), then the dual active-set method of Goldfarb & Idnani (1983).
An answer is returned only with a certificate (`certify`: primal and dual feasibility,
stationarity and complementarity to CERTIFY_TOL relative), which for a convex QP makes it
the optimum; otherwise the caller is told to use a general solver (NEED_SOLVER).

Kept hand-written (not daqp) because measured faster on the walk's foot-wrench QPs at the
same accuracy: docs/decisions.md, "Posture QP".

Imports: numpy, math, biped_drake (`_jit`, `linalg`).
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel
from biped_drake.linalg import backward_t, cholesky, forward

__all__ = ["ACTIVE_SET", "CERTIFY_TOL", "GUESS", "NEED_SOLVER", "certify", "solve_qp"]

# Codes of `solve_qp`.
GUESS = 0  # the guessed active set certified the optimality conditions
ACTIVE_SET = 1  # the Goldfarb-Idnani method's answer certified them
NEED_SOLVER = 2  # not certified (e.g. Q not numerically positive definite): use a solver

CERTIFY_TOL = 1e-12  # relative tolerance of the optimality certificate (see `certify`)
_ADD_TOL = 1e-13  # violations below this (relative, y-space distance) are not worked on
_PIVOT_TOL = 1e-10  # smallest Cholesky pivot accepted, relative to its diagonal entry
_MAX_ITER = 60  # active-set steps (adds + drops); the walk's optima have <= 3 active rows


@kernel
def _qr_active(D, W, q, Q1, R) -> bool:  # pragma: no cover - compiled
    """Thin QR of the active normals B = [-D[W[0]], ..., -D[W[q-1]]] (n, q): B = Q1 R.

    Gram-Schmidt with one reorthogonalization pass (orthogonal to round-off for these q <= 12
    columns); returns False if a column is dependent on the previous ones (1e-10 relative).
    """
    n = D.shape[1]
    for k in range(q):
        nrm0 = 0.0
        for i in range(n):
            Q1[i, k] = -D[W[k], i]
            nrm0 += Q1[i, k] * Q1[i, k]
        for j in range(q):
            R[j, k] = 0.0
        for _ in range(2):
            for j in range(k):
                dot = 0.0
                for i in range(n):
                    dot += Q1[i, j] * Q1[i, k]
                R[j, k] += dot
                for i in range(n):
                    Q1[i, k] -= dot * Q1[i, j]
        nrm = 0.0
        for i in range(n):
            nrm += Q1[i, k] * Q1[i, k]
        nrm = math.sqrt(nrm)
        if not nrm > 1e-10 * math.sqrt(nrm0):
            return False
        R[k, k] = nrm
        for i in range(n):
            Q1[i, k] /= nrm
    return True


@kernel
def _kkt_on_active_set(L, D, chat, b, W, q, x, lam) -> bool:  # pragma: no cover - compiled
    """Solve the equality-constrained KKT system of the QP with rows W[:q] active.

    In y = L^T x (Q = L L^T) the QP is min 1/2 |y|^2 - chat^T y s.t. D y <= b with
    D = A L^-T, chat = L^-1 c. With the active normals B = -D_W^T = Q1 R:
    y = (I - Q1 Q1^T) chat + Q1 R^-T (-b_W), multipliers u = R^-1 (R^-T (-b_W) - Q1^T chat)
    (stationarity y - chat = B u). Writes x = L^-T y (n,) and lam (m,) (u on W, 0 elsewhere);
    returns False if the active rows are dependent or unbounded (b = inf).
    """
    n, m = D.shape[1], D.shape[0]
    Q1 = np.empty((n, max(q, 1)))
    R = np.empty((max(q, 1), max(q, 1)))
    for j in range(q):
        if not math.isfinite(b[W[j]]):
            return False
    if not _qr_active(D, W, q, Q1, R):
        return False
    g = np.empty(q)  # R^T g = -b_W
    a = np.empty(q)  # Q1^T chat
    for j in range(q):
        t = -b[W[j]]
        for k in range(j):
            t -= R[k, j] * g[k]
        g[j] = t / R[j, j]
        s = 0.0
        for i in range(n):
            s += Q1[i, j] * chat[i]
        a[j] = s
    y = chat.copy()
    for j in range(q):
        for i in range(n):
            y[i] += Q1[i, j] * (g[j] - a[j])
    backward_t(L, y, x)
    for i in range(m):
        lam[i] = 0.0
    for j in range(q - 1, -1, -1):  # R u = g - a
        t = g[j] - a[j]
        for k in range(j + 1, q):
            t -= R[j, k] * lam[W[k]]
        lam[W[j]] = t / R[j, j]
    return True


@kernel
def certify(Q, c, A, b, x, lam, tol) -> bool:  # pragma: no cover - compiled
    """Return True if (x, lam) satisfy the KKT conditions of min 1/2 x^T Q x - c^T x s.t.
    A x <= b to the relative tolerance tol:

    - primal feasibility: A_i x - b_i <= tol max(1, |x|_inf) max_i |A_i|_1 for every row;
    - stationarity: |Q x - c + A^T lam|_inf <= tol S, S the largest row sum of the absolute
      values of the three terms;
    - dual feasibility: lam >= -tol S;
    - complementarity: a row with lam_i > 0 has slack b_i - A_i x <= the primal tolerance.

    For a convex QP these conditions make x its optimum (to the tolerance).
    """
    n, m = Q.shape[0], A.shape[0]
    sx = 1.0
    for j in range(n):
        sx = max(sx, abs(x[j]))
    row = 0.0
    for i in range(m):
        r = 0.0
        for j in range(n):
            r += abs(A[i, j])
        row = max(row, r)
    tol_p = tol * sx * row
    for i in range(m):
        t = -b[i]
        for j in range(n):
            t += A[i, j] * x[j]
        if not t <= tol_p:  # also rejects NaN
            return False
        if lam[i] > 0.0 and -t > tol_p:
            return False
    res, scale = 0.0, 0.0
    for k in range(n):
        r = -c[k]
        s = abs(c[k])
        for j in range(n):
            r += Q[k, j] * x[j]
            s += abs(Q[k, j] * x[j])
        for i in range(m):
            r += A[i, k] * lam[i]
            s += abs(A[i, k] * lam[i])
        res = max(res, abs(r))
        scale = max(scale, s)
    if not res <= tol * scale:
        return False
    for i in range(m):
        if not lam[i] >= -tol * scale:
            return False
    return True


@kernel
def _step_directions(D, p, q, Q1, R, z, r) -> None:  # pragma: no cover - compiled
    """Write the primal step z = (I - Q1 Q1^T) n_p and r = R^-1 Q1^T n_p (minus the dual
    step of the active multipliers), n_p = -D[p], for the active set factored as Q1 R.
    """
    n = D.shape[1]
    for i in range(n):
        z[i] = -D[p, i]
    for j in range(q):
        s = 0.0
        for i in range(n):
            s -= Q1[i, j] * D[p, i]
        r[j] = s
        for i in range(n):
            z[i] -= s * Q1[i, j]
    for j in range(q - 1, -1, -1):
        t = r[j]
        for k in range(j + 1, q):
            t -= R[j, k] * r[k]
        r[j] = t / R[j, j]


@kernel
def _most_violated(D, dn, b, y, active, tol_add) -> int:  # pragma: no cover - compiled
    """Return the inactive row most violated at y (y-space distance beyond tol_add), or -1."""
    p = -1
    worst = -tol_add
    for i in range(D.shape[0]):
        if active[i] or not math.isfinite(b[i]) or not dn[i] > 0.0:
            continue
        s = (b[i] - np.dot(D[i], y)) / dn[i]
        if s < worst:
            worst, p = s, i
    return p


@kernel
def _goldfarb_idnani(D, dn, chat, b, W) -> int:  # pragma: no cover - compiled
    """Run the dual active-set method of Goldfarb & Idnani (1983) on min 1/2 |y|^2 - chat^T y
    s.t. D y <= b from the unconstrained minimum y = chat; write its active rows into W and
    return their number, or -1 (too many steps, dependent rows, infeasible QP).

    Add the most violated row, step along its normal projected off the active rows until it
    holds (full step) or an active multiplier reaches zero (partial step: drop that row).
    """
    n, m = D.shape[1], D.shape[0]
    y = chat.copy()
    u = np.zeros(n)  # multipliers of W[:q]
    active = np.zeros(m, np.bool_)
    Q1 = np.empty((n, n))
    R = np.empty((n, n))
    z = np.empty(n)
    r = np.empty(n)
    tol_add = _ADD_TOL * max(math.sqrt(np.dot(chat, chat)), 1e-300)
    q = 0
    steps = 0
    while True:
        p = _most_violated(D, dn, b, y, active, tol_add)
        if p < 0:
            return q
        u_p = 0.0
        while True:
            steps += 1
            if steps > _MAX_ITER or not _qr_active(D, W, q, Q1, R):
                return -1
            _step_directions(D, p, q, Q1, R, z, r)
            t1, drop = math.inf, -1  # partial step: the first multiplier to reach zero
            for j in range(q):
                if r[j] > 0.0 and u[j] / r[j] < t1:
                    t1, drop = u[j] / r[j], j
            zz = np.dot(z, z)
            t2 = math.inf  # full step: row p becomes active
            if zz > (1e-12 * dn[p]) ** 2:  # n_p is independent of the active normals
                t2 = (np.dot(D[p], y) - b[p]) / zz
            t = min(t1, t2)
            if t == math.inf:
                return -1  # infeasible QP
            if t2 < math.inf:
                for i in range(n):
                    y[i] += t * z[i]
            for j in range(q):
                u[j] -= t * r[j]
            u_p += t
            if t2 <= t1:  # full step: add p
                W[q], u[q] = p, u_p
                active[p] = True
                q += 1
                break
            active[W[drop]] = False  # partial (or dual-only) step: drop a row, keep p
            for j in range(drop, q - 1):
                W[j], u[j] = W[j + 1], u[j + 1]
            q -= 1


@kernel
def solve_qp(Q, c, A, b, guess, x, lam) -> int:  # pragma: no cover - compiled
    """Solve min 1/2 x^T Q x - c^T x s.t. A x <= b exactly; return GUESS or ACTIVE_SET if
    (x (n,), lam (m,)) certify the KKT conditions (`certify`, CERTIFY_TOL), else NEED_SOLVER.

    1. The guess: the rows marked in guess (m,) (e.g. the previous solve's active set)
       solved as equalities and certified.
    2. Otherwise Goldfarb-Idnani (`_goldfarb_idnani`) in y = L^T x (Q = L L^T), whose active
       set is solved again as in 1 (removing the steps' round-off) and certified; guess is
       set to it. Rows with b = inf are never active.
    """
    n, m = Q.shape[0], A.shape[0]
    L = np.zeros((n, n))
    if not cholesky(Q, L, _PIVOT_TOL, 0.0):
        return NEED_SOLVER
    D = np.empty((m, n))  # D_i = L^-1 A_i: row i of A L^-T
    dn = np.empty(m)  # |D_i|
    for i in range(m):
        forward(L, A[i], D[i])
        dn[i] = math.sqrt(np.dot(D[i], D[i]))
    chat = np.empty(n)
    forward(L, c, chat)

    W = np.empty(n, np.int64)
    q = 0
    fits = True
    for i in range(m):
        if guess[i]:
            if q == n:
                fits = False
                break
            W[q] = i
            q += 1
    if fits and _kkt_on_active_set(L, D, chat, b, W, q, x, lam):
        if certify(Q, c, A, b, x, lam, CERTIFY_TOL):
            return GUESS

    q = _goldfarb_idnani(D, dn, chat, b, W)
    if q < 0 or not _kkt_on_active_set(L, D, chat, b, W, q, x, lam):
        return NEED_SOLVER
    if not certify(Q, c, A, b, x, lam, CERTIFY_TOL):
        return NEED_SOLVER
    for i in range(m):
        guess[i] = False
    for j in range(q):
        guess[W[j]] = True
    return ACTIVE_SET
