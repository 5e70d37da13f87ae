"""Exact shortcuts of the impulse problem (paper Eqs 69-84): stick/separate and the active set.

Each shortcut guesses the contact modes (stick: w = 0; slide along d: Δf = Δf_n (-μ d, 1)
on the cone boundary with w_n = μ d . w_t; separate: Δf = 0), solves the guess's linear
equations exactly and is accepted only when `certify` proves the KKT conditions (Eqs
79-84). `_stick_kernel` works on Q_1, q_1 of `problem._setup` (every point sticks or
separates); the active set works on the twist form (`_twist`): the impulses act on the
robot only through each rigid link's wrench, so with G (3m, 6 n_g) the points' rows
w_i = G_i V - target_i e_n (`problem.point_twist_rows`) of the links' twists V = [omega;
v_c], Q_1 = G Λ G^T with Λ the links' Delassus operator (6 n_g square: 12 for two feet
against nv = 26), and its guesses (`_guess_solve`) follow from the violated conditions
(`_certify`) and secant steps on the slip angles (`_secant`). `TwistActiveSet` runs it.
Imports: numpy, math, biped_drake._jit, biped_drake.linalg, biped_drake.contact.certify.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel
from biped_drake.contact.certify import (
    _SLIDE,
    _STICK,
    _certify,
    _in_cones,
    _stick_certified,
)
from biped_drake.linalg import chol_solve, cholesky, psd_pinv, spd_inverse

_PENALTY = 1e6  # penalty weight of unpinned guesses, relative to trace(Λ^-1) / trace(A^T A)
_REFINE = 3  # multiplier refinements of the penalty solution
_RANK_TOL = 1e-10  # relative eigenvalue threshold of the least-squares pseudo-inverse
_STICK_EPS = 1e-11  # regularization of the stick/separate solve, relative to max diag Q_1

__all__ = ["TwistActiveSet", "twist_active_set"]


# ---------------------------------------------------------------------- stick or separate
@kernel
def _weighted_solve(Q, q, e, tol):  # pragma: no cover - compiled
    """Return (f, ok): (Q + diag e) f = -q with two refinement steps, ok iff |Q f + q| <= tol."""
    n = q.shape[0]
    Qe = Q.copy()
    for i in range(n):
        Qe[i, i] += e[i]
    L = np.empty((n, n))
    f = np.zeros(n)
    if not cholesky(Qe, L, 0.0, 0.0):
        return f, False
    chol_solve(L, q, f)
    f = -f
    w = np.empty(n)
    for k in range(3):
        worst = 0.0  # w = Q f + q: a loop, measured 12 % faster than Q @ f for this kernel
        for i in range(n):
            s = q[i]
            for j in range(n):
                s += Q[i, j] * f[j]
            w[i] = s
            worst = max(worst, abs(s))
        if worst <= tol:
            return f, True
        if k < 2:
            chol_solve(L, w, w)
            f -= w
    return f, False


@kernel
def _dual_slack(w, o, d, mu_dual):  # pragma: no cover - compiled
    """Return w_n - μ ||w_t|| of the point whose rows start at w[o] (w_n if d = 1)."""
    slack = w[o + d - 1]
    if d == 3:
        slack -= mu_dual * math.sqrt(w[o] ** 2 + w[o + 1] ** 2)
    return slack


@kernel
def _subset(Q, q, pts, d):  # pragma: no cover - compiled
    """Return (cols, Q_S, q_S): the rows of the points pts and their block of Q_1, q_1."""
    k = pts.size
    n = d * k
    cols = np.empty(n, dtype=np.int64)
    for j in range(k):
        for a in range(d):
            cols[d * j + a] = d * pts[j] + a
    Q_S = np.empty((n, n))
    q_S = np.empty(n)
    for a in range(n):
        q_S[a] = q[cols[a]]
        for b in range(n):
            Q_S[a, b] = Q[cols[a], cols[b]]
    return cols, Q_S, q_S


@kernel
def _load_weighted_solve(Q_S, q_S, f_S, eps, tol, mu_cone):  # pragma: no cover - compiled
    """Return (f, ok): the sticking solve with D_i = 1 / f_n,i (shares follow the loads).

    ok: certified residual, every load positive and every impulse in its cone.
    """
    k = f_S.shape[0] // 3
    fn_max = 0.0
    for j in range(k):
        fn_max = max(fn_max, f_S[3 * j + 2])
    e = np.empty(3 * k)
    for j in range(k):
        e[3 * j] = e[3 * j + 1] = e[3 * j + 2] = eps * (fn_max / f_S[3 * j + 2])
    f, ok = _weighted_solve(Q_S, q_S, e, tol)
    if not ok:
        return f, False
    for j in range(k):
        if not f[3 * j + 2] > 0.0:
            return f, False
    return f, _in_cones(f, mu_cone)  # else friction saturated or loads spread badly


@kernel
def _stick_kernel(Q, q, d, tol, mu_cone, mu_dual):  # pragma: no cover - compiled
    """Return (f (d m,), ok): every point of a set S sticks, the others separate.

    First S = none (the zero impulse: w = q_1 in every dual cone), then S = all points:
    (Q_SS + eps D) f_S = -q_S with eps = `_STICK_EPS` max diag Q_1, D = I and two steps of
    iterative refinement (they converge to the D-weighted minimum-norm member of the
    family f* + null(Q_1) of sticking impulses); points with f_n <= 0 leave S (they
    separate) and S is solved again (at most 3 times); if a point of S leaves its cone,
    once more with D_i = 1 / f_n,i. ok: |w_S| <= tol, every f_i of S in its cone with
    f_n > 0 and every separating point's w in its dual cone (Eqs 79-84 point by point).
    """
    r = q.shape[0]
    m = r // d
    diag_max = 0.0
    for i in range(r):
        diag_max = max(diag_max, Q[i, i])
    eps = _STICK_EPS * diag_max
    f = np.zeros(r)
    separate = True
    for i in range(m):
        separate = separate and _dual_slack(q, d * i, d, mu_dual) >= -tol
    if separate:
        return f, True
    in_s = np.ones(m, dtype=np.bool_)
    for _ in range(4):
        pts = np.flatnonzero(in_s)
        k = pts.size
        cols, Q_S, q_S = _subset(Q, q, pts, d)
        f_S, ok = _weighted_solve(Q_S, q_S, np.full(d * k, eps), tol)
        if not ok:
            return f, False
        positive = True  # points with f_n <= 0 separate: solve again without them
        for j in range(k):
            if not f_S[d * j + d - 1] > 0.0:
                positive = False
                in_s[pts[j]] = False
        if not positive:
            if not in_s.any():
                return f, False
            continue
        if d == 3 and not _in_cones(f_S, mu_cone):
            f_S, ok = _load_weighted_solve(Q_S, q_S, f_S, eps, tol, mu_cone)
            if not ok:
                return f, False
        for a in range(d * k):
            f[cols[a]] = f_S[a]
        if k == m:
            return f, True
        w = q + np.ascontiguousarray(Q[:, cols]) @ f_S  # separating points: w in the dual cone
        for i in range(m):
            if not in_s[i] and not _dual_slack(w, d * i, d, mu_dual) >= -tol:
                return f, False
        return f, True
    return f, False


# ---------------------------------------------------------------------- twist form
@kernel
def _labels(groups):  # pragma: no cover - compiled
    """Return (labels (m,), n_g): the groups numbered 0 .. n_g - 1 in order of appearance."""
    m = groups.shape[0]
    labels = np.empty(m, dtype=np.int64)
    seen = np.empty(m, dtype=groups.dtype)
    n_g = 0
    for i in range(m):
        label = -1
        for g in range(n_g):
            if seen[g] == groups[i]:
                label = g
                break
        if label < 0:
            seen[n_g] = groups[i]
            label = n_g
            n_g += 1
        labels[i] = label
    return labels, n_g


@kernel
def _twist_rows(labels, p_W, R, up, G):  # pragma: no cover - compiled
    """Fill G (3m, 6 n_g): `point_twist_rows` of each point about its group's mean point."""
    m = labels.shape[0]
    n_g = G.shape[1] // 6
    G[:] = 0.0
    c = np.zeros((n_g, 3))  # each group's reference point: the mean of its points
    counts = np.zeros(n_g)
    for i in range(m):
        c[labels[i]] += p_W[i]
        counts[labels[i]] += 1.0
    for g in range(n_g):
        c[g] /= max(counts[g], 1.0)
    E = np.zeros((3, 6))
    E[0, 3] = E[1, 4] = E[2, 5] = 1.0
    for i in range(m):  # v_p = v_c + omega x r = [-[r x] | I] V (Eq 65)
        g = labels[i]
        rx, ry, rz = p_W[i, 0] - c[g, 0], p_W[i, 1] - c[g, 1], p_W[i, 2] - c[g, 2]
        E[0, 1], E[0, 2] = rz, -ry
        E[1, 0], E[1, 2] = -rz, rx
        E[2, 0], E[2, 1] = ry, -rx
        o = 6 * g
        for a in range(3):
            for j in range(6):
                if up:
                    G[3 * i + a, o + j] = E[a, j]
                else:
                    G[3 * i + a, o + j] = (
                        R[i, 0, a] * E[0, j] + R[i, 1, a] * E[1, j] + R[i, 2, a] * E[2, j]
                    )


@kernel
def _group_inverse(G, labels, D):  # pragma: no cover - compiled
    """Return ((G^T diag(D) G)^-1, ok): block diagonal (one 6x6 block per group).

    ok False if a block is not numerically invertible (the points do not pin the group).
    """
    m = labels.shape[0]
    nw = G.shape[1]
    N_inv = np.zeros((nw, nw))
    for o in range(0, nw, 6):
        N = np.zeros((6, 6))
        for i in range(m):
            if 6 * labels[i] == o:
                for a in range(3):
                    for j in range(6):
                        for k in range(6):
                            N[j, k] += G[3 * i + a, o + j] * D[3 * i + a] * G[3 * i + a, o + k]
        Ni, ok = spd_inverse(N)
        if not ok:
            return N_inv, False
        N_inv[o : o + 6, o : o + 6] = Ni
    return N_inv, True


@kernel
def _twist_velocities(G, Lam, q, y):  # pragma: no cover - compiled
    """Return w = q + G Λ G^T y (m,3): the points' velocities of impulses y (twist form)."""
    return (q + G @ (Lam @ (G.T @ y))).reshape(q.shape[0] // 3, 3)


@kernel
def _load_shares(f):  # pragma: no cover - compiled
    """Return D (3m,): the all-stick guess's reweighting by its loads f (m,3).

    Tangential shares proportional to the normal loads, D_i = (load_i, load_i, 1) (rule 1),
    and if a load is negative, D_i = 0 where f_n <= 0 (rule 2: those points carry nothing).
    """
    m = f.shape[0]
    fn_abs = 0.0
    fn_min = np.inf
    for i in range(m):
        fn_abs = max(fn_abs, abs(f[i, 2]))
        fn_min = min(fn_min, f[i, 2])
    D = np.ones(3 * m)
    for i in range(m):
        load = max(f[i, 2], 0.0) / max(fn_abs, 1e-300)
        D[3 * i] = D[3 * i + 1] = load
        if fn_min < 0.0 and f[i, 2] <= 0.0:
            D[3 * i] = D[3 * i + 1] = D[3 * i + 2] = 0.0
    return D


@kernel
def _twist(
    Q, q, target, labels, p_W, R, up, tol, mu_cone, mu_dual, w_factor, G, Lam, V_free, f, w
):  # pragma: no cover - compiled
    """Return the status of the twist form's all-stick guess; fill G, Λ, V_free, f, w.

    When the points pin every group (N = G^T G invertible: 3 or more non-collinear points
    per link), P = N^-1 G^T gives Λ = P Q_1 P^T and V_free = P (q_1 + target e_n) from
    Q_1, q_1 alone (no new factorization of H). All stick: the least-squares V of G V =
    target e_n, W = Λ^-1 (V - V_free) and the least-norm distribution f = G N^-1 W of that
    wrench (no null-space pollution, unlike `_stick_kernel`'s regularized solve); if not
    certified, the same W redistributed by the loads (`_load_shares`). Status 0: N not
    invertible or Λ not positive definite; 1: certified (`_stick_certified`); 2: not.
    """
    m = labels.shape[0]
    nw = G.shape[1]
    _twist_rows(labels, p_W, R, up, G)
    N_inv, ok = _group_inverse(G, labels, np.ones(3 * m))
    if not ok:
        return 0
    P = N_inv @ G.T  # (nw, 3m)
    PQP = P @ Q @ P.T  # Λ = P Q_1 P^T (Q_1 = G Λ G^T)
    for a in range(nw):
        for b in range(nw):
            Lam[a, b] = 0.5 * (PQP[a, b] + PQP[b, a])
    c_stick = np.zeros(3 * m)
    for i in range(m):
        c_stick[3 * i + 2] = target[i]
    V_free[:] = P @ (q + c_stick)
    L = np.empty((nw, nw))
    if not cholesky(Lam, L, 0.0, 0.0):
        return 0
    W = N_inv @ (G.T @ c_stick) - V_free
    chol_solve(L, W, W)
    y = G @ (N_inv @ W)
    f[:] = y.reshape(m, 3)
    w[:] = _twist_velocities(G, Lam, q, y)
    if _stick_certified(f, w, tol, mu_cone, mu_dual, w_factor):
        return 1
    D = _load_shares(f)
    Nw_inv, ok = _group_inverse(G, labels, D)
    if not ok:  # the remaining points cannot carry the wrench: keep the first guess
        return 2
    y = D * (G @ (Nw_inv @ W))
    f[:] = y.reshape(m, 3)
    w[:] = _twist_velocities(G, Lam, q, y)
    if _stick_certified(f, w, tol, mu_cone, mu_dual, w_factor):
        return 1
    return 2


# ---------------------------------------------------------------------- further guesses
@kernel
def _guess_solve(G, Lam, V_free, target, mode, d, mu):  # pragma: no cover - compiled
    """Return the impulses f (m,3) of a mode guess.

    f_i = T_i^T y_i and the guess's equations T_i (G_i V - target_i e_n) = 0: stick T = I,
    slide T = [(-μ d, 1); 0; 0], separate T = 0. V: their least-squares solution if they
    fix it, else the free directions follow the dynamics (penalty `_PENALTY` with
    `_REFINE` multiplier refinements); W = Λ^-1 (V - V_free), y its least-norm distribution.
    """
    m = mode.shape[0]
    nw = G.shape[1]
    T = np.zeros((m, 3, 3))
    for i in range(m):
        if mode[i] == _STICK:
            T[i, 0, 0] = T[i, 1, 1] = T[i, 2, 2] = 1.0
        elif mode[i] == _SLIDE:
            T[i, 0, 0] = -mu * d[i, 0]
            T[i, 0, 1] = -mu * d[i, 1]
            T[i, 0, 2] = 1.0
    A = np.zeros((3 * m, nw))
    c = np.zeros(3 * m)
    for i in range(m):
        A[3 * i : 3 * i + 3] = T[i] @ G[3 * i : 3 * i + 3]
        for a in range(3):
            c[3 * i + a] = T[i, a, 2] * target[i]
    N = A.T @ A
    N_inv, rank = psd_pinv(N, _RANK_TOL)
    Atc = A.T @ c
    L = np.empty((nw, nw))
    if rank == nw:  # the equations fix V: their least-squares solution
        if not cholesky(Lam, L, 0.0, 0.0):  # (Λ is positive definite after `_twist`)
            return np.full((m, 3), np.nan)
        W = N_inv @ Atc - V_free
        chol_solve(L, W, W)
    else:  # free directions follow the dynamics: penalty + multiplier refinement
        Li, _ = spd_inverse(Lam)
        trace_N = np.trace(N)
        if trace_N == 0.0:
            return np.zeros((m, 3))
        rho = _PENALTY * np.trace(Li) / trace_N
        if not cholesky(Li + rho * N, L, 0.0, 0.0):  # no guess (the certificate rejects NaN)
            return np.full((m, 3), np.nan)
        b0 = Li @ V_free + rho * Atc
        V = np.empty(nw)
        chol_solve(L, b0, V)
        lam = np.zeros(3 * m)
        for _ in range(_REFINE):
            lam += rho * (c - A @ V)
            chol_solve(L, b0 + A.T @ lam, V)
        W = Li @ (V - V_free)
    y = A @ (N_inv @ W)  # least-norm distribution of the wrench over the equations
    f = np.zeros((m, 3))
    for i in range(m):
        f[i] = T[i].T @ y[3 * i : 3 * i + 3]
    return f


@kernel
def _wrap(x):  # pragma: no cover - compiled
    """Return x wrapped to (-pi, pi] (the angle of exp(i x))."""
    return math.atan2(math.sin(x), math.cos(x))


@kernel
def _secant(
    mode, d, w, new_mode, new_d, has_prev, mode0, theta0, slip0
):  # pragma: no cover - compiled
    """Speed up slide directions d -> w_t / |w_t| by a secant step on each angle.

    A point sliding in this guess and the last (and in the next) gets the angle where the
    slip angle minus the slide angle, linear through its two values, vanishes (the fixed
    point alone converges linearly, often oscillating). Updates new_d; returns this
    guess's (slide angles, slip angles) for the next call.
    """
    m = mode.shape[0]
    theta = np.empty(m)
    slip = np.empty(m)
    for i in range(m):
        theta[i] = math.atan2(d[i, 1], d[i, 0])
        slip[i] = math.atan2(w[i, 1], w[i, 0])
    if has_prev:
        for i in range(m):
            if not (mode[i] == _SLIDE and mode0[i] == _SLIDE and new_mode[i] == _SLIDE):
                continue
            g0 = _wrap(slip0[i] - theta0[i])
            g1 = _wrap(slip[i] - theta[i])
            dg = g1 - g0
            dt = _wrap(theta[i] - theta0[i])
            if abs(dg) > 1e-12 and abs(g1) < 0.5 * np.pi:
                step = -g1 * dt / dg
                if abs(step) < 0.5 * np.pi:
                    t_new = theta[i] + step
                    new_d[i, 0] = math.cos(t_new)
                    new_d[i, 1] = math.sin(t_new)
    return theta, slip


@kernel
def _seen_before(seen, n_seen, mode):  # pragma: no cover - compiled
    """Return True if mode equals one of the first n_seen rows of seen."""
    for s in range(n_seen):
        if (seen[s] == mode).all():
            return True
    return False


@kernel
def _active_set(
    G, Lam, V_free, target, q, tol, labels, n_g, f, w, mu, mu_cone, mu_dual, guesses
):  # pragma: no cover - compiled
    """Return (f (m,3), guesses solved, ok): the active set's further guesses.

    Starts from the all-stick guess f, w (m,3) of `_twist` (not certified): each guess's
    modes follow from the conditions its predecessor violates (`_certify`), its slide
    directions from the slips (`_secant`); ok False after ``guesses`` guesses or a cycle.
    """
    m = labels.shape[0]
    mode = np.full(m, _STICK)
    d = np.zeros((m, 2))  # slide directions (unit, local tangent axes)
    ok, mode, d = _certify(f, w, mode, d, labels, n_g, tol, mu, mu_cone, mu_dual)
    if ok:  # the lean test of `_twist` is sufficient for all-stick
        return f, 1, True
    seen = np.empty((guesses + 1, m), dtype=np.int64)
    seen[0] = mode
    n_seen = 1
    mode0 = mode.copy()
    theta0 = np.zeros(m)
    slip0 = np.zeros(m)
    has_prev = False
    for k in range(2, guesses + 1):
        f = _guess_solve(G, Lam, V_free, target, mode, d, mu)
        w = _twist_velocities(G, Lam, q, f.ravel())
        ok, new_mode, new_d = _certify(f, w, mode, d, labels, n_g, tol, mu, mu_cone, mu_dual)
        if ok:
            return f, k, True
        theta0, slip0 = _secant(mode, d, w, new_mode, new_d, has_prev, mode0, theta0, slip0)
        mode0 = mode.copy()
        has_prev = True
        if not (new_mode == mode).all() and _seen_before(seen, n_seen, new_mode):
            return f, k, False  # a cycle of guesses: the interior point decides
        seen[n_seen] = new_mode
        n_seen += 1
        mode, d = new_mode, new_d
    return f, guesses, False


@kernel
def _link_slides(f, labels, n_g, mu_cone):  # pragma: no cover - compiled
    """Return True if the all-stick f (m,3) leaves a cone and a link slides as a whole.

    The first rule of `_certify`: a link whose points need more friction in total than
    their total load allows (|sum f_t| > μ sum f_n) slides; the further guesses start there.
    """
    m = f.shape[0]
    leaves = False
    for i in range(m):
        if f[i, 2] < 0.0 or math.hypot(f[i, 0], f[i, 1]) > mu_cone * f[i, 2]:
            leaves = True
            break
    if not leaves:
        return False
    F = np.zeros((n_g, 3))
    for i in range(m):
        for a in range(3):
            F[labels[i], a] += f[i, a]
    for g in range(n_g):
        if math.hypot(F[g, 0], F[g, 1]) > mu_cone * F[g, 2]:
            return True
    return False


@kernel
def twist_active_set(
    Q, q, target, groups, p_W, R_WC, up, tol, mu, mu_cone, mu_dual, w_factor, max_guesses, out
):  # pragma: no cover - compiled
    """Return (certified, guesses): the active set on the twist form, in one call.

    Q, q, target, R_WC, up, tol: the problem of `problem._setup` (d = 3); groups (m,) the
    rigid group of each point and p_W (m,3) [m] its position; max_guesses: the most guesses
    solved (1: the all-stick guess only). certified: out (3m,) holds the impulses. The
    further guesses run only when the all-stick impulses leave a cone and some link slides
    as a whole (`_link_slides`), where they pay off (docs/decisions.md "Contact solver").
    (False, 0): the points do not pin every group (the caller's next method decides).
    """
    labels, n_g = _labels(groups)
    m = labels.shape[0]
    nw = 6 * n_g
    G = np.zeros((3 * m, nw))
    Lam = np.zeros((nw, nw))
    V_free = np.zeros(nw)
    f = np.zeros((m, 3))
    w = np.zeros((m, 3))
    status = _twist(
        Q, q, target, labels, p_W, R_WC, up, tol, mu_cone, mu_dual, w_factor, G, Lam, V_free,
        f, w,
    )  # fmt: skip
    if status == 0:
        return False, 0
    if status == 1:
        out[:] = f.ravel()
        return True, 1
    if max_guesses == 1 or not _link_slides(f, labels, n_g, mu_cone):
        return False, 1
    f, k, ok = _active_set(
        G, Lam, V_free, target, q, tol, labels, n_g, f, w, mu, mu_cone, mu_dual, max_guesses
    )
    if ok:
        out[:] = f.ravel()
    return ok, k


# ---------------------------------------------------------------------- driver
class TwistActiveSet:
    """The active set on the twist form for one friction μ (`twist_active_set`).

    mu_cone, mu_dual, w_factor: the certificate's margins (`certify._margins`).
    """

    def __init__(self, mu: float, mu_cone: float, mu_dual: float, w_factor: float):
        self.mu = mu
        self._cone = (mu_cone, mu_dual, w_factor)

    def solve(self, Q, q, target, groups, p_W, R_WC, up, tol, max_guesses: int):
        """Return (f (3m,), guesses) certified by the active set, or (None, guesses).

        The arguments are those of `twist_active_set`; (None, 0): the points do not pin
        every group (the caller's next method decides).
        """
        mu_cone, mu_dual, w_factor = self._cone
        f = np.empty(3 * groups.shape[0])
        ok, k = twist_active_set(
            Q, q, target, groups, p_W, R_WC, up, tol, self.mu, mu_cone, mu_dual, w_factor,
            max_guesses, f,
        )  # fmt: skip
        return (f if ok else None), k
