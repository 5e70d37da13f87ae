"""Newton-Euler dynamics of a free-floating branching tree of revolute joints (numpy + numba).

This is the paper's inverse-dynamics recursion (Eqs 51-64, after Luh-Walker-Paul [19] and
Walker-Orin [20]) written in *world-origin* spatial coordinates: every link's velocity,
acceleration, force and inertia is a 6-vector/6x6 matrix expressed in the world frame W
about the world origin Wo, angular part first (Featherstone's Plücker coordinates at Wo).
In these coordinates the link-to-link transforms of Eqs 54-56 and 60-61 are identities, so

  forward pass (Eqs 51-57):  V_i = V_parent + S_i qd_i,
                             A_i = A_parent + S_i qdd_i + (V_i x S_i) qd_i,
  link force (Eqs 58-59):    F_i = I_i A_i + V_i x* (I_i V_i)   (gravity as A_0 = -g, Eq 51),
  backward pass (Eqs 60-61): F_sub_i = F_i + sum_{j in O_i} F_sub_j - (external forces),
  projection (Eqs 62-64):    u_k = S_k . F_sub_k.

The mass matrix is the paper's "unit accelerations" construction: column j of H is u for
vdot = e_j with no velocity and no gravity. That pass gives every link in the subtree of
joint j's link the acceleration S_j (and the others none), so its backward pass at a link k
is F_sub_k = Ic_k S_j, Ic_k = sum of I_i over the subtree of k when k lies in the subtree of
j's link, and Ic_(j's link) S_j at the ancestors of j; H_kj = S_k . F_sub_k. Each column is
thus one 6x6 product and one dot product per ancestor column: H = sum_i J_i^T I_i J_i over
the links i, summed in subtree order (J_i = the columns of S that move link i, Eq 54).

Generalized velocity (paper, DESIGN): v = [v_B (3), omega_B (3), omega (N)], v_B the velocity
of the base origin in W, omega_B the base angular velocity in W. The base generalized force is
u_B = [f_B; n_B] with n_B the moment about the base origin, in W.

The tree is given as arrays (`biped_drake.model.tree.Tree`), extracted once from a MultibodyPlant by
`biped_drake.RobotModel`. Link 0 is the base; links are in topological order.

Compiled (numba, `biped_drake._jit.kernel`) loops over the links in topological order: one
kernel per public function, `dynamics_terms` computing kinematics, H and b in one call (the
plant's and controller's hot path); notes on the design and timings: docs/decisions.md
("Newton-Euler kernels"), benchmarks/dynamics.py.

Imports: numpy, biped_drake (_jit, rotation, model.tree).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from biped_drake._jit import kernel
from biped_drake.model.tree import (  # noqa: F401 - Tree: re-exported (part of the API here)
    CST_AXIS_P,
    CST_COM,
    CST_ICM,
    CST_MASS,
    CST_P_PF,
    CST_R0,
    CST_R1,
    CST_R2,
    CST_T0,
    CST_T1,
    CST_T2,
    Tree,
    spatial_inertias,
    topology_from_mask,
)

GRAVITY = 9.81  # [m/s^2] the gravitational acceleration (one constant for the package)
GRAVITY_W = np.array([0.0, 0.0, -GRAVITY])  # [m/s^2], default gravity in W

_NO_LINKS = np.zeros(0, dtype=np.int64)
_NO_POINTS = np.zeros((0, 3))


@dataclass(frozen=True)
class Kinematics:
    """Link poses and world-origin spatial quantities at one configuration x."""

    R_WL: np.ndarray  # (L,3,3) link orientations in W
    p_WL: np.ndarray  # (L,3) [m] link origins in W
    S: np.ndarray  # (6, 6+N) motion subspace columns, world-origin coordinates
    p_WCm: np.ndarray  # (L,3) [m] link COMs in W
    I_Wo: np.ndarray  # (L,6,6) spatial inertias about Wo, expressed in W
    mask: np.ndarray  # (L, 6+N) the tree's ancestor mask
    col_link: np.ndarray  # (N,) the tree's link of each joint column
    # The tree, for its precomputed constants (None: derived from mask and col_link).
    tree: Tree | None = field(default=None, repr=False, compare=False)

    @cached_property
    def link_jacobians(self) -> np.ndarray:
        """Return J (L,6,6+N): link spatial velocities about Wo in W are V_i = J[i] v."""
        return _link_jacobians_kernel(self.mask, self.S)

    @cached_property
    def _topo(self) -> np.ndarray:
        """Return the (L,2) topology (parent, velocity column) the kernels recurse over."""
        if self.tree is not None:
            return self.tree._topo
        return topology_from_mask(self.mask, self.col_link)


# ---------------------------------------------------------------------------- kernels
# One long kernel, clearer whole: the forward pass fills six arrays in one loop over the links.
@kernel
def _kinematics_fill(topo, cst, x, R_WL, p_WL, S, p_WCm, I_Wo):
    """Fill the link poses, S (zeroed here), link COMs and spatial inertias at x."""
    L = topo.shape[0]
    S[:, :] = 0.0
    # The base: 0A_1 = A_B (row-major in x), its origin p_B; base columns of S (velocity
    # order [v_B, omega_B]): V_B = [omega_B; v_B + p_B x omega_B] about Wo.
    for r in range(3):
        p_WL[0, r] = x[r]
        for c in range(3):
            R_WL[0, r, c] = x[3 + 3 * r + c]
        S[3 + r, r] = 1.0
        S[r, 3 + r] = 1.0
    S[3, 4] = -x[2]
    S[3, 5] = x[1]
    S[4, 3] = x[2]
    S[4, 5] = -x[0]
    S[5, 3] = -x[1]
    S[5, 4] = x[0]
    R_PL = np.empty((3, 3))
    p_PL = np.empty(3)
    z = np.empty(3)
    o = np.empty(3)
    for i in range(1, L):
        P = topo[i, 0]
        k = topo[i, 1]
        s, c = 0.0, 0.0  # base and welds: B1 = B2 = 0
        if k >= 0:
            s = np.sin(x[6 + k])  # theta_j is x[12 + j], column k = 6 + j
            c = np.cos(x[6 + k])
        # Joint transform pA_i = X_PF Rot(axis, theta) X_MC (Eqs 49-50, Rodrigues).
        for r in range(3):
            for m in range(3):
                e = 3 * r + m
                R_PL[r, m] = cst[i, CST_R0 + e] + s * cst[i, CST_R1 + e] + c * cst[i, CST_R2 + e]
            p_PL[r] = cst[i, CST_T0 + r] + s * cst[i, CST_T1 + r] + c * cst[i, CST_T2 + r]
        # Link pose 0A_i = 0A_parent pA_i (Fig. 5).
        for r in range(3):
            acc = p_WL[P, r]
            for m in range(3):
                acc += R_WL[P, r, m] * p_PL[m]
            p_WL[i, r] = acc
            for cc in range(3):
                acc = 0.0
                for m in range(3):
                    acc += R_WL[P, r, m] * R_PL[m, cc]
                R_WL[i, r, cc] = acc
        if k >= 0:
            # Motion subspace S_k = [z; p_WF x z]: joint axis z in W and the velocity of the
            # point at Wo rotating about the axis through the joint origin p_WF (Eq 54).
            for r in range(3):
                az = 0.0
                ao = p_WL[P, r]
                for m in range(3):
                    az += R_WL[P, r, m] * cst[i, CST_AXIS_P + m]
                    ao += R_WL[P, r, m] * cst[i, CST_P_PF + m]
                z[r] = az
                o[r] = ao
            S[0, k] = z[0]
            S[1, k] = z[1]
            S[2, k] = z[2]
            S[3, k] = o[1] * z[2] - o[2] * z[1]
            S[4, k] = o[2] * z[0] - o[0] * z[2]
            S[5, k] = o[0] * z[1] - o[1] * z[0]
    I_R = np.empty((3, 3))
    for i in range(L):
        # Link COM p_WCm = p_WL + R_WL c_L.
        for r in range(3):
            acc = p_WL[i, r]
            for m in range(3):
                acc += R_WL[i, r, m] * cst[i, CST_COM + m]
            p_WCm[i, r] = acc
        # Spatial inertia about Wo (Eqs 58-59 at Wo): [[I_Wcm + m [c]x [c]x^T, m [c]x],
        # [m [c]x^T, m 1]], I_Wcm = R I_Lcm R^T, c = p_WCm.
        mass = cst[i, CST_MASS]
        for r in range(3):
            for cc in range(3):
                acc = 0.0
                for m in range(3):
                    acc += R_WL[i, r, m] * cst[i, CST_ICM + 3 * m + cc]
                I_R[r, cc] = acc
        c0, c1, c2 = p_WCm[i, 0], p_WCm[i, 1], p_WCm[i, 2]
        cc2 = c0 * c0 + c1 * c1 + c2 * c2
        for r in range(3):
            for cc in range(3):
                acc = 0.0
                for m in range(3):
                    acc += I_R[r, m] * R_WL[i, cc, m]
                acc -= mass * p_WCm[i, r] * p_WCm[i, cc]
                if r == cc:
                    acc += mass * cc2
                I_Wo[i, r, cc] = acc
                I_Wo[i, 3 + r, 3 + cc] = mass if r == cc else 0.0
        I_Wo[i, 0, 3] = 0.0  # m [c x]
        I_Wo[i, 0, 4] = -mass * c2
        I_Wo[i, 0, 5] = mass * c1
        I_Wo[i, 1, 3] = mass * c2
        I_Wo[i, 1, 4] = 0.0
        I_Wo[i, 1, 5] = -mass * c0
        I_Wo[i, 2, 3] = -mass * c1
        I_Wo[i, 2, 4] = mass * c0
        I_Wo[i, 2, 5] = 0.0
        for r in range(3):
            for cc in range(3):
                I_Wo[i, 3 + cc, r] = I_Wo[i, r, 3 + cc]  # m [c x]^T


@kernel
def _mass_matrix_fill(topo, S, I_Wo, H):
    """Fill H (zeroed here) by Newton-Euler with vdot = e_j for every column j."""
    L = topo.shape[0]
    H[:, :] = 0.0
    # Backward pass of the unit accelerations: the composite inertias Ic_i of the subtrees.
    Ic = I_Wo.copy()
    for i in range(L - 1, 0, -1):
        P = topo[i, 0]
        for r in range(6):
            for c in range(6):
                Ic[P, r, c] += Ic[i, r, c]
    F = np.empty(6)
    for i in range(L):
        # Columns of link i: the base's six for the base, else its joint's (if any).
        if i == 0:
            j0, j1 = 0, 6
        elif topo[i, 1] >= 0:
            j0, j1 = topo[i, 1], topo[i, 1] + 1
        else:
            continue
        for j in range(j0, j1):
            # vdot = e_j: link force sum over the subtree F_sub = Ic_i S_j (Eqs 57-61) ...
            for r in range(6):
                acc = 0.0
                for c in range(6):
                    acc += Ic[i, r, c] * S[c, j]
                F[r] = acc
            # ... projected on the columns of link i and of its ancestors (Eqs 62-64).
            a = i
            while a >= 0:
                if a == 0:
                    k0, k1 = 0, 6
                else:
                    k0, k1 = topo[a, 1], topo[a, 1] + 1
                    if k0 < 0:
                        k1 = k0
                for k in range(k0, k1):
                    if a == i and k > j:
                        continue  # the base block: each pair once
                    acc = 0.0
                    for r in range(6):
                        acc += S[r, k] * F[r]
                    H[k, j] = acc
                    H[j, k] = acc
                a = topo[a, 0]


@kernel
def _motion_fill(topo, S, v, vdot, a_base, V, A):
    """Fill link velocities V (L,6) and accelerations A (L,6) (Eqs 51-56); A_0 gets a_base."""
    L = topo.shape[0]
    # The base (Eqs 51-53): V_B = S_B v_B; A_B = S_B vdot_B + Sdot_B v_B + a_base with
    # Sdot_B v_B = [0; v_B x omega_B] (the rate of the [p_B x] block) and a_base = -g.
    for r in range(6):
        acc = 0.0
        for k in range(6):
            acc += S[r, k] * v[k]
        V[0, r] = acc
    A[0, 0] = 0.0
    A[0, 1] = 0.0
    A[0, 2] = 0.0
    A[0, 3] = v[1] * v[5] - v[2] * v[4] + a_base[0]
    A[0, 4] = v[2] * v[3] - v[0] * v[5] + a_base[1]
    A[0, 5] = v[0] * v[4] - v[1] * v[3] + a_base[2]
    if vdot is not None:
        for r in range(6):
            for k in range(6):
                A[0, r] += S[r, k] * vdot[k]
    for i in range(1, L):
        P = topo[i, 0]
        k = topo[i, 1]
        for r in range(6):
            V[i, r] = V[P, r]
            A[i, r] = A[P, r]
        if k < 0:
            continue  # a weld moves with its parent
        qd = v[k]
        for r in range(6):
            V[i, r] += S[r, k] * qd  # Eq 54
        # (V_i x S_k) qd_k (Eqs 55-56), [V x] = [[w x, 0], [v x, w x]].
        w0, w1, w2 = V[i, 0], V[i, 1], V[i, 2]
        u0, u1, u2 = V[i, 3], V[i, 4], V[i, 5]
        s0, s1, s2 = S[0, k], S[1, k], S[2, k]
        t0, t1, t2 = S[3, k], S[4, k], S[5, k]
        A[i, 0] += (w1 * s2 - w2 * s1) * qd
        A[i, 1] += (w2 * s0 - w0 * s2) * qd
        A[i, 2] += (w0 * s1 - w1 * s0) * qd
        A[i, 3] += (u1 * s2 - u2 * s1 + w1 * t2 - w2 * t1) * qd
        A[i, 4] += (u2 * s0 - u0 * s2 + w2 * t0 - w0 * t2) * qd
        A[i, 5] += (u0 * s1 - u1 * s0 + w0 * t1 - w1 * t0) * qd
        if vdot is not None:
            for r in range(6):
                A[i, r] += S[r, k] * vdot[k]


@kernel
def _rnea_fill(topo, S, I_Wo, v, vdot, gravity, point_links, point_p_W, point_f_W, u):
    """Fill u (6+N,) by the recursive Newton-Euler passes (Eqs 51-64)."""
    L = topo.shape[0]
    V = np.empty((L, 6))
    A = np.empty((L, 6))
    _motion_fill(topo, S, v, vdot, -gravity, V, A)  # Eq 51: gravity as A_0 = -g
    F = np.empty((L, 6))
    h = np.empty(6)
    for i in range(L):
        # F_i = I_i A_i + V_i x* (I_i V_i), [V x*] = [[w x, v x], [0, w x]] (Eqs 57-59).
        for r in range(6):
            acc = 0.0
            acc_a = 0.0
            for c in range(6):
                acc += I_Wo[i, r, c] * V[i, c]
                acc_a += I_Wo[i, r, c] * A[i, c]
            h[r] = acc
            F[i, r] = acc_a
        w0, w1, w2 = V[i, 0], V[i, 1], V[i, 2]
        u0, u1, u2 = V[i, 3], V[i, 4], V[i, 5]
        F[i, 0] += w1 * h[2] - w2 * h[1] + u1 * h[5] - u2 * h[4]
        F[i, 1] += w2 * h[0] - w0 * h[2] + u2 * h[3] - u0 * h[5]
        F[i, 2] += w0 * h[1] - w1 * h[0] + u0 * h[4] - u1 * h[3]
        F[i, 3] += w1 * h[5] - w2 * h[4]
        F[i, 4] += w2 * h[3] - w0 * h[5]
        F[i, 5] += w0 * h[4] - w1 * h[3]
    # External point forces f at p on their links: the wrench [p x f; f] about Wo (Eqs 60-61).
    for n in range(point_links.shape[0]):
        i = point_links[n]
        if i < 0 or i >= L:
            raise ValueError("point_links: link index out of range")
        p0, p1, p2 = point_p_W[n, 0], point_p_W[n, 1], point_p_W[n, 2]
        f0, f1, f2 = point_f_W[n, 0], point_f_W[n, 1], point_f_W[n, 2]
        F[i, 0] -= p1 * f2 - p2 * f1
        F[i, 1] -= p2 * f0 - p0 * f2
        F[i, 2] -= p0 * f1 - p1 * f0
        F[i, 3] -= f0
        F[i, 4] -= f1
        F[i, 5] -= f2
    # Backward pass (Eqs 60-61) and projection u_k = S_k . F_sub_k (Eqs 62-64).
    for i in range(L - 1, 0, -1):
        k = topo[i, 1]
        if k >= 0:
            acc = 0.0
            for r in range(6):
                acc += S[r, k] * F[i, r]
            u[k] = acc
        P = topo[i, 0]
        for r in range(6):
            F[P, r] += F[i, r]
    for k in range(6):
        acc = 0.0
        for r in range(6):
            acc += S[r, k] * F[0, r]
        u[k] = acc


@kernel
def _terms_fill(topo, cst, x, v, gravity, R_WL, p_WL, S, p_WCm, I_Wo, H, b):
    """Fill the kinematics, H and b = C v + g at (x, v) (the three passes in one call)."""
    _kinematics_fill(topo, cst, x, R_WL, p_WL, S, p_WCm, I_Wo)
    _mass_matrix_fill(topo, S, I_Wo, H)
    no_points = np.zeros((0, 3))
    _rnea_fill(topo, S, I_Wo, v, None, gravity, np.zeros(0, np.int64), no_points, no_points, b)


@kernel
def _mass_matrix_kernel(topo, S, I_Wo):
    nv = S.shape[1]
    H = np.empty((nv, nv))
    _mass_matrix_fill(topo, S, I_Wo, H)
    return H


@kernel
def _rnea_kernel(topo, S, I_Wo, v, vdot, gravity, point_links, point_p_W, point_f_W):
    u = np.empty(S.shape[1])
    _rnea_fill(topo, S, I_Wo, v, vdot, gravity, point_links, point_p_W, point_f_W, u)
    return u


@kernel
def _motion_bias_kernel(topo, S, v):
    L = topo.shape[0]
    V = np.empty((L, 6))
    A = np.empty((L, 6))
    _motion_fill(topo, S, v, None, np.zeros(3), V, A)
    return V, A


@kernel
def _link_jacobians_kernel(mask, S):
    L, nv = mask.shape
    J = np.zeros((L, 6, nv))
    for i in range(L):
        for k in range(nv):
            if mask[i, k] != 0.0:
                for r in range(6):
                    J[i, r, k] = S[r, k]
    return J


@kernel
def _point_jacobians_kernel(mask, S, links, p_W):
    m = links.shape[0]
    nv = S.shape[1]
    J = np.zeros((m, 3, nv))
    for n in range(m):
        if links[n] < 0 or links[n] >= mask.shape[0]:
            raise ValueError("links: link index out of range")
        p0, p1, p2 = p_W[n, 0], p_W[n, 1], p_W[n, 2]
        for k in range(nv):
            if mask[links[n], k] != 0.0:
                # v_p = v_Wo + omega x p = [-[p x] | 1] V (Eq 65): S_lin,k - p x S_ang,k.
                J[n, 0, k] = S[3, k] - (p1 * S[2, k] - p2 * S[1, k])
                J[n, 1, k] = S[4, k] - (p2 * S[0, k] - p0 * S[2, k])
                J[n, 2, k] = S[5, k] - (p0 * S[1, k] - p1 * S[0, k])
    return J


@kernel
def _com_kernel(mass, total_mass, p_WCm):
    out = np.zeros(3)
    for i in range(mass.shape[0]):
        for r in range(3):
            out[r] += mass[i] * p_WCm[i, r]
    for r in range(3):
        out[r] /= total_mass
    return out


@kernel
def _com_jacobian_kernel(mask, mass, total_mass, p_WCm, S):
    L, nv = mask.shape
    J = np.empty((3, nv))
    for k in range(nv):
        # Column k moves the links i with mask_ik = 1, of mass M_k and first moment h_k about
        # Wo; each COM moves by S_lin,k + S_ang,k x p_WCm_i, so
        # M J_com[:, k] = M_k S_lin,k - h_k x S_ang,k.
        M_k, h0, h1, h2 = 0.0, 0.0, 0.0, 0.0
        for i in range(L):
            if mask[i, k] != 0.0:
                M_k += mass[i]
                h0 += mass[i] * p_WCm[i, 0]
                h1 += mass[i] * p_WCm[i, 1]
                h2 += mass[i] * p_WCm[i, 2]
        J[0, k] = (M_k * S[3, k] - (h1 * S[2, k] - h2 * S[1, k])) / total_mass
        J[1, k] = (M_k * S[4, k] - (h2 * S[0, k] - h0 * S[2, k])) / total_mass
        J[2, k] = (M_k * S[5, k] - (h0 * S[1, k] - h1 * S[0, k])) / total_mass
    return J


# ---------------------------------------------------------------------- public functions
def _check_length(name: str, a: np.ndarray, n: int) -> None:
    """Raise ValueError unless a has shape (n,) (the kernels do not check their bounds)."""
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {a.shape}")


def _kinematics_arrays(tree: Tree, x: np.ndarray) -> tuple:
    """Return (R_WL, p_WL, S, p_WCm, I_Wo) at x, filled by the kinematics kernel."""
    _check_length("x", x, tree._nx)
    empty = np.empty
    L, nv = tree._shape
    out = (empty((L, 3, 3)), empty((L, 3)), empty((6, nv)), empty((L, 3)), empty((L, 6, 6)))
    _kinematics_fill(tree._topo, tree._cst, x, *out)
    return out


def forward_kinematics(tree: Tree, p_B: np.ndarray, A_B: np.ndarray, theta: np.ndarray):
    """Return (X_WL (L,4,4), X_WF (L,4,4)): homogeneous link and joint frames in W [m]."""
    x = np.concatenate([np.ravel(p_B), np.ravel(A_B), np.ravel(theta)]).astype(float)
    R_WL, p_WL, *_ = _kinematics_arrays(tree, x)
    X_WL = np.zeros((tree.num_links, 4, 4))
    X_WL[:, :3, :3] = R_WL
    X_WL[:, :3, 3] = p_WL
    X_WL[:, 3, 3] = 1.0
    X_PF = np.zeros_like(X_WL)
    X_PF[:, :3, :3] = tree.R_PF
    X_PF[:, :3, 3] = tree.p_PF
    X_PF[:, 3, 3] = 1.0
    return X_WL, X_WL[np.maximum(tree.parent, 0)] @ X_PF


def kinematics(tree: Tree, x: np.ndarray) -> Kinematics:
    """Return the `Kinematics` of the paper configuration x = [p_B, A_B (row-major), theta]."""
    return Kinematics(*_kinematics_arrays(tree, x), tree.mask, tree.col_link, tree)


def dynamics_terms(
    tree: Tree, x: np.ndarray, v: np.ndarray, gravity: np.ndarray = GRAVITY_W
) -> tuple[Kinematics, np.ndarray, np.ndarray]:
    """Return (kinematics(tree, x), H (6+N, 6+N), b = C v + g (6+N,)) in one kernel call [SI].

    Equal to kinematics, mass_matrix and rnea(kin, v, None, gravity) (no joint damping);
    x (12+N,), v (6+N,) and gravity (3,) [m/s^2] are float arrays (lengths checked only).
    """
    L, nv = tree._shape
    if x.shape != (nv + 6,) or v.shape != (nv,) or gravity.shape != (3,):
        _check_length("x", x, nv + 6)
        _check_length("v", v, nv)
        _check_length("gravity", gravity, 3)
    empty = np.empty
    R_WL, p_WL, S = empty((L, 3, 3)), empty((L, 3)), empty((6, nv))
    p_WCm, I_Wo, H, b = empty((L, 3)), empty((L, 6, 6)), empty((nv, nv)), empty(nv)
    _terms_fill(tree._topo, tree._cst, x, v, gravity, R_WL, p_WL, S, p_WCm, I_Wo, H, b)
    return Kinematics(R_WL, p_WL, S, p_WCm, I_Wo, tree.mask, tree.col_link, tree), H, b


def mass_matrix(kin: Kinematics) -> np.ndarray:
    """Return H (6+N, 6+N) by Newton-Euler with vdot = e_j for all columns [SI]."""
    return _mass_matrix_kernel(kin._topo, kin.S, kin.I_Wo)


def motion_bias(kin: Kinematics, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (V, A0) (L,6) each: link spatial velocities and accelerations at vdot = 0.

    World-origin coordinates, angular first, no gravity (Eqs 52-56 with qdd = 0): A0_i is
    Jdot_i v, the velocity-product part of the link acceleration.
    """
    _check_length("v", v, kin.S.shape[1])
    return _motion_bias_kernel(kin._topo, kin.S, v)


def rnea(
    kin: Kinematics,
    v: np.ndarray,
    vdot: np.ndarray | None,
    gravity: np.ndarray,
    point_links: np.ndarray | None = None,
    point_p_W: np.ndarray | None = None,
    point_f_W: np.ndarray | None = None,
) -> np.ndarray:
    """Return u (6+N,) with H vdot + C v + g = u + K f_ext (Eqs 51-64, no joint damping)."""
    nv = kin.S.shape[1]
    _check_length("v", v, nv)
    if vdot is not None:
        _check_length("vdot", vdot, nv)
    _check_length("gravity", gravity, 3)
    if point_f_W is not None and len(point_f_W):
        point_links = np.asarray(point_links, dtype=np.int64).reshape(-1)
        point_p_W = np.asarray(point_p_W, dtype=float).reshape(-1, 3)
        point_f_W = np.asarray(point_f_W, dtype=float).reshape(-1, 3)
        m = point_links.shape[0]
        if point_p_W.shape[0] != m or point_f_W.shape[0] != m:
            raise ValueError(
                f"point_p_W, point_f_W: expected {m} points (point_links), got "
                f"{point_p_W.shape[0]} and {point_f_W.shape[0]}"
            )
    else:
        point_links, point_p_W, point_f_W = _NO_LINKS, _NO_POINTS, _NO_POINTS
    return _rnea_kernel(
        kin._topo, kin.S, kin.I_Wo, v, vdot, gravity, point_links, point_p_W, point_f_W
    )


def point_jacobians(kin: Kinematics, links: np.ndarray, p_W: np.ndarray) -> np.ndarray:
    """Return J (m,3,6+N): world velocity v_p = J v of world points p_W (m,3) fixed on links."""
    if p_W.shape != (links.shape[0], 3):
        raise ValueError(
            f"p_W: expected shape ({links.shape[0]}, 3) for the links, got {p_W.shape}"
        )
    return _point_jacobians_kernel(kin.mask, kin.S, links, p_W)


def center_of_mass(tree: Tree, kin: Kinematics) -> np.ndarray:
    """Return p_WCm (3,) [m], the whole robot's center of mass in W."""
    return _com_kernel(tree.mass, tree._total_mass, kin.p_WCm)


def com_jacobian(tree: Tree, kin: Kinematics) -> np.ndarray:
    """Return J_com (3, 6+N): the COM velocity in W is J_com v."""
    return _com_jacobian_kernel(kin.mask, tree.mass, tree._total_mass, kin.p_WCm, kin.S)
