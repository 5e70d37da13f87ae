"""The compiled per-tick work of the foot-wrench QP (Eqs 14, 22-36): assembly and solve.

`biped_drake.control.foot_wrench_qp.FootWrenchQP` calls ``foot_wrench_kernel`` once per
solve: it checks the inputs, fills K~ (Eq 14), the contact limits A, b (Eqs 28-34, in each
foot's frame), the balanced realization f0 and the QP's Q, c0 (Eq 35), then tries the
certified active set (`biped_drake.control.qp_active_set`) on the supporting feet's
variables; the program and its Clarabel fallback stay in foot_wrench_qp.

Imports: numpy, math, biped_drake (`_jit`, `control.posture`, `control.qp_active_set`,
`rotation`).
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel
from biped_drake.control.posture import _all_finite
from biped_drake.control.qp_active_set import NEED_SOLVER, solve_qp
from biped_drake.rotation import ROTATION_TOL, is_rotation

__all__ = ["INVALID", "NO_SUPPORT", "assemble", "diagnostics", "foot_wrench_kernel"]

# Codes of ``foot_wrench_kernel`` beyond solve_qp's GUESS, ACTIVE_SET, NEED_SOLVER (0-2).
NO_SUPPORT = 3  # no supporting foot: f_A = 0, the only feasible point
INVALID = 4  # an input is not finite or not a rotation matrix


# ----------------------------------------------------------------------------------------------
# Eqs 22-36: assembly of the QP (compiled)
# ----------------------------------------------------------------------------------------------


@kernel
def _fill_skew(K, k, r) -> None:  # pragma: no cover - compiled
    """Write [r x] into K[3:6, k:k+3] (Eq 14)."""
    K[3, k + 1], K[3, k + 2] = -r[2], r[1]
    K[4, k + 0], K[4, k + 2] = r[2], -r[0]
    K[5, k + 0], K[5, k + 1] = -r[1], r[0]


@kernel
def _fill_foot_limits(A, k, A_foot, R) -> None:  # pragma: no cover - compiled
    """Write A' diag(R^T, R^T) (Eq 29 in the foot frame, R = R_WF) into foot k's block of A."""
    for i in range(12):
        for j in range(3):
            A[12 * k + i, 6 * k + j] = (
                A_foot[i, 0] * R[j, 0] + A_foot[i, 1] * R[j, 1] + A_foot[i, 2] * R[j, 2]
            )
            A[12 * k + i, 6 * k + 3 + j] = (
                A_foot[i, 3] * R[j, 0] + A_foot[i, 4] * R[j, 1] + A_foot[i, 5] * R[j, 2]
            )


@kernel
def _stance_realization(f0, k, u, r) -> None:  # pragma: no cover - compiled
    """Write the stance foot's [F; N - r x F] (K~ f0 = u with one foot) into f0[k:k+6]."""
    f0[k], f0[k + 1], f0[k + 2] = u[0], u[1], u[2]
    f0[k + 3] = u[3] - (r[1] * u[2] - r[2] * u[1])
    f0[k + 4] = u[4] - (r[2] * u[0] - r[0] * u[2])
    f0[k + 5] = u[5] - (r[0] * u[1] - r[1] * u[0])


@kernel
def assemble(
    u, r_R, r_L, s_R, s_L, R_WR, R_WL, A_foot, w, eps, f_z_max, C2, K, A, b, f0, Q, c0
) -> None:  # pragma: no cover - compiled
    """Fill K~ (Eq 14), A, b (Eqs 28-34, limits in the foot frames), the balanced realization
    f0 and Q, c0 of Eq 35 (Q = K~^T C1 K~ + eps C2 symmetrized, c0 = K~^T C1 u_E*).
    """
    for i in range(6):
        for j in range(12):
            K[i, j] = 0.0
    for i in range(3):
        K[i, i] = K[i, 6 + i] = K[3 + i, 3 + i] = K[3 + i, 9 + i] = 1.0
    _fill_skew(K, 0, r_R)
    _fill_skew(K, 6, r_L)
    for i in range(24):
        for j in range(12):
            A[i, j] = 0.0
    _fill_foot_limits(A, 0, A_foot, R_WR)
    _fill_foot_limits(A, 1, A_foot, R_WL)
    for i in range(24):
        b[i] = 0.0
    b[4] = f_z_max if s_R else 0.0  # Eqs 31-34 (5th row of each foot)
    b[16] = f_z_max if s_L else 0.0

    # f0: K~ f0 = u with equal feet (double) or the stance foot alone (single support).
    for i in range(12):
        f0[i] = 0.0
    if s_R and s_L:
        f = 0.5 * u[:3]
        rs = r_R + r_L
        n = 0.5 * (u[3:] - np.array([rs[1] * f[2] - rs[2] * f[1], rs[2] * f[0] - rs[0] * f[2],
                                     rs[0] * f[1] - rs[1] * f[0]]))  # fmt: skip
        f0[0:3] = f
        f0[3:6] = n
        f0[6:9] = f
        f0[9:12] = n
    elif s_R:
        _stance_realization(f0, 0, u, r_R)
    elif s_L:
        _stance_realization(f0, 6, u, r_L)

    for i in range(12):  # Eq 35
        for j in range(12):
            s = 0.0
            for k in range(6):
                s += K[k, i] * (w[k] * K[k, j])
            Q[i, j] = s + eps * C2[i, j]
        s = 0.0
        for k in range(6):
            s += K[k, i] * (w[k] * u[k])
        c0[i] = s
    for i in range(12):
        for j in range(i):
            Q[i, j] = Q[j, i] = 0.5 * (Q[i, j] + Q[j, i])


@kernel
def diagnostics(K, A, b, u, w, eps, C2, f, wrench, diag) -> None:  # pragma: no cover - compiled
    """Write K~ f (6,) into wrench and [J_main + eps J_sub, J_main, max(A f - b)] into diag."""
    cost_main = 0.0
    for i in range(6):
        s = 0.0
        for j in range(12):
            s += K[i, j] * f[j]
        wrench[i] = s
        e = s - u[i]
        cost_main += e * (w[i] * e)
    cost_main *= 0.5  # Eq 22
    cost_sub = 0.0
    for j in range(12):  # (f^T C2) f, the order of numpy's f @ C2 @ f
        s = 0.0
        for i in range(12):
            s += f[i] * C2[i, j]
        cost_sub += s * f[j]
    worst = -math.inf
    for i in range(24):
        s = -b[i]
        for j in range(12):
            s += A[i, j] * f[j]
        worst = max(worst, s)
    diag[0] = cost_main + eps * 0.5 * cost_sub  # Eqs 23-24
    diag[1] = cost_main
    diag[2] = worst


@kernel
def foot_wrench_kernel(
    u, r_R, r_L, s_R, s_L, R_WR, R_WL, A_foot, w, eps, f_z_max, C2, check, use_active_set,
    guess, K, A, b, f0, Q, c0, f, lam, wrench, diag,
) -> int:  # fmt: skip
    """One FootWrenchQP.solve up to the solver: check the inputs (if check), assemble, try the
    exact active-set layer on the supporting feet's variables; return a code (GUESS ...).

    On GUESS/ACTIVE_SET/NO_SUPPORT f (12,), wrench and diag are written; on NEED_SOLVER
    only the problem data K, A, b, f0, Q, c0.
    """
    if check:
        if not (_all_finite(u) and _all_finite(r_R) and _all_finite(r_L)):
            return INVALID
        if not (is_rotation(R_WR, ROTATION_TOL) and is_rotation(R_WL, ROTATION_TOL)):
            return INVALID
    assemble(u, r_R, r_L, s_R, s_L, R_WR, R_WL, A_foot, w, eps, f_z_max, C2, K, A, b, f0, Q, c0)
    for i in range(12):
        f[i] = 0.0
    if not (s_R or s_L):
        diagnostics(K, A, b, u, w, eps, C2, f, wrench, diag)
        return NO_SUPPORT
    if not use_active_set:
        return NEED_SOLVER
    # Reduced problem: the supporting feet's variables and limits. A swing foot's limits pin
    # its wrench to zero, and its 12 limit normals span R^6 (+-e_i - k e_3 with +-e_3), so its
    # stationarity rows always have nonnegative multipliers: removing it is exact.
    lo = 0 if s_R else 6
    hi = 12 if s_L else 6
    n = hi - lo
    m = 2 * n
    Qr = np.ascontiguousarray(Q[lo:hi, lo:hi])
    cr = c0[lo:hi].copy()
    Ar = np.ascontiguousarray(A[2 * lo : 2 * hi, lo:hi])
    br = b[2 * lo : 2 * hi].copy()
    x = np.empty(n)
    code = solve_qp(Qr, cr, Ar, br, guess[:m], x, lam[:m])
    if code == NEED_SOLVER:
        return code
    f[lo:hi] = x
    diagnostics(K, A, b, u, w, eps, C2, f, wrench, diag)
    return code
