"""The ImpulsePlant's compiled kernels: the Euler/Rodrigues position update, contact points,
the flat-ground plant step (Eqs 45-49, 65-71 up to the active set: one compiled call for
the common step) and the foot wrenches.

Imports: math, numpy, biped_drake (_jit, contact, model.dynamics, sim.divergence).
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel
from biped_drake.contact.active_set import twist_active_set
from biped_drake.contact.interior_point import _IPM_EXTRA, _interior_point
from biped_drake.contact.problem import _finish
from biped_drake.contact.solver import _setup_and_stick
from biped_drake.model.dynamics import _point_jacobians_kernel
from biped_drake.sim.divergence import first_excess

__all__ = [
    "euler_positions",
    "flat_contact_points",
    "flat_step",
    "foot_wrenches",
    "link_points",
    "record_contact",
]


@kernel
def euler_positions(x, v, h, out):  # pragma: no cover - compiled
    """Write x(t+h) (12+N,) of Eqs 45-47, 49 into out: p_B, A_B (row-major), theta."""
    for a in range(3):
        out[a] = x[a] + h * v[a]  # Eq 45
    for j in range(12, x.shape[0]):
        out[j] = x[j] + h * v[j - 6]  # Eq 47
    # Eq 49: T(h omega_B) = c I + (1 - c) r r^T + s [r x], psi = h |omega_B|, r = omega / |omega|
    wx, wy, wz = h * v[3], h * v[4], h * v[5]
    psi = math.sqrt(wx * wx + wy * wy + wz * wz)
    T = np.eye(3)
    if psi >= 1e-300:
        rx, ry, rz = wx / psi, wy / psi, wz / psi
        c, s = math.cos(psi), math.sin(psi)
        k = 1.0 - c
        T[0, 0], T[0, 1], T[0, 2] = c + k * rx * rx, k * rx * ry - s * rz, k * rx * rz + s * ry
        T[1, 0], T[1, 1], T[1, 2] = k * rx * ry + s * rz, c + k * ry * ry, k * ry * rz - s * rx
        T[2, 0], T[2, 1], T[2, 2] = k * rx * rz - s * ry, k * ry * rz + s * rx, c + k * rz * rz
    A = np.empty((3, 3))  # Eq 46: A_B(t+h) = T A_B(t)
    for i in range(3):
        for j in range(3):
            A[i, j] = T[i, 0] * x[3 + j] + T[i, 1] * x[6 + j] + T[i, 2] * x[9 + j]
    # One orthonormalizing Newton step A <- A (3 I - A^T A) / 2 (rounding drift, not accuracy).
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = -0.5 * (A[0, i] * A[0, j] + A[1, i] * A[1, j] + A[2, i] * A[2, j])
        M[i, i] += 1.5
    for i in range(3):
        for j in range(3):
            out[3 + 3 * i + j] = A[i, 0] * M[0, j] + A[i, 1] * M[1, j] + A[i, 2] * M[2, j]


@kernel
def link_points(R_WL, p_WL, links, p_L, out):  # pragma: no cover - compiled
    """Write the points p_L (m,3) [m] fixed on links (m,) in W into out (m,3) [m]."""
    for j in range(links.shape[0]):
        link = links[j]
        for a in range(3):
            out[j, a] = p_WL[link, a] + (
                R_WL[link, a, 0] * p_L[j, 0]
                + R_WL[link, a, 1] * p_L[j, 1]
                + R_WL[link, a, 2] * p_L[j, 2]
            )


@kernel
def flat_contact_points(R_WL, p_WL, links, p_L, radius, height, p_WC, phi, active):
    """Return n; fill p_WC (m,3) [m] (box vertices, sphere bottoms in W), phi (m,) [m] above
    flat ground of the given height [m] and active[:n], the points with phi <= 0."""  # noqa: D205
    link_points(R_WL, p_WL, links, p_L, p_WC)
    n = 0
    for j in range(links.shape[0]):
        p_WC[j, 2] -= radius[j]  # a sphere touches with its lowest point
        phi[j] = p_WC[j, 2] - height
        if phi[j] <= 0.0:
            active[n] = j
            n += 1
    return n


# The flat_step kernel's parameters, packed in arrays (one argument each, not fourteen).
P_H, P_HEIGHT, P_SLOP, P_BETA_H, P_RESTITUTION, P_TOLERANCE = 0, 1, 2, 3, 4, 5
P_MU, P_MU_CONE, P_MU_DUAL, P_W_FACTOR, P_MAX_LINEAR, P_MAX_ANGULAR = 6, 7, 8, 9, 10, 11
I_DIM, I_SHORTCUT, I_ACTIVE_SET, I_MAX_ACTIVE_SET, I_EXTRA = 0, 1, 2, 3, 4
I_INTERIOR_POINT, I_MAX_INTERIOR_POINT = 5, 6
NO_CONTACT, STICK, ACTIVE_SET, INTERIOR_POINT, UNCERTIFIED, NOT_SPD = 2, 1, 3, 4, 0, -1


@kernel
def flat_step(
    s, tau, extra, H, b, damping, R_WL, p_WL, mask, S, links, p_L, radius, params, iparams,
    p_WC, phi, active, dfb, v_plus, info, out,
):  # fmt: skip  # pragma: no cover - compiled
    """The ImpulsePlant's step on flat ground (Eqs 45-49, 62, 65-71), in one call.

    s = [x; v] the state, tau (N,) [N m] the joint torques, extra (nv,) J^T [n; f] of the
    external wrench (read when iparams[I_EXTRA]), H, b the dynamics at s; params and
    iparams: the step's constants (the P_ and I_ indices). The uncontrollable impulse dfb
    (Eq 66 with Eq 62's damping), then `flat_contact_points`, the points' Jacobians and
    penetration bias, `contact.solver._setup_and_stick` and, when that does not certify
    the step, `contact.active_set.twist_active_set` (each point's link its rigid group),
    then the compiled interior point (`contact.interior_point`), in `ImpulseSolver`'s order.

    Returns (status, excess, n): dfb (nv,) [N s] and p_WC, phi, active[:n] (the n active
    points) are filled. status STICK, ACTIVE_SET or INTERIOR_POINT: certified, v_plus =
    v(t+h); then, unless
    excess >= 0 (the first speed of v(t+h) beyond its bound, `divergence.first_excess`),
    out = [x(t+h); v(t+h)] (Eqs 45-49, `euler_positions`) and info = the contact results
    (`record_contact`). NO_CONTACT (no active point: the caller solves Eq 48), UNCERTIFIED
    (the caller's solver goes on to Clarabel) and NOT_SPD (Cholesky failed): out and
    info untouched. Only scalars are returned: boxing the problem's arrays for the few
    uncertified steps cost every step more than setting it up again on those.
    """
    h = params[P_H]
    nv = H.shape[0]
    nx = s.shape[0] - nv
    N = tau.shape[0]
    x = s[:nx]
    v = s[nx:]
    for i in range(nv):
        dfb[i] = -h * b[i]  # Eq 66: h (u - b) with u = [0; tau - D omega] (Eq 62: damping)
    for j in range(N):
        dfb[6 + j] += h * (tau[j] - damping[j] * v[6 + j])
    if iparams[I_EXTRA]:
        for i in range(nv):
            dfb[i] += h * extra[i]
    d = iparams[I_DIM]
    n = flat_contact_points(R_WL, p_WL, links, p_L, radius, params[P_HEIGHT], p_WC, phi, active)
    r = d * n
    ws = (
        np.zeros((nv, nv)),
        np.zeros((r, nv)),
        np.zeros(nv, dtype=np.int64),
        np.zeros(nv),
        np.zeros(r),
        np.zeros((r, r)),
        np.zeros(n),
        np.zeros((n, 3, 3)),
        np.zeros(r),
    )
    f_C = np.empty((n, 3))
    bias = np.empty(n)
    if n == 0:
        return NO_CONTACT, -1, n
    idx = active[:n]
    points = np.empty((n, 3))
    on = np.empty(n, dtype=np.int64)
    n_W = np.zeros((n, 3))
    beta_h = params[P_BETA_H]
    for i in range(n):
        j = idx[i]
        on[i] = links[j]
        for a in range(3):
            points[i, a] = p_WC[j, a]
        n_W[i, 2] = 1.0
        bias[i] = (-params[P_SLOP] - phi[j]) * beta_h  # contact.penetration_bias
    J = _point_jacobians_kernel(mask, S, on, points)
    f_W = np.empty((n, 3))
    status, _, tol = _setup_and_stick(
        H, J, n_W, v, dfb, bias, params[P_RESTITUTION], d, params[P_TOLERANCE],
        params[P_MU_CONE], params[P_MU_DUAL], iparams[I_SHORTCUT] != 0, ws, v_plus, f_C, f_W,
    )  # fmt: skip
    if status < 0:
        return NOT_SPD, -1, n
    if status == 0 and iparams[I_ACTIVE_SET] and d == 3:  # contact.ImpulseSolver's order
        f = np.empty(r)
        ok, _ = twist_active_set(
            ws[5], ws[4], ws[6], on, points, ws[7], True, tol, params[P_MU],
            params[P_MU_CONE], params[P_MU_DUAL], params[P_W_FACTOR], iparams[I_MAX_ACTIVE_SET],
            f,
        )  # fmt: skip
        status = ACTIVE_SET
        if not ok and iparams[I_INTERIOR_POINT]:
            f, _, ok = _interior_point(
                ws[5], ws[4], params[P_MU], tol, params[P_MU_CONE], params[P_MU_DUAL],
                params[P_W_FACTOR], iparams[I_MAX_INTERIOR_POINT], _IPM_EXTRA,
            )  # fmt: skip
            status = INTERIOR_POINT
        if not ok:
            return UNCERTIFIED, -1, n
        _finish(ws[0], ws[1], ws[3], f, ws[7], True, d, v_plus, f_C, f_C)  # Eq 66
    elif status == 0:
        return UNCERTIFIED, -1, n
    excess = first_excess(v_plus, params[P_MAX_LINEAR], params[P_MAX_ANGULAR])
    if excess < 0:
        record_contact(info, idx, f_C, p_WC)  # flat: the local frames are W
        euler_positions(x, v, h, out)  # Eqs 45-47, 49
        for i in range(nv):
            out[nx + i] = v_plus[i]
    return status, excess, n


@kernel
def record_contact(info, idx, f_W, p_WC):  # pragma: no cover - compiled
    """Write the step's contact results into info (`ImpulsePlant`'s layout for mc = len(p_WC)
    candidate points): the impulses f_W (n,3) [N s] of the active points idx (n,) at
    [0, 3 mc) (zero elsewhere), their flags at [3 mc, 4 mc), the points p_WC [m] after."""  # noqa: D205
    mc = p_WC.shape[0]
    info[:] = 0.0
    for i in range(idx.shape[0]):
        j = idx[i]
        for a in range(3):
            info[3 * j + a] = f_W[i, a]
        info[3 * mc + j] = 1.0
    for j in range(mc):
        for a in range(3):
            info[4 * mc + 3 * j + a] = p_WC[j, a]


@kernel
def foot_wrenches(impulse, p_WC, centers, foot_of_point, inv_h, out):  # pragma: no cover
    """Write each foot's wrench [f (3) [N], n (3) [N m] about its sole center] (W) into out."""
    out[:] = 0.0
    for j in range(impulse.shape[0]):
        k = foot_of_point[j]
        if k < 0:
            continue
        fx, fy, fz = impulse[j, 0] * inv_h, impulse[j, 1] * inv_h, impulse[j, 2] * inv_h
        rx = p_WC[j, 0] - centers[k, 0]
        ry = p_WC[j, 1] - centers[k, 1]
        rz = p_WC[j, 2] - centers[k, 2]
        o = 6 * k
        out[o] += fx
        out[o + 1] += fy
        out[o + 2] += fz
        out[o + 3] += ry * fz - rz * fy
        out[o + 4] += rz * fx - rx * fz
        out[o + 5] += rx * fy - ry * fx
