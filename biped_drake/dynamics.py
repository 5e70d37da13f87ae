"""Newton-Euler dynamics of a free-floating branching tree of revolute joints (numpy only).

This is the paper's inverse-dynamics recursion (Eqs 51-64, after Luh-Walker-Paul [19] and
Walker-Orin [20]) written in *world-origin* spatial coordinates: every link's velocity,
acceleration, force and inertia is a 6-vector/6x6 matrix expressed in the world frame W
about the world origin Wo, angular part first (Featherstone's Plücker coordinates at Wo).
In these coordinates the link-to-link transforms of Eqs 54-56 and 60-61 are identities, so

  forward pass (Eqs 51-57):  V_i = V_parent + S_i qd_i,
                             A_i = A_parent + S_i qdd_i + (V_i x S_i) qd_i,
  link force (Eqs 58-59):    F_i = I_i A_i + V_i x* (I_i V_i)   (gravity as A_0 = -g, Eq 51),
  backward pass (Eqs 60-61): F_sub_i = F_i + sum_{j in O_i} F_sub_j - (external forces),
  projection (Eqs 62-64):    u_k = S_k . F_sub_k,

and the recursion over the tree becomes sums over an ancestor mask, which vectorizes. The
mass matrix is the paper's "unit accelerations" construction: all 6+N columns
(vdot = e_j, no velocity, no gravity) go through the same forward/backward pass at once.

Generalized velocity (paper, DESIGN): v = [v_B (3), omega_B (3), omega (N)], v_B the velocity
of the base origin in W, omega_B the base angular velocity in W. The base generalized force is
u_B = [f_B; n_B] with n_B the moment about the base origin, in W.

The tree is given as arrays (see `Tree`), extracted once from a MultibodyPlant by
`biped_drake.robot.RobotModel`. Link 0 is the base; links are in topological order.

Speed (this is the simulator's inner loop; the arrays are tiny, so the cost is the number of
numpy calls, not flops). Everything that does not depend on the state is precomputed in
`Tree.__post_init__`, and each step of the recursion is one or two batched numpy calls:

- joint transforms: X_PC(theta) = X_PF Rot(axis, theta) X_MC is affine in (sin, cos)
  (Rodrigues, Eq 49: Rot = I + s [a x] + (1 - c) [a x]^2), so all of them are one batched
  product of [1, s, c] with three precomputed 4x4 matrices per link;
- link poses (the chain 0A_i = 0A_1 1A_2 ... of Fig. 5): a parallel prefix product over the
  tree, ceil(log2(depth + 1)) batched 4x4 products for all links (3 for biped20) instead of
  one per link or per depth;
- joint axes and origins, link COMs: constant vectors in the child link frame, mapped to W by
  the same batched product as the link's pseudo-inertia;
- spatial inertias: the pseudo-inertia P_L = int [p; 1][p; 1]^T dm about the link origin
  transforms as P_W = X_WL P_L X_WL^T, and the spatial inertia about Wo is a fixed linear map
  of P_W (its second moment, first moment m p_WCm and mass);
- the link Jacobians J_i = S masked by the ancestor mask (V_i = J_i v) are computed once per
  `Kinematics` and shared by H and b; the backward pass and projection (Eqs 60-64) are then
  one product J^T F for all columns (H) or for one (b);
- cross products: bilinear, written as a fixed tensor (the spatial [V x] as V @ (6,36), the
  3-vector a x b as (a b^T) @ (9,3)) and one einsum or matmul per batch.

Timings against MultibodyPlant: benchmarks/dynamics.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

GRAVITY_W = np.array([0.0, 0.0, -9.81])  # [m/s^2], default gravity in W


def _levi_civita() -> np.ndarray:
    """Return eps (3,3,3), the permutation symbol: (a x b)_k = eps_ijk a_i b_j."""
    eps = np.zeros((3, 3, 3))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[i, j, k] = 1.0
        eps[j, i, k] = -1.0
    return eps


_EPS = _levi_civita()
_CROSS9 = _EPS.reshape(9, 3)  # a x b = (a_i b_j).ravel() @ _CROSS9, rows i*3 + j


def _crm_basis() -> np.ndarray:
    """Return B (6,36): crm(V) = (V @ B).reshape(6,6) is the spatial motion cross [V x]."""
    out = np.zeros((6, 6, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = 1.0
        w, u = skew(e[:3]), skew(e[3:])
        out[i, :3, :3] = w  # [V x] = [[w x, 0], [v x, w x]]
        out[i, 3:, 3:] = w
        out[i, 3:, :3] = u
    return out.reshape(6, 36)


def _pseudo_to_spatial() -> np.ndarray:
    """Return M (16,36): I_Wo = (P_W.ravel() @ M).reshape(6,6) for a pseudo-inertia P_W (4,4).

    With P_W = [[Sigma, h], [h^T, m]] (Sigma = int p p^T dm about Wo, h = m p_WCm), the
    rotational inertia about Wo is tr(Sigma) I - Sigma and the spatial inertia is
    [[tr(Sigma) I - Sigma, [h x]], [[h x]^T, m I]]. The map is linear; it reads h from the
    last column of P_W.
    """
    M = np.zeros((4, 4, 6, 6))
    for r in range(3):
        for s in range(3):
            M[r, s, :3, :3] -= np.eye(3)[:, [r]] @ np.eye(3)[[s], :]  # -Sigma
        for a in range(3):
            M[r, r, a, a] += 1.0  # tr(Sigma) I
        e = np.zeros(3)
        e[r] = 1.0
        M[r, 3, :3, 3:] = skew(e)  # [h x]
        M[r, 3, 3:, :3] = -skew(e)  # [h x]^T
    for a in range(3):
        M[3, 3, 3 + a, 3 + a] = 1.0  # m I
    return M.reshape(16, 36)


@dataclass(frozen=True)
class Tree:
    """Kinematic tree as arrays; link 0 is the floating base, links in topological order.

    For link i with parent P (i >= 1): X_PL(theta) = X_PF * Rot(axis_F, theta) * X_MC, where
    F is the joint frame on the parent and M the joint frame on the child (coincident at
    theta = 0), C the child link frame. Welded links have q_index == N (a zero angle).
    """

    parent: np.ndarray  # (L,) int, -1 for the base
    q_index: np.ndarray  # (L,) int, joint angle index in theta; N for base and welds
    col: np.ndarray  # (L,) int, velocity column 6 + j of the link's joint; -1 if none
    R_PF: np.ndarray  # (L,3,3)
    p_PF: np.ndarray  # (L,3) [m]
    R_MC: np.ndarray  # (L,3,3)
    p_MC: np.ndarray  # (L,3) [m]
    axis_F: np.ndarray  # (L,3) unit joint axis in F (= M)
    mass: np.ndarray  # (L,) [kg]
    com_L: np.ndarray  # (L,3) [m] COM in the link frame
    I_Lcm: np.ndarray  # (L,3,3) [kg m^2] rotational inertia about the COM, link frame
    damping: np.ndarray  # (N,) [N m s/rad] viscous damping D_i (Eq 62)
    levels: tuple  # tuple of int arrays: links at depth 1, 2, ...
    mask: np.ndarray  # (L, 6+N) float: 1 where column k moves link i (ancestor-or-self)
    col_link: np.ndarray  # (N,) int: the link that joint column 6 + j belongs to (its child)

    def __post_init__(self) -> None:
        L = self.parent.shape[0]
        N = self.damping.shape[0]
        nv = 6 + N
        X_PF = np.zeros((L, 4, 4))
        X_PF[:, :3, :3] = self.R_PF
        X_PF[:, :3, 3] = self.p_PF
        X_PF[:, 3, 3] = 1.0
        X_MC = np.zeros((L, 4, 4))
        X_MC[:, :3, :3] = self.R_MC
        X_MC[:, :3, 3] = self.p_MC
        X_MC[:, 3, 3] = 1.0
        K_axis = skew(self.axis_F)

        # X_PC(theta) = X_PF Rot(axis, theta) X_MC with Rot = I + s K + (1 - c) K^2, K = [a x]
        # (Rodrigues, Eq 49), is B0 + s B1 + c B2 with B0 = X_PF (I + K^2) X_MC,
        # B1 = X_PF K X_MC, B2 = -X_PF K^2 X_MC: one batched product of [1, s, c] per link
        # with three constant 4x4 matrices. Base, welds and an extra identity element L (see
        # the scan below) have B1 = B2 = 0.
        K4 = np.zeros((L, 4, 4))
        K4[:, :3, :3] = K_axis
        is_joint = np.zeros(L, dtype=bool)
        is_joint[self.col_link] = True
        K4[~is_joint] = 0.0
        K4sq = K4 @ K4
        B = np.zeros((L + 1, 3, 4, 4))
        B[:L, 0] = X_PF @ (np.eye(4) + K4sq) @ X_MC
        B[:L, 1] = X_PF @ K4 @ X_MC
        B[:L, 2] = -(X_PF @ K4sq @ X_MC)
        B[0, 0] = np.eye(4)  # the base: overwritten by X_WB = [A_B, p_B]
        B[L, 0] = np.eye(4)
        # The angle of each element, as an index into x (base, welds, identity: any entry of
        # x, here A_B[0, 0]; their B1 = B2 = 0).
        x_index = np.full(L + 1, 3, dtype=int)
        x_index[self.col_link] = 12 + np.arange(N)
        coef0 = np.zeros((L + 1, 3))
        coef0[:, 0] = 1.0
        # Link poses by a parallel prefix product over the tree (pointer jumping): element i
        # holds the transform from ancestor anc_i to i; each round composes it with the one of
        # anc_i and jumps anc_i to anc_anc_i, so ceil(log2(depth + 1)) rounds give X_WL for
        # all links. Element L is the identity (the "ancestor" of the base and of finished
        # links).
        anc = np.append(self.parent, L).astype(int)
        anc[0] = L
        scan = []
        while np.any(anc[:L] != L):
            scan.append(anc.copy())
            anc = anc[anc]

        # Constant columns in each link frame, mapped to W by X_WL at once: the pseudo-inertia
        # P_L = [[Sigma_L, m c], [m c^T, m]] (Sigma_L = int p p^T dm about the link origin,
        # = m c c^T + tr(I_cm)/2 I - I_cm), the COM, the joint axis and the joint origin (the
        # axis is fixed in the child frame: Rot(a, theta) a = a; F and M share the origin).
        R_CM = self.R_MC.transpose(0, 2, 1)
        tr = np.trace(self.I_Lcm, axis1=1, axis2=2)
        m = self.mass
        C_L = np.zeros((L, 4, 7))
        C_L[:, :3, :3] = (
            m[:, None, None] * self.com_L[:, :, None] * self.com_L[:, None, :]
            + 0.5 * tr[:, None, None] * np.eye(3)
            - self.I_Lcm
        )
        C_L[:, :3, 3] = m[:, None] * self.com_L
        C_L[:, 3, :3] = m[:, None] * self.com_L
        C_L[:, 3, 3] = m
        C_L[:, :3, 4] = self.com_L
        C_L[:, 3, 4] = 1.0
        C_L[:, :3, 5] = (R_CM @ self.axis_F[:, :, None])[:, :, 0]  # axis in C
        C_L[:, :3, 6] = -(R_CM @ self.p_MC[:, :, None])[:, :, 0]  # p_CMo = joint origin in C
        C_L[:, 3, 6] = 1.0

        S0 = np.zeros((6, nv))
        S0[3:, 0:3] = np.eye(3)
        S0[0:3, 3:6] = np.eye(3)
        # Link whose velocity V enters (V x S_k) qd_k for the columns k >= 3: the base for the
        # base rotation (this gives the base's [0; v_B x omega_B]), else the joint's child
        # link; the base translation columns have none (their term is zero).
        a_index = np.concatenate([[0] * 3, self.col_link]).astype(int)
        cache = {
            "_X_PF": X_PF,
            "_parent0": np.maximum(self.parent, 0),
            "_B": B.reshape(L + 1, 3, 16),
            "_coef0": coef0,
            "_x_index": x_index,
            "_scan": tuple(scan),
            "_C_L": C_L,
            "_S0": S0,
            "_mask6": np.repeat(self.mask[:, None, :], 6, axis=1),  # (L,6,nv)
            "_mask3": self.mask[:, 3:].copy(),  # (L,nv-3): the columns k >= 3
            "_a_index": a_index,
            "_flat_skew_pB": np.array([3, 3, 4, 4, 5, 5]) * nv + np.array([4, 5, 3, 5, 3, 4]),
        }
        for k, val in cache.items():
            object.__setattr__(self, k, val)

    @property
    def num_links(self) -> int:
        """Number of links L (the base included)."""
        return int(self.parent.shape[0])

    @property
    def num_joints(self) -> int:
        """Number of revolute joints N."""
        return int(self.damping.shape[0])

    @property
    def num_velocities(self) -> int:
        """Size 6 + N of the paper's velocity v."""
        return 6 + self.num_joints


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
        mask6 = self.tree._mask6 if self.tree is not None else self.mask[:, None, :]
        return mask6 * self.S  # column k of link i: S_k if joint k moves link i (Eq 54)


def skew(a: np.ndarray) -> np.ndarray:
    """Return [a x], the cross-product matrices of a (..., 3) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    out = np.zeros(a.shape[:-1] + (3, 3))
    out[..., 0, 1] = -a[..., 2]
    out[..., 0, 2] = a[..., 1]
    out[..., 1, 0] = a[..., 2]
    out[..., 1, 2] = -a[..., 0]
    out[..., 2, 0] = -a[..., 1]
    out[..., 2, 1] = a[..., 0]
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return a x b over the last axis (..., 3); several times faster than np.cross here."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return a x b for rows a, b (n, 3): the bilinear map as one outer product and matmul."""
    return (a[:, :, None] * b[:, None, :]).reshape(a.shape[0], 9) @ _CROSS9


_CRM = _crm_basis()
_P_TO_I = _pseudo_to_spatial()
# G_p = [-[p x] | I] (3,6) of a point p: (p @ _P_TO_G).reshape(3, 6) + _G0, -[p x]_ab = eps_abc p_c.
_P_TO_G = np.zeros((3, 3, 6))
_P_TO_G[:, :, :3] = _EPS.transpose(2, 0, 1)
_P_TO_G = _P_TO_G.reshape(3, 18)
_G0 = np.concatenate([np.zeros((3, 3)), np.eye(3)], axis=1)


def axis_angle_rotations(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Return rotation matrices (n,3,3) about unit axes (n,3) by angles (n,) [rad] (Rodrigues)."""
    c = np.cos(angles)[:, None, None]
    s = np.sin(angles)[:, None, None]
    aaT = axes[:, :, None] * axes[:, None, :]
    return c * np.eye(3) + s * skew(axes) + (1.0 - c) * aaT


def rodrigues(w: np.ndarray) -> np.ndarray:
    """Return T(w) = exp([w x]) (3,3), the rotation by |w| [rad] about w (Eq 49)."""
    psi = float(np.sqrt(w @ w))
    if psi < 1e-300:
        return np.eye(3)
    r = w / psi
    return axis_angle_rotations(r[None, :], np.array([psi]))[0]


def _link_poses(tree: Tree, x: np.ndarray) -> np.ndarray:
    """Return X_WL (L,4,4): homogeneous link poses in W [m] at x = [p_B, A_B, theta]."""
    L = tree.parent.shape[0]
    th = x.take(tree._x_index)
    coef = tree._coef0.copy()  # [1, sin, cos] per element
    np.sin(th, out=coef[:, 1])
    np.cos(th, out=coef[:, 2])
    # All parent-to-child transforms X_PC = X_PF Rot(axis, theta) X_MC (Eqs 49-50) at once.
    T = (coef[:, None, :] @ tree._B).reshape(L + 1, 4, 4)
    T[0, :3, :3] = x[3:12].reshape(3, 3)  # 0A_1 = A_B
    T[0, :3, 3] = x[0:3]
    # 0A_i = 0A_1 1A_2 ... (Fig. 5), as a parallel prefix product over the tree.
    for anc in tree._scan:
        T = T.take(anc, axis=0) @ T
    return T[:L]


def forward_kinematics(tree: Tree, p_B: np.ndarray, A_B: np.ndarray, theta: np.ndarray):
    """Return (X_WL (L,4,4), X_WF (L,4,4)): homogeneous link and joint frames in W [m]."""
    x = np.concatenate([np.ravel(p_B), np.ravel(A_B), np.ravel(theta)]).astype(float)
    X_WL = _link_poses(tree, x)
    return X_WL, X_WL[tree._parent0] @ tree._X_PF


def spatial_inertias(R_WL: np.ndarray, p_WCm: np.ndarray, tree: Tree) -> np.ndarray:
    """Return the links' spatial inertias about Wo in W (L,6,6), angular rows first."""
    m = tree.mass
    I_Wcm = R_WL @ tree.I_Lcm @ R_WL.transpose(0, 2, 1)
    C = skew(p_WCm)
    mC = m[:, None, None] * C
    out = np.empty((tree.num_links, 6, 6))
    out[:, :3, :3] = I_Wcm - mC @ C  # I_cm + m [c]x [c]x^T
    out[:, :3, 3:] = mC
    out[:, 3:, :3] = -mC  # m [c]x^T
    out[:, 3:, 3:] = m[:, None, None] * np.eye(3)
    return out


def kinematics(tree: Tree, x: np.ndarray) -> Kinematics:
    """Return the `Kinematics` of the paper configuration x = [p_B, A_B (row-major), theta]."""
    L = tree.parent.shape[0]
    p_B = x[0:3]
    X_WL = _link_poses(tree, x)
    # Constant link-frame columns in W: [X P_L | p_WCm | z_W | p_WJ] (homogeneous).
    Y = X_WL @ tree._C_L  # (L,4,7)
    P_W = Y[:, :, :4] @ X_WL.transpose(0, 2, 1).copy()  # pseudo-inertias about Wo, in W
    I_Wo = (P_W.reshape(L, 16) @ _P_TO_I).reshape(L, 6, 6)  # spatial inertias (Eqs 58-59)
    S = tree._S0.copy()
    # Base columns: V_B = [omega_B; v_B + p_B x omega_B] (world origin): S[3:, 3:6] = [p_B x].
    px, py, pz = p_B.tolist()
    S.flat[tree._flat_skew_pB] = (-pz, py, pz, -px, -py, px)
    if tree.col_link.shape[0]:
        Yj = Y.take(tree.col_link, axis=0)
        z_W = Yj[:, :3, 5]
        S[0:3, 6:] = z_W.T
        S[3:, 6:] = _cross_rows(Yj[:, :3, 6], z_W).T  # velocity of the point at Wo: p x z
    return Kinematics(
        R_WL=X_WL[:, :3, :3],
        p_WL=X_WL[:, :3, 3],
        S=S,
        p_WCm=Y[:, :3, 4],
        I_Wo=I_Wo,
        mask=tree.mask,
        col_link=tree.col_link,
        tree=tree,
    )


def mass_matrix(kin: Kinematics) -> np.ndarray:
    """Return H (6+N, 6+N) by Newton-Euler with vdot = e_j for all columns at once [SI]."""
    L, nv = kin.mask.shape
    J = kin.link_jacobians  # (L,6,nv): column j is A_i for vdot = e_j (Eqs 51-56)
    F = kin.I_Wo @ J  # (L,6,nv): link forces (Eqs 57-59), no velocity terms
    # Backward pass and projection (Eqs 60-64) in one product: H_kj = S_k . F_sub_k(e_j)
    # = sum_i mask_ik S_k . F_i(e_j) = sum_i J_i[:, k] . F_i[:, j], i.e. H = J^T F over the
    # stacked 6L rows.
    return J.reshape(6 * L, nv).T @ F.reshape(6 * L, nv)


def _motion_constants(kin: Kinematics):
    """Return (mask columns k >= 3, link index of the velocity in (V x S_k) for k >= 3)."""
    tree = kin.tree
    if tree is not None:
        return tree._mask3, tree._a_index
    return kin.mask[:, 3:], np.concatenate([[0] * 3, kin.col_link]).astype(int)


def motion_bias(kin: Kinematics, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return (V, A0) (L,6) each: link spatial velocities and accelerations at vdot = 0.

    World-origin coordinates, angular first, no gravity (Eqs 52-56 with qdd = 0): A0_i is
    Jdot_i v, the velocity-product part of the link acceleration.
    """
    L, nv = kin.mask.shape
    mask3, a_index = _motion_constants(kin)
    Jf = kin.link_jacobians.reshape(6 * L, nv)
    V = (Jf @ v).reshape(L, 6)
    crm = (V @ _CRM).reshape(L, 6, 6)
    c = np.einsum("kij,jk->ki", crm.take(a_index, axis=0), kin.S[:, 3:] * v[3:])
    return V, mask3 @ c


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
    L, nv = kin.mask.shape
    mask3, a_index = _motion_constants(kin)
    Jf = kin.link_jacobians.reshape(6 * L, nv)
    VA = np.empty((L, 6, 2))  # link spatial velocities and accelerations, side by side
    V = VA[:, :, 0]
    np.matmul(Jf, v, out=V.reshape(6 * L))  # V_i = sum_k mask_ik S_k qd_k (Eqs 52, 54)
    crm = (V @ _CRM).reshape(L, 6, 6)  # [V_i x] per link
    # Velocity-product accelerations (V_i x S_i) qd_i of the columns k >= 3 (Eqs 55-56); the
    # base rotation columns, with V_B, give the base's [0; v_B x omega_B].
    c = np.einsum("kij,jk->ki", crm.take(a_index, axis=0), kin.S[:, 3:] * v[3:])
    c[0, 3:] -= gravity  # Eq 51: gravity as an upward acceleration of the base
    A = VA[:, :, 1]
    np.matmul(mask3, c, out=A)  # A_i = sum_k mask_ik c_k (+ J_i vdot below)
    if vdot is not None:
        A += (Jf @ vdot).reshape(L, 6)
    IVA = kin.I_Wo @ VA  # (L,6,2): momenta I V and I A
    # F = I A + V x* (I V), with [V x*] = -[V x]^T (Eqs 57-59).
    F = IVA[:, :, 1] - np.einsum("lji,lj->li", crm, IVA[:, :, 0])
    if point_f_W is not None and len(point_f_W):
        point_p_W = np.asarray(point_p_W, dtype=float).reshape(-1, 3)
        point_f_W = np.asarray(point_f_W, dtype=float).reshape(-1, 3)
        f_sp = np.concatenate([_cross_rows(point_p_W, point_f_W), point_f_W], axis=1)
        np.subtract.at(F, point_links, f_sp)  # Eqs 60-61: external forces on the links
    # Backward pass and projection (Eqs 60-64): u_k = S_k . sum_i mask_ik F_i = J^T F.
    return F.reshape(6 * L) @ Jf


def point_jacobians(kin: Kinematics, links: np.ndarray, p_W: np.ndarray) -> np.ndarray:
    """Return J (m,3,6+N): world velocity v_p = J v of world points p_W (m,3) fixed on links."""
    m = p_W.shape[0]
    # v_p = v_Wo + omega x p = [-[p x] | I] V (Eq 65), V = S v over the columns that move the
    # link: J = G_p S masked, with G_p = [-[p x] | I] affine in p (one product for all points).
    G = (p_W @ _P_TO_G).reshape(m, 3, 6) + _G0
    return (G @ kin.S) * kin.mask.take(links, axis=0)[:, None, :]


def center_of_mass(tree: Tree, kin: Kinematics) -> np.ndarray:
    """Return p_WCm (3,) [m], the whole robot's center of mass in W."""
    return tree.mass @ kin.p_WCm / tree.mass.sum()


def com_jacobian(tree: Tree, kin: Kinematics) -> np.ndarray:
    """Return J_com (3, 6+N): the COM velocity in W is J_com v."""
    m = tree.mass
    # Column k moves the links i with mask_ik = 1, of mass M_k and first moment h_k about Wo;
    # each COM moves by S_lin,k + S_ang,k x p_WCm_i, so M J_com[:, k] = M_k S_lin,k - h_k x S_ang,k.
    M_k = m @ kin.mask
    h = kin.mask.T @ (m[:, None] * kin.p_WCm)  # (nv,3)
    return (kin.S[3:] * M_k - _cross_rows(h, kin.S[:3].T).T) / m.sum()
