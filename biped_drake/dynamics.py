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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY_W = np.array([0.0, 0.0, -9.81])  # [m/s^2], default gravity in W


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
        X_PF = np.zeros((L, 4, 4))
        X_PF[:, :3, :3] = self.R_PF
        X_PF[:, :3, 3] = self.p_PF
        X_PF[:, 3, 3] = 1.0
        X_MC = np.zeros((L, 4, 4))
        X_MC[:, :3, :3] = self.R_MC
        X_MC[:, :3, 3] = self.p_MC
        X_MC[:, 3, 3] = 1.0
        cache = {
            "_X_PF": X_PF,
            "_X_MC": X_MC,
            "_eye3": np.eye(3),
            "_K_axis": skew(self.axis_F),
            "_aaT": self.axis_F[:, :, None] * self.axis_F[:, None, :],
            "_level_pairs": tuple((idx, self.parent[idx]) for idx in self.levels),
            "_parent0": np.maximum(self.parent, 0),
            "_trivial_MC": bool(np.allclose(X_MC, np.eye(4), rtol=0.0, atol=0.0)),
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


def forward_kinematics(tree: Tree, p_B: np.ndarray, A_B: np.ndarray, theta: np.ndarray):
    """Return (X_WL (L,4,4), X_WF (L,4,4)): homogeneous link and joint frames in W [m]."""
    L = tree.num_links
    theta_ext = np.append(theta, 0.0)  # index N: welded links
    th = theta_ext[tree.q_index]
    c = np.cos(th)[:, None, None]
    s = np.sin(th)[:, None, None]
    R_FM = c * tree._eye3 + s * tree._K_axis + (1.0 - c) * tree._aaT  # Rodrigues, all joints
    # Parent-to-child transforms of all links at once: X_PC = X_PF Rot(axis, theta) X_MC.
    X_PC = tree._X_PF.copy()
    if tree._trivial_MC:
        X_PC[:, :3, :3] = tree.R_PF @ R_FM
    else:
        X_FM = np.zeros((L, 4, 4))
        X_FM[:, :3, :3] = R_FM
        X_FM[:, 3, 3] = 1.0
        X_PC = X_PC @ X_FM @ tree._X_MC
    X_WL = np.empty((L, 4, 4))
    X_WL[0] = 0.0
    X_WL[0, :3, :3] = A_B
    X_WL[0, :3, 3] = p_B
    X_WL[0, 3, 3] = 1.0
    for idx, par in tree._level_pairs:
        X_WL[idx] = X_WL[par] @ X_PC[idx]
    X_WF = X_WL[tree._parent0] @ tree._X_PF
    return X_WL, X_WF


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
    p_B = x[0:3]
    X_WL, X_WF = forward_kinematics(tree, p_B, x[3:12].reshape(3, 3), x[12:])
    R_WL = X_WL[:, :3, :3]
    p_WL = X_WL[:, :3, 3]
    S = np.zeros((6, tree.num_velocities))
    # Base columns: V_B = [omega_B; v_B + p_B x omega_B] (world origin).
    S[3:, 0:3] = np.eye(3)
    S[0:3, 3:6] = np.eye(3)
    S[3:, 3:6] = skew(p_B)
    if tree.num_joints:
        jl = tree.col_link
        z_W = (X_WF[jl, :3, :3] @ tree.axis_F[jl][:, :, None])[:, :, 0]
        S[0:3, 6:] = z_W.T
        S[3:, 6:] = cross(X_WF[jl, :3, 3], z_W).T  # velocity of the point at Wo: p x z
    p_WCm = p_WL + (R_WL @ tree.com_L[:, :, None])[:, :, 0]
    I_Wo = spatial_inertias(R_WL, p_WCm, tree)
    return Kinematics(
        R_WL=R_WL, p_WL=p_WL, S=S, p_WCm=p_WCm, I_Wo=I_Wo, mask=tree.mask, col_link=tree.col_link
    )


def _cross_motion(V: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Return V x m for spatial motion vectors (n, 6) (angular first)."""
    a = np.concatenate([V[:, :3], V[:, :3], V[:, 3:]])
    b = np.concatenate([m[:, :3], m[:, 3:], m[:, :3]])
    c = cross(a, b)
    n = V.shape[0]
    return np.concatenate([c[:n], c[n : 2 * n] + c[2 * n :]], axis=1)


def _cross_force(V: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Return V x* f for spatial motions V and spatial forces f (n, 6) (moment first)."""
    a = np.concatenate([V[:, :3], V[:, 3:], V[:, :3]])
    b = np.concatenate([f[:, :3], f[:, 3:], f[:, 3:]])
    c = cross(a, b)
    n = V.shape[0]
    return np.concatenate([c[:n] + c[n : 2 * n], c[2 * n :]], axis=1)


def mass_matrix(kin: Kinematics) -> np.ndarray:
    """Return H (6+N, 6+N) by Newton-Euler with vdot = e_j for all columns at once [SI]."""
    S, mask = kin.S, kin.mask
    L, nv = mask.shape
    J = mask[:, None, :] * S[None, :, :]  # (L,6,nv): A_i for vdot = e_j (Eqs 51-56)
    F = kin.I_Wo @ J  # (L,6,nv): link forces (Eqs 57-59), no velocity terms
    F_sub = (mask.T @ F.reshape(L, 6 * nv)).reshape(nv, 6, nv)  # backward pass (Eqs 60-61)
    return np.einsum("ak,kab->kb", S, F_sub)  # projection (Eqs 62-64)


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
    S, mask = kin.S, kin.mask
    Sv = S * v  # (6,nv): columns S_k qd_k
    V = mask @ Sv.T  # (L,6) link spatial velocities
    nv = v.shape[0]
    # Velocity-product accelerations (V_i x S_i) qd_i per column; base: [0; v_B x omega_B].
    c = np.zeros((nv, 6))
    c[0, 3:] = cross(v[0:3], v[3:6])
    if nv > 6:
        c[6:] = _cross_motion(V[kin.col_link], Sv[:, 6:].T)
    A = mask @ c
    if vdot is not None:
        A += mask @ (S * vdot).T
    A[:, 3:] -= gravity  # Eq 51: gravity as an upward acceleration of the base
    IVA = kin.I_Wo @ np.stack([V, A], axis=2)  # (L,6,2)
    F = IVA[:, :, 1] + _cross_force(V, IVA[:, :, 0])
    if point_f_W is not None and len(point_f_W):
        f_sp = np.concatenate([cross(point_p_W, point_f_W), point_f_W], axis=1)
        np.subtract.at(F, point_links, f_sp)  # Eqs 60-61: external forces on the links
    F_sub = mask.T @ F  # (nv,6)
    return (S * F_sub.T).sum(axis=0)


def point_jacobians(kin: Kinematics, links: np.ndarray, p_W: np.ndarray) -> np.ndarray:
    """Return J (m,3,6+N): world velocity v_p = J v of world points p_W (m,3) fixed on links."""
    S_ang = kin.S[:3]  # (3,nv)
    S_lin = kin.S[3:]
    # v_p = v_Wo + omega x p  ->  J = S_lin - p x S_ang (column-wise cross product).
    pxS = cross(p_W[:, None, :], S_ang.T[None, :, :])  # (m,nv,3)
    J = S_lin[None, :, :] - pxS.transpose(0, 2, 1)
    return J * kin.mask[links][:, None, :]


def center_of_mass(tree: Tree, kin: Kinematics) -> np.ndarray:
    """Return p_WCm (3,) [m], the whole robot's center of mass in W."""
    return tree.mass @ kin.p_WCm / tree.mass.sum()


def com_jacobian(tree: Tree, kin: Kinematics) -> np.ndarray:
    """Return J_com (3, 6+N): the COM velocity in W is J_com v."""
    links = np.arange(tree.num_links)
    J = point_jacobians(kin, links, kin.p_WCm)
    return np.tensordot(tree.mass, J, axes=1) / tree.mass.sum()
