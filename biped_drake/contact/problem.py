"""The impulse problem of one time step (paper Eqs 65-84): geometry, assembly, KKT residuals.

Over one step h the velocity jumps by H (v_+ - v_-) = Δf_b + K Δf (Eq 66), with Δf_b =
h (u - b) and K = [J_1^T ... J_m^T] (Eq 65) the transposed world Jacobians of the m active
points; the impulses minimize 1/2 Δf^T Q_1 Δf + q_1^T Δf with Q_1 = K^T H^-1 K (Eq 70) and
q_1 = K^T (v_- + H^-1 Δf_b) minus the normal target (Eq 71) over the exact Coulomb cones
||Δf_t|| <= μ Δf_n (Eqs 69, 82) in each point's local frame C = (t1, t2, n); at the optimum
w = Q_1 Δf + q_1, the points' post-impulse velocities with the normal rows shifted by the
target, lies in the dual cone and is complementary to Δf (Eqs 79-84). This module holds the
geometry (`contact_frames`, `contact_geometry`, `point_twist_rows`), the normal target
(`normal_target`, `penetration_bias`), the compiled assembly of Q_1, q_1 and v_+ (`_setup`,
`_finish`), `ImpulseResult`, the independent residuals `kkt_residuals` and the input checks.
Imports: numpy, biped_drake._jit, biped_drake.linalg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped_drake._jit import kernel
from biped_drake.linalg import backward_t, chol_solve

__all__ = [
    "ImpulseResult",
    "contact_frames",
    "contact_geometry",
    "kkt_residuals",
    "normal_target",
    "penetration_bias",
    "point_twist_rows",
]


@dataclass(frozen=True)
class ImpulseResult:
    """The solution of one impulse problem (Eqs 68-71)."""

    impulse_W: np.ndarray  # (m,3) [N s] contact impulses Δf in W
    impulse_C: np.ndarray  # (m,3) [N s] the same in the local frames (t1, t2, n)
    v_plus: np.ndarray  # (nv,) post-impulse velocity (Eq 66)
    target: np.ndarray  # (m,) [m/s] the normal separation speed bound used
    method: str  # "none" (no points), "stick", "active_set", "interior_point", "clarabel"
    iterations: int  # guesses solved (active set) or interior-point iterations (the others)


# ---------------------------------------------------------------------- geometry
def contact_frames(n_W: np.ndarray) -> np.ndarray:
    """Return R_WC (m,3,3): per point the columns (t1, t2, n) of its local contact frame in W."""
    n = np.asarray(n_W, dtype=float).reshape(-1, 3)
    # t1: the world x axis (or y when n is near x) projected onto the tangent plane;
    # for n = +z this is the world frame itself.
    e = np.zeros_like(n)
    near_x = np.abs(n[:, 0]) > 0.9
    e[~near_x, 0] = 1.0
    e[near_x, 1] = 1.0
    t1 = e - np.sum(e * n, axis=1, keepdims=True) * n
    t1 /= np.sqrt(np.sum(t1 * t1, axis=1, keepdims=True))
    R = np.empty((n.shape[0], 3, 3))
    R[:, :, 0] = t1
    R[:, 0, 1] = n[:, 1] * t1[:, 2] - n[:, 2] * t1[:, 1]  # t2 = n x t1
    R[:, 1, 1] = n[:, 2] * t1[:, 0] - n[:, 0] * t1[:, 2]
    R[:, 2, 1] = n[:, 0] * t1[:, 1] - n[:, 1] * t1[:, 0]
    R[:, :, 2] = n
    return R


def contact_geometry(terrain, centers_W, radius) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (phi (m,) [m], n_W (m,3), p_WC (m,3) [m]) of candidate points vs the terrain.

    centers_W are box vertices (radius 0) or sphere centers; the contact point p_WC is the
    sphere's point closest to the terrain, center - radius * n, and phi its signed distance
    (<= 0: active).
    """
    centers_W = np.asarray(centers_W, dtype=float).reshape(-1, 3)
    radius = np.asarray(radius, dtype=float).reshape(-1)
    phi_c, n_W = terrain.phi_and_normal(centers_W)
    return phi_c - radius, n_W, centers_W - radius[:, None] * n_W


def point_twist_rows(r_W: np.ndarray, R_WC: np.ndarray | None = None) -> np.ndarray:
    """Return E (m,3,6): v_p = E V in the points' local frames for a twist V = [omega; v_c].

    r_W (m,3) [m] are the points' offsets from the twist's reference point c (world axes);
    v_p = v_c + omega x r = [-[r x] | I] V (Eq 65), rotated by R_WC^T when given (m,3,3).
    """
    r = np.asarray(r_W, dtype=float).reshape(-1, 3)
    E = (r @ _R_TO_E).reshape(-1, 3, 6) + _E0
    return E if R_WC is None else R_WC.transpose(0, 2, 1) @ E


# E = [-[r x] | I]: -[r x]_ab = eps_abc r_c, an affine map of r (one product for all points).
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
_R_TO_E = np.zeros((3, 3, 6))
_R_TO_E[:, :, :3] = _EPS.transpose(2, 0, 1)
_R_TO_E = _R_TO_E.reshape(3, 18)
_E0 = np.concatenate([np.zeros((3, 3)), np.eye(3)], axis=1)


# ---------------------------------------------------------------------- normal target
def penetration_bias(
    phi: np.ndarray, time_step: float, beta: float = 0.1, slop: float = 1e-4
) -> np.ndarray:
    """Return the position-correction speed floor beta (depth - slop) / h (m,) [m/s].

    depth = -phi. For points deeper than the slop this is a minimum separation speed; for
    shallower ones it is negative, the fastest they may still sink, so every loaded point
    converges to depth = slop (the explicit Euler position update of Eq 45 moves with the
    pre-impulse velocity, so penetration would otherwise persist): the floor is affine in
    the depth (no dead band), hence consistent with a rigid body's motion, and resting
    points stay active (no chatter). beta in [0, 0.25]: with Eq 45's one-step lag the depth
    error e = depth - slop obeys e_{k+1} = e_k - beta e_{k-1}, which decays without
    overshoot for beta <= 1/4 (beta = 0.1: by ~11 % per step).
    """
    return (beta / time_step) * (-np.asarray(phi, dtype=float) - slop)


def normal_target(vn_minus: np.ndarray, restitution: float, bias=None) -> np.ndarray:
    """Return the separation speed bound (m,) [m/s] of Eq 83 with the position correction.

    target = max(λ |v_n-|, bias) for approaching points (v_n- < 0) when λ > 0, else bias
    (zero if None); the normal rows of w are w_n = v_n+ - target. For an approaching point
    without correction this is Eq 83 exactly (v_n+ + λ v_n- >= 0); a separating point gets
    bias, not -λ v_n-, so restitution never pulls a point into the ground.
    """
    vn = np.asarray(vn_minus, dtype=float)
    b = np.zeros_like(vn) if bias is None else np.asarray(bias, dtype=float)
    if restitution == 0.0:
        return b.copy()
    return np.where(vn < 0.0, np.maximum(-restitution * vn, b), b)


# ---------------------------------------------------------------------- KKT residuals
def kkt_residuals(
    J, n_W, v_minus, v_plus, impulse_W, friction, restitution, bias=None, H=None, dfb=None
) -> dict[str, float]:
    """Return the worst residual of each KKT condition (Eqs 79-84; Eq 66 if H, dfb given).

    With f = (f_t, f_n) the local impulse [N s] and w = (v_t, v_n+ - target) [m/s]
    (`normal_target`), per point:
      eq79  max(||f_t|| - μ f_n, 0)            cone (erratum: μ f_n >= |f_t|)  [N s]
      eq80  max(f_t . v_t, 0)                  friction opposes the slip       [N s m/s]
      eq81  |(μ f_n - ||f_t||) ||v_t|||        a slipping point is on the cone  [N s m/s]
      eq82  max(-f_n, 0)                       no pulling                       [N s]
      eq83  max(-w_n, 0)                       separation speed >= target       [m/s]
      eq84  max(|f . w|, μ ||v_t|| - w_n)      both cases of Eq 84 at once: f_n w_n = 0
                                               when sticking, w_n >= μ||v_t|| always
      eq66  max |H (v+ - v-) - dfb - K f|      impulse-momentum (Eq 66)         [N s]
    """
    J = np.asarray(J, dtype=float)
    m = J.shape[0]
    out = dict.fromkeys(("eq79", "eq80", "eq81", "eq82", "eq83", "eq84"), 0.0)
    impulse_W = np.asarray(impulse_W, dtype=float).reshape(m, 3)
    v_minus = np.asarray(v_minus, dtype=float)
    v_plus = np.asarray(v_plus, dtype=float)
    if H is not None and dfb is not None:
        K_f = np.einsum("mia,mi->a", J, impulse_W)
        res = np.asarray(H) @ (v_plus - v_minus) - np.asarray(dfb) - K_f
        out["eq66"] = float(np.abs(res).max())
    if m == 0:
        return out
    mu = _check_friction(friction)
    R_WC = contact_frames(n_W)
    J_C = np.einsum("mia,mib->mab", R_WC, J)
    f = np.einsum("mij,mi->mj", R_WC, impulse_W)
    target = normal_target(J_C[:, 2, :] @ v_minus, _check_restitution(restitution), bias)
    w = J_C @ v_plus
    w[:, 2] -= target
    ft = np.hypot(f[:, 0], f[:, 1])
    vt = np.hypot(w[:, 0], w[:, 1])
    out["eq79"] = float(np.max(np.maximum(ft - mu * f[:, 2], 0.0)))
    out["eq80"] = float(np.max(np.maximum(np.sum(f[:, :2] * w[:, :2], axis=1), 0.0)))
    out["eq81"] = float(np.max(np.abs((mu * f[:, 2] - ft) * vt)))
    out["eq82"] = float(np.max(np.maximum(-f[:, 2], 0.0)))
    out["eq83"] = float(np.max(np.maximum(-w[:, 2], 0.0)))
    comp = np.abs(np.sum(f * w, axis=1))
    out["eq84"] = float(np.max(np.maximum(comp, mu * vt - w[:, 2])))
    return out


# ---------------------------------------------------------------------- compiled assembly
@kernel
def _frames(n_W):  # pragma: no cover - compiled
    """Return R_WC (m,3,3): `contact_frames` as a loop."""
    m = n_W.shape[0]
    R = np.empty((m, 3, 3))
    for i in range(m):
        n0, n1, n2 = n_W[i, 0], n_W[i, 1], n_W[i, 2]
        if abs(n0) > 0.9:
            e0, e1 = 0.0, 1.0
        else:
            e0, e1 = 1.0, 0.0
        en = e0 * n0 + e1 * n1
        t0, t1, t2 = e0 - en * n0, e1 - en * n1, -en * n2
        s = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        t0, t1, t2 = t0 / s, t1 / s, t2 / s
        R[i, 0, 0], R[i, 1, 0], R[i, 2, 0] = t0, t1, t2
        R[i, 0, 1] = n1 * t2 - n2 * t1  # t2 = n x t1
        R[i, 1, 1] = n2 * t0 - n0 * t2
        R[i, 2, 1] = n0 * t1 - n1 * t0
        R[i, 0, 2], R[i, 1, 2], R[i, 2, 2] = n0, n1, n2
    return R


# Kept instead of linalg.cholesky: it skips the zeros between limbs (measured faster on the
# walk, docs/decisions.md "Contact solver").
@kernel
def _envelope_cholesky(Hr, L, first):  # pragma: no cover - compiled
    """Factor Hr = L L^T (L lower) in place; return False if Hr is not positive definite.

    first[i] is set to the first nonzero column of row i of Hr (its envelope): the factor
    has no entry left of it (fill-in stays inside the envelope), so the loops start there.
    """
    n = Hr.shape[0]
    for i in range(n):
        k = 0
        while k < i and Hr[i, k] == 0.0:
            k += 1
        first[i] = k
        for j in range(k):
            L[i, j] = 0.0
    for i in range(n):
        fi = first[i]
        for j in range(fi, i):
            s = Hr[i, j]
            for k in range(max(fi, first[j]), j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
        s = Hr[i, i]
        for k in range(fi, i):
            s -= L[i, k] * L[i, k]
        if not s > 0.0:
            return False
        L[i, i] = math.sqrt(s)
        for j in range(i + 1, n):
            L[i, j] = 0.0
    return True


@kernel
def _point_rows(J, R, up, d, GT, start):  # pragma: no cover - compiled
    """Fill GT (d m, nv) with K_C^T (Eq 65 in the local axes) in reversed velocity order.

    d = 3: rows t1, t2, n of each point; d = 1: n only. start[c]: the first nonzero column
    of row c (its envelope). up: every normal is +z (the local frames are W).
    """
    m, _, nv = J.shape
    for i in range(m):
        for a in range(d):
            c = a if d == 3 else 2
            row = GT[d * i + a]
            for k in range(nv):
                if up:
                    row[nv - 1 - k] = J[i, c, k]
                else:
                    row[nv - 1 - k] = (
                        R[i, 0, c] * J[i, 0, k] + R[i, 1, c] * J[i, 1, k] + R[i, 2, c] * J[i, 2, k]
                    )
    for c in range(d * m):
        k = 0
        while k < nv and GT[c, k] == 0.0:
            k += 1
        start[c] = k


@kernel
def _forward_rows(L, first, GT, start):  # pragma: no cover - compiled
    """Overwrite each row x of GT by L^-1 x (G = L^-1 rows^T), skipping the envelopes.

    Four rows at a time: four independent sums per k (the same sums, less latency).
    """
    r, nv = start.shape[0], GT.shape[1]
    c = 0
    while c + 4 <= r:
        lo = min(min(start[c], start[c + 1]), min(start[c + 2], start[c + 3]))
        x0, x1, x2, x3 = GT[c], GT[c + 1], GT[c + 2], GT[c + 3]
        for i in range(lo, nv):
            s0, s1, s2, s3 = x0[i], x1[i], x2[i], x3[i]
            for k in range(max(first[i], lo), i):
                a = L[i, k]
                s0 -= a * x0[k]
                s1 -= a * x1[k]
                s2 -= a * x2[k]
                s3 -= a * x3[k]
            p = L[i, i]
            x0[i], x1[i], x2[i], x3[i] = s0 / p, s1 / p, s2 / p, s3 / p
        c += 4
    while c < r:
        x = GT[c]
        for i in range(start[c], nv):
            s = x[i]
            for k in range(max(first[i], start[c]), i):
                s -= L[i, k] * x[k]
            x[i] = s / L[i, i]
        c += 1


@kernel
def _gram(GT, start, Q):  # pragma: no cover - compiled
    """Fill Q = G^T G (Eq 70; symmetric by construction) from GT, four columns at a time."""
    r, nv = start.shape[0], GT.shape[1]
    for a in range(r):
        xa = GT[a]
        b = a
        while b + 4 <= r:
            lo = max(start[a], min(min(start[b], start[b + 1]), min(start[b + 2], start[b + 3])))
            y0, y1, y2, y3 = GT[b], GT[b + 1], GT[b + 2], GT[b + 3]
            s0 = s1 = s2 = s3 = 0.0
            for k in range(lo, nv):
                x = xa[k]
                s0 += x * y0[k]
                s1 += x * y1[k]
                s2 += x * y2[k]
                s3 += x * y3[k]
            Q[a, b], Q[a, b + 1], Q[a, b + 2], Q[a, b + 3] = s0, s1, s2, s3
            Q[b, a], Q[b + 1, a], Q[b + 2, a], Q[b + 3, a] = s0, s1, s2, s3
            b += 4
        while b < r:
            s = 0.0
            yb = GT[b]
            for k in range(max(start[a], start[b]), nv):
                s += xa[k] * yb[k]
            Q[a, b] = s
            Q[b, a] = s
            b += 1


@kernel
def _setup(
    H, J, R, up, v, dfb, bias, restitution, d, L, GT, first, v_free, q, Q, target
):  # pragma: no cover - compiled
    """Fill the problem data of Eqs 66-71 in the local frames; return False if H is not PD.

    rows = K_C^T (d m, nv) (`_point_rows`), target = max(λ |v_n-|, bias) of approaching
    points (`normal_target`), v_free = v + H^-1 dfb, q = rows v_free - target e_n (Eq 71)
    and Q = G^T G = K_C^T H^-1 K_C (Eq 70, exactly symmetric and PSD), with L the Cholesky
    factor of H in reversed velocity order and GT = (L^-1 rows^T)^T in that order (first:
    the envelope of L's rows). Reversed, the joints come before the base and each limb's
    joints tip first: eliminating a joint then couples only its own limb's joints and the
    base, which are coupled already, so L keeps every zero of H left of each row's first
    nonzero (all zeros between different limbs) and each row of GT those of its point's
    Jacobian (zero up to its limb's first joint); the loops skip them. Any H is factored
    exactly; the order only decides how many zeros there are to skip.
    """
    nv = H.shape[0]
    m = J.shape[0]
    Hr = np.empty((nv, nv))
    for a in range(nv):
        for b in range(nv):
            Hr[a, b] = H[nv - 1 - a, nv - 1 - b]
    if not _envelope_cholesky(Hr, L, first):
        return False
    start = np.empty(d * m, dtype=np.int64)
    _point_rows(J, R, up, d, GT, start)
    for i in range(m):
        target[i] = bias[i]
    if restitution > 0.0:  # Eq 83 with the position correction (normal_target)
        for i in range(m):
            c = d * i + d - 1
            vn = 0.0
            for k in range(start[c], nv):
                vn += GT[c, k] * v[nv - 1 - k]
            if vn < 0.0:
                target[i] = max(-restitution * vn, bias[i])
    y = np.empty(nv)  # v_free = v + H^-1 dfb
    for k in range(nv):
        y[k] = dfb[nv - 1 - k]
    chol_solve(L, y, y)
    for k in range(nv):
        v_free[nv - 1 - k] = v[nv - 1 - k] + y[k]
    for c in range(d * m):  # Eq 71 with the normal target
        s = 0.0
        for k in range(start[c], nv):
            s += GT[c, k] * v_free[nv - 1 - k]
        q[c] = s
    for i in range(m):
        q[d * i + d - 1] -= target[i]
    _forward_rows(L, first, GT, start)
    _gram(GT, start, Q)
    return True


@kernel
def _finish(L, GT, v_free, f, R, up, d, v_plus, f_C, f_W):  # pragma: no cover - compiled
    """Fill v_plus = v_free + H^-1 K_C f (Eq 66), f_C (m,3) and f_W (m,3) of the impulses f.

    L, GT: the reversed-order factors of `_setup` (H^-1 K_C f = L^-T G f, reversed); on
    flat ground (up) f_W is left alone (W is the local frame: the caller uses f_C).
    """
    r, nv = GT.shape
    m = r // d
    g = np.zeros(nv)  # G f as a loop: GT.T @ f made the standing plant step 1.3 % slower
    for c in range(r):
        fc = f[c]
        if fc != 0.0:
            row = GT[c]
            for k in range(nv):
                g[k] += row[k] * fc
    backward_t(L, g, g)
    for k in range(nv):
        v_plus[nv - 1 - k] = v_free[nv - 1 - k] + g[k]
    f_C[:] = 0.0
    for i in range(m):
        for a in range(d):
            f_C[i, a if d == 3 else 2] = f[d * i + a]
    if not up:
        for i in range(m):
            for a in range(3):
                f_W[i, a] = R[i, a, 0] * f_C[i, 0] + R[i, a, 1] * f_C[i, 1] + R[i, a, 2] * f_C[i, 2]


# ---------------------------------------------------------------------- input checks
def _check_friction(mu) -> float:
    """Return μ as a float; raise TypeError/ValueError unless it is a finite number >= 0."""
    if isinstance(mu, bool) or not isinstance(mu, (int, float, np.integer, np.floating)):
        raise TypeError(f"friction must be a real number, got {type(mu).__name__}")
    mu = float(mu)
    if not np.isfinite(mu) or mu < 0.0:
        raise ValueError(f"friction coefficient must be finite and >= 0, got {mu}")
    return mu


def _check_restitution(lam) -> float:
    """Return λ as a float; raise TypeError/ValueError unless it is a number in [0, 1]."""
    if isinstance(lam, bool) or not isinstance(lam, (int, float, np.integer, np.floating)):
        raise TypeError(f"restitution must be a real number, got {type(lam).__name__}")
    lam = float(lam)
    if not (0.0 <= lam <= 1.0):
        raise ValueError(f"restitution must be in [0, 1], got {lam}")
    return lam


def _check_spd(H: np.ndarray) -> np.ndarray:
    """Return H, raising ValueError if it is not positive definite (a cheap necessary test).

    The full test is Cholesky (`_check_problem`); on the hot path a positive diagonal
    catches what a broken or exploded state produces, and a singular H still fails later.
    """
    if not (H.diagonal() > 0.0).all():
        raise ValueError("H must be symmetric positive definite (non-positive diagonal)")
    return H


def _check_groups(groups, p_W, m):
    """Validate the optional rigid groups (m,) and positions (m,3) [m] of `ImpulseSolver.solve`."""
    if groups is None and p_W is None:
        return None, None
    if groups is None or p_W is None:
        raise ValueError("groups and p_W must be given together (or neither)")
    groups = np.asarray(groups)
    if groups.shape != (m,) or not np.issubdtype(groups.dtype, np.integer) or (groups < 0).any():
        raise ValueError(f"groups must be non-negative ints of shape ({m},)")
    p_W = np.asarray(p_W, dtype=float)
    if p_W.shape != (m, 3) or not np.all(np.isfinite(p_W)):
        raise ValueError(f"p_W must be finite of shape ({m}, 3) [m]")
    return groups.astype(int), p_W


def _check_problem(H, J, n_W, v_minus, dfb, bias):
    """Validate and convert the inputs of `ImpulseSolver.solve`; raise ValueError naming them."""
    H = np.asarray(H, dtype=float)
    if H.ndim != 2 or H.shape[0] != H.shape[1]:
        raise ValueError(f"H must be a square matrix, got shape {H.shape}")
    nv = H.shape[0]
    J = np.asarray(J, dtype=float)
    if J.ndim != 3 or J.shape[1:] != (3, nv):
        raise ValueError(f"J must have shape (m, 3, {nv}), got {J.shape}")
    m = J.shape[0]
    n_W = np.asarray(n_W, dtype=float).reshape(-1, 3) if m else np.zeros((0, 3))
    if n_W.shape != (m, 3):
        raise ValueError(f"n_W must have shape ({m}, 3), got {n_W.shape}")
    v_minus = np.asarray(v_minus, dtype=float)
    dfb = np.asarray(dfb, dtype=float)
    for name, arr in (("v_minus", v_minus), ("dfb", dfb)):
        if arr.shape != (nv,):
            raise ValueError(f"{name} must have shape ({nv},), got {arr.shape}")
    for name, arr in (("H", H), ("J", J), ("n_W", n_W), ("v_minus", v_minus), ("dfb", dfb)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite (found NaN or inf)")
    if not np.allclose(H, H.T, rtol=1e-10, atol=1e-12 * np.abs(H).max()):
        raise ValueError("H must be symmetric")
    try:
        np.linalg.cholesky(H)
    except np.linalg.LinAlgError:
        raise ValueError("H must be symmetric positive definite (Cholesky failed)") from None
    if m and np.abs(np.linalg.norm(n_W, axis=1) - 1.0).max() > 1e-9:
        raise ValueError("n_W rows must be unit vectors")
    if bias is not None:
        bias = np.asarray(bias, dtype=float)
        if bias.shape != (m,) or not np.all(np.isfinite(bias)):
            raise ValueError(f"bias must be finite, of shape ({m},) [m/s]")
    return H, J, n_W, v_minus, dfb, bias
