"""Compiled primal-dual interior point for the impulse problem (paper Eqs 69-71, exact cone).

`_interior_point` solves min 1/2 f^T Q_1 f + q_1^T f over the second-order cones ||f_t|| <=
μ f_n (Eqs 69, 82) with Nesterov-Todd scaling and Mehrotra's predictor-corrector, as
CVXOPT's coneqp, on the problem Clarabel solves (`solver`), scaled the same way; its Newton
matrices are factored with a pivot floor (near the optimum they are singular to rounding).
Its result is not trusted: iterates are accepted only when `certify._stick_certified`
proves the KKT conditions (Eqs 79-84) for w = Q_1 f + q_1 recomputed from f; otherwise the
caller's next method (Clarabel) decides. Imports: numpy, math, biped_drake._jit,
biped_drake.linalg, biped_drake.contact.certify.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel
from biped_drake.contact.certify import _stick_certified
from biped_drake.linalg import chol_solve, cholesky

_IPM_ITERATIONS = 50  # default most iterations of a solve (`ImpulseSolver` max_interior_point)
_IPM_EXTRA = 2  # its iterations after the first certified iterate (accuracy)
_IPM_FLOOR = 1e-13  # its Cholesky pivot floor, relative to the Newton matrix's largest diagonal
_IPM_FIRST_TEST = 3  # the first iterate tested by the certificate (earlier ones never pass)


@kernel
def _soc_step(u, du):  # pragma: no cover - compiled
    """Return the largest step a > 0 with u + a du in the second-order cone (inf: none)."""
    n1 = math.sqrt(u[1] * u[1] + u[2] * u[2])
    c0 = (u[0] - n1) * (u[0] + n1)
    a = du[0] * du[0] - du[1] * du[1] - du[2] * du[2]
    b = 2.0 * (u[0] * du[0] - u[1] * du[1] - u[2] * du[2])
    best = np.inf
    if a == 0.0:
        if b < 0.0:
            best = -c0 / b
    else:
        disc = b * b - 4.0 * a * c0
        if disc >= 0.0:
            s = math.sqrt(disc)
            h = -0.5 * (b + (s if b >= 0.0 else -s))
            if h != 0.0:
                for root in (h / a, c0 / h):
                    if root > 0.0 and root < best:
                        best = root
    if du[0] < 0.0 and -u[0] / du[0] < best:
        best = -u[0] / du[0]
    return best


@kernel
def _max_step(x, dx, z, dz):  # pragma: no cover - compiled
    """Return the largest step keeping x + a dx and z + a dz in every cone (inf: none)."""
    alpha = np.inf
    for o in range(0, x.shape[0], 3):
        alpha = min(alpha, _soc_step(x[o : o + 3], dx[o : o + 3]))
        alpha = min(alpha, _soc_step(z[o : o + 3], dz[o : o + 3]))
    return alpha


@kernel
def _start(P, c):  # pragma: no cover - compiled
    """Return (x, z): CVXOPT's start, (P + I) x = -c and z = -x, each shifted into the cones."""
    n = c.shape[0]
    K = P.copy()
    for a in range(n):
        K[a, a] += 1.0
    L = np.empty((n, n))
    cholesky(K, L, 0.0, _IPM_FLOOR)
    x = np.empty(n)
    chol_solve(L, c, x)
    x = -x
    z = -x
    for v in (x, z):
        t = -np.inf
        for o in range(0, n, 3):
            t = max(t, math.sqrt(v[o + 1] ** 2 + v[o + 2] ** 2) - v[o])
        if t >= -1e-8:
            for o in range(0, n, 3):
                v[o] += 1.0 + t
    return x, z


@kernel
def _nt_scaling(x, z, W, Wi, Wi2, lam):  # pragma: no cover - compiled
    """Fill the Nesterov-Todd scaling of each cone, W z = W^-1 x = lam (CVXOPT's formulas).

    W, Wi, Wi2 (m,3,3): W, W^-1 and W^-2 per cone; return False if an iterate left the
    interior of its cone (a numerical breakdown).
    """
    for i in range(W.shape[0]):
        o = 3 * i
        nx = math.sqrt(x[o + 1] ** 2 + x[o + 2] ** 2)
        nz = math.sqrt(z[o + 1] ** 2 + z[o + 2] ** 2)
        ax = (x[o] - nx) * (x[o] + nx)
        az = (z[o] - nz) * (z[o] + nz)
        if not (ax > 0.0 and az > 0.0 and x[o] > 0.0 and z[o] > 0.0):
            return False
        ax = math.sqrt(ax)
        az = math.sqrt(az)
        xb0, xb1, xb2 = x[o] / ax, x[o + 1] / ax, x[o + 2] / ax
        zb0, zb1, zb2 = z[o] / az, z[o + 1] / az, z[o + 2] / az
        g = math.sqrt(0.5 * (1.0 + xb0 * zb0 + xb1 * zb1 + xb2 * zb2))
        w0 = (xb0 + zb0) / (2.0 * g)  # the scaling point: (x̄ + J z̄) / (2 γ)
        w1 = (xb1 - zb1) / (2.0 * g)
        w2 = (xb2 - zb2) / (2.0 * g)
        beta = math.sqrt(ax / az)
        t = math.sqrt(2.0 * (w0 + 1.0))
        vv = ((w0 + 1.0) / t, w1 / t, w2 / t)  # W = beta (2 v v^T - J)
        for a in range(3):
            for b in range(3):
                jab = 0.0 if a != b else (1.0 if a == 0 else -1.0)
                sa = 1.0 if a == 0 else -1.0
                sb = 1.0 if b == 0 else -1.0
                W[i, a, b] = beta * (2.0 * vv[a] * vv[b] - jab)
                Wi[i, a, b] = (2.0 * sa * vv[a] * sb * vv[b] - jab) / beta  # J W J / b^2
        for a in range(3):
            lam[o + a] = W[i, a, 0] * z[o] + W[i, a, 1] * z[o + 1] + W[i, a, 2] * z[o + 2]
            for b in range(3):
                Wi2[i, a, b] = (
                    Wi[i, a, 0] * Wi[i, 0, b]
                    + Wi[i, a, 1] * Wi[i, 1, b]
                    + Wi[i, a, 2] * Wi[i, 2, b]
                )
    return True


# Written out: a BLAS call (``@``) per 3x3 cone block costs more than the block's product
# (the interior point took 1.7x as long with them).
@kernel
def _cone_products(A, x):  # pragma: no cover - compiled
    """Return y with y_i = A_i x_i for every cone i (A (m,3,3), x (3m,))."""
    y = np.empty(x.shape[0])
    for i in range(A.shape[0]):
        o = 3 * i
        for a in range(3):
            y[o + a] = A[i, a, 0] * x[o] + A[i, a, 1] * x[o + 1] + A[i, a, 2] * x[o + 2]
    return y


@kernel
def _corrector(lam, W, Wi, dxa, dza, sigma_mu):  # pragma: no cover - compiled
    """Return u = lam \\ rc (Jordan division) of Mehrotra's corrected complementarity target.

    rc = -lam o lam - (W^-1 dx_a) o (W dz_a) + sigma mu e per cone (dx_a, dz_a: the affine
    direction; e = (1, 0, 0)).
    """
    n = lam.shape[0]
    u = np.empty(n)
    ds = _cone_products(Wi, dxa)
    dt = _cone_products(W, dza)
    for o in range(0, n, 3):
        l0, l1, l2 = lam[o], lam[o + 1], lam[o + 2]
        s0, s1, s2 = ds[o], ds[o + 1], ds[o + 2]
        t0, t1, t2 = dt[o], dt[o + 1], dt[o + 2]
        r0 = -(l0 * l0 + l1 * l1 + l2 * l2) - (s0 * t0 + s1 * t1 + s2 * t2)
        r0 += sigma_mu
        r1 = -2.0 * l0 * l1 - (s0 * t1 + t0 * s1)
        r2 = -2.0 * l0 * l2 - (s0 * t2 + t0 * s2)
        det = (l0 - math.sqrt(l1 * l1 + l2 * l2)) * (l0 + math.sqrt(l1 * l1 + l2 * l2))
        y0 = (l0 * r0 - l1 * r1 - l2 * r2) / det
        u[o], u[o + 1], u[o + 2] = y0, (r1 - y0 * l1) / l0, (r2 - y0 * l2) / l0
    return u


@kernel
def _newton_step(K, L, Wi, Wi2, u, r):  # pragma: no cover - compiled
    """Return (dx, dz) of the Newton system with the complementarity right side u.

    K = P + W^-2 (dz = W^-1 u - W^-2 dx eliminated), L its floored Cholesky factor, r the
    dual residual; one step of iterative refinement against the unfloored K.
    """
    n = u.shape[0]
    Wiu = _cone_products(Wi, u)
    rhs = Wiu - r
    dx = np.empty(n)
    chol_solve(L, rhs, dx)
    res = rhs - K @ dx
    chol_solve(L, res, res)
    dx += res
    return dx, Wiu - _cone_products(Wi2, dx)


@kernel
def _interior_point(
    Q, q, mu, tol, mu_cone, mu_dual, w_factor, max_iter, extra
):  # pragma: no cover - compiled
    """Return (f (3m,), iterations, ok): a certified solution of Eqs 69-71, or ok False.

    Scaled problem min 1/2 x^T P x + c^T x over the standard second-order cones, x_i =
    (μ f_n, f_t1, f_t2): P = M^T Q_1 M / max diag Q_1, c = M^T q_1 / max |q_1|; the dual
    z = P x + c is the points' velocity w in the dual cone. From iterate `_IPM_FIRST_TEST`
    on, each iterate's impulses are tested by `_stick_certified` (tolerance tol); the solve
    stops ``extra`` iterations after the first certified one (each further iterate is more
    accurate) and returns the last certified one, or ok False after max_iter iterations or
    a numerical breakdown.
    """
    n = q.shape[0]
    m = n // 3
    f = np.zeros(n)
    sQ = np.diag(Q).max()
    sq = np.abs(q).max()
    if sQ == 0.0 or sq == 0.0:  # no load at all: zero impulse is optimal
        return f, 0, True
    perm = np.empty(n, dtype=np.int64)  # x index -> f index
    sc = np.empty(n)  # f = sc * x (in f's index)
    for i in range(m):
        perm[3 * i], perm[3 * i + 1], perm[3 * i + 2] = 3 * i + 2, 3 * i, 3 * i + 1
        sc[3 * i], sc[3 * i + 1], sc[3 * i + 2] = 1.0 / mu, 1.0, 1.0
    P = np.empty((n, n))
    c = np.empty(n)
    for a in range(n):
        c[a] = q[perm[a]] * sc[a] / sq
        for b in range(n):
            P[a, b] = Q[perm[a], perm[b]] * (sc[a] * sc[b] / sQ)
    x, z = _start(P, c)
    W, Wi, Wi2 = np.empty((m, 3, 3)), np.empty((m, 3, 3)), np.empty((m, 3, 3))
    lam = np.empty(n)
    fx = np.empty(n)
    L = np.empty((n, n))
    found = -1
    last = max_iter
    for it in range(max_iter):
        r = P @ x + (c - z)  # dual residual P x + c - z
        gap = x @ z
        if not math.isfinite(gap):
            break
        if it >= _IPM_FIRST_TEST:
            for a in range(n):
                fx[perm[a]] = x[a] * sc[a] * (sq / sQ)
            w = Q @ fx + q
            if _stick_certified(fx.reshape(m, 3), w.reshape(m, 3), tol, mu_cone, mu_dual, w_factor):
                f[:] = fx
                last = it
                if found < 0:
                    found = it
                if it >= found + extra:
                    return f, it, True
        if not _nt_scaling(x, z, W, Wi, Wi2, lam):
            break
        K = P.copy()  # Newton matrix P + W^-2
        for i in range(m):
            K[3 * i : 3 * i + 3, 3 * i : 3 * i + 3] += Wi2[i]
        cholesky(K, L, 0.0, _IPM_FLOOR)
        dxa, dza = _newton_step(K, L, Wi, Wi2, -lam, r)  # affine: rc = -lam o lam, u = -lam
        aa = min(1.0, _max_step(x, dxa, z, dza))
        sigma = min(1.0, max(0.0, ((x + aa * dxa) @ (z + aa * dza)) / gap)) ** 3
        u = _corrector(lam, W, Wi, dxa, dza, sigma * (gap / m))
        dx, dz = _newton_step(K, L, Wi, Wi2, u, r)
        alpha = min(1.0, 0.99 * _max_step(x, dx, z, dz))
        x += alpha * dx
        z += alpha * dz
    return f, last, found >= 0
