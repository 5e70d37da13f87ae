"""The kinematic tree as arrays (`Tree`), with the per-link constants the dynamics kernels use.

Link 0 is the floating base; links are in topological order. For link i with parent P:
X_PL(theta) = X_PF * Rot(axis_F, theta) * X_MC (F: the joint frame on the parent, M on the
child, coincident at theta = 0; C: the child link frame). `Tree.__post_init__` packs what
does not depend on the state: the topology (parent, velocity column of each link) and the
joint transform as B0 + sin(theta) B1 + cos(theta) B2 (Rodrigues, Eq 49), the joint axis,
the mass properties. `spatial_inertias`: the links' spatial inertias about Wo in W.

Imports: numpy, biped_drake.rotation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from biped_drake.rotation import skew

__all__ = ["ParsedTree", "Tree", "spatial_inertias", "tree_from_plant"]

SUPPORTED_JOINTS = ("revolute", "weld")

# Columns of Tree._cst, the per-link constants of the kernels (3x3 blocks row-major):
# the joint transform X_PL(theta) = [R0 + s R1 + c R2, t0 + s t1 + c t2] (s, c of theta),
# the joint axis in the parent frame (R_PF a) and the joint origin p_PF, the mass, the COM
# in the link frame and the rotational inertia about the COM in the link frame.
CST_R0, CST_R1, CST_R2, CST_T0, CST_T1, CST_T2 = 0, 9, 18, 27, 30, 33
CST_AXIS_P, CST_P_PF, CST_MASS, CST_COM, CST_ICM = 36, 39, 42, 43, 46
CST_NCST = 55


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
        # Topology for the kernels: parent (-1 for the base), velocity column (-1: none).
        col = np.full(L, -1, dtype=np.int64)
        col[self.col_link] = 6 + np.arange(self.col_link.shape[0])
        topo = np.stack([np.asarray(self.parent, dtype=np.int64), col], axis=1)
        topo[0, 0] = -1

        X_PF = np.zeros((L, 4, 4))
        X_PF[:, :3, :3] = self.R_PF
        X_PF[:, :3, 3] = self.p_PF
        X_PF[:, 3, 3] = 1.0
        X_MC = np.zeros((L, 4, 4))
        X_MC[:, :3, :3] = self.R_MC
        X_MC[:, :3, 3] = self.p_MC
        X_MC[:, 3, 3] = 1.0
        # X_PC(theta) = X_PF Rot(axis, theta) X_MC with Rot = I + s K + (1 - c) K^2, K = [a x]
        # (Rodrigues, Eq 49), is B0 + s B1 + c B2 with B0 = X_PF (I + K^2) X_MC,
        # B1 = X_PF K X_MC, B2 = -X_PF K^2 X_MC. Base and welds have K = 0.
        K4 = np.zeros((L, 4, 4))
        K4[:, :3, :3] = skew(self.axis_F)
        K4[col < 0] = 0.0
        K4sq = K4 @ K4
        B = np.stack(
            [X_PF @ (np.eye(4) + K4sq) @ X_MC, X_PF @ K4 @ X_MC, -(X_PF @ K4sq @ X_MC)], axis=1
        )
        cst = np.zeros((L, CST_NCST))
        for n, (r, t) in enumerate(((CST_R0, CST_T0), (CST_R1, CST_T1), (CST_R2, CST_T2))):
            cst[:, r : r + 9] = B[:, n, :3, :3].reshape(L, 9)
            cst[:, t : t + 3] = B[:, n, :3, 3]
        # The joint axis is fixed by its own rotation, so in W it is R_WP R_PF a.
        cst[:, CST_AXIS_P : CST_AXIS_P + 3] = np.einsum("lij,lj->li", self.R_PF, self.axis_F)
        cst[:, CST_P_PF : CST_P_PF + 3] = self.p_PF
        cst[:, CST_MASS] = self.mass
        cst[:, CST_COM : CST_COM + 3] = self.com_L
        cst[:, CST_ICM : CST_ICM + 9] = self.I_Lcm.reshape(L, 9)
        for k, val in {
            "_topo": topo,
            "_cst": cst,
            "_total_mass": float(self.mass.sum()),
            "_shape": (L, 6 + self.damping.shape[0]),  # (L, nv)
            "_nx": 12 + self.damping.shape[0],
        }.items():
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


def topology_from_mask(mask: np.ndarray, col_link: np.ndarray) -> np.ndarray:
    """Return (L,2) [parent, column] of a tree known only by its ancestor mask.

    The parent's columns are the link's own minus its joint column; any link with those
    columns (the first in topological order) has the parent's velocity, and column k is
    removed only at its own link, so the subtree sums of the backward pass are unchanged.
    """
    L = mask.shape[0]
    topo = np.full((L, 2), -1, dtype=np.int64)
    topo[col_link, 1] = 6 + np.arange(col_link.shape[0])
    for i in range(1, L):
        target = mask[i].copy()
        if topo[i, 1] >= 0:
            target[topo[i, 1]] = 0.0
        topo[i, 0] = int(np.nonzero((mask[:i] == target).all(axis=1))[0][0])
    return topo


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


# ---------------------------------------------------------------- extraction from a plant
@dataclass
class ParsedTree:
    """What `tree_from_plant` reads: the Tree and the plant objects it was built from."""

    tree: Tree
    order: list  # (body, joint or None, parent link) per link, in tree order
    revolute: list  # the revolute joints, in theta order
    floating: object  # the floating base joint
    joint_names: list = field(default_factory=list)
    link_names: list = field(default_factory=list)
    joint_lower: np.ndarray | None = None  # (N,) [rad]
    joint_upper: np.ndarray | None = None  # (N,) [rad]


def _floating_tree(plant, src: str):
    """Return (base body, {parent body index: child joints}, floating joint); raise ValueError
    unless the plant is one floating tree of revolute and fixed joints."""
    bases = list(plant.GetFloatingBaseBodies())
    if len(bases) != 1:
        raise ValueError(
            f"{src}: a single floating tree is required, found {len(bases)} floating bodies"
        )
    base = plant.get_body(bases[0])
    children: dict[int, list] = {}
    floating = None
    for ji in plant.GetJointIndices():
        joint = plant.get_joint(ji)
        if joint.parent_body().index() == plant.world_body().index():
            if joint.child_body().index() == base.index() and joint.num_velocities() == 6:
                floating = joint
                continue
            raise ValueError(f"{src}: joint {joint.name()!r} attaches a body to the world")
        if joint.type_name() not in SUPPORTED_JOINTS:
            raise ValueError(
                f"{src}: unsupported joint type {joint.type_name()!r} of joint "
                f"{joint.name()!r} (only revolute and fixed joints)"
            )
        children.setdefault(int(joint.parent_body().index()), []).append(joint)
    if floating is None:
        raise ValueError(f"{src}: no floating base joint found")
    return base, children, floating


def _link_order(base, children) -> list:
    """Return [(body, joint or None, parent link)] in DFS preorder, children in joint-index
    order (the paper's Fig. 4 / Table 1 numbering)."""
    order = []
    stack = [(base, None, -1)]
    while stack:
        body, joint, parent = stack.pop()
        me = len(order)
        order.append((body, joint, parent))
        for child_joint in reversed(children.get(int(body.index()), [])):
            stack.append((child_joint.child_body(), child_joint, me))
    return order


def _mass_properties(body, src: str):
    """Return (mass [kg], COM in the link frame [m], inertia about the COM [kg m^2])."""
    M = body.default_spatial_inertia()
    m = float(M.get_mass())
    if not np.isfinite(m) or m <= 0.0:
        raise ValueError(f"{src}: link {body.name()!r} has non-positive mass {m}")
    p_Lcm = np.array(M.get_com())
    I_cm = M.Shift(p_Lcm).CalcRotationalInertia().CopyToFullMatrix3()
    eig = np.linalg.eigvalsh(I_cm)
    if not np.all(np.isfinite(eig)) or eig.min() <= 0.0:
        raise ValueError(
            f"{src}: link {body.name()!r} has a non-positive-definite inertia "
            f"(principal moments {eig.tolist()})"
        )
    return m, p_Lcm, I_cm


def _ancestor_mask(parent: np.ndarray, col: np.ndarray, nv: int) -> np.ndarray:
    """Return (L, nv): 1 where velocity column k moves link i (the base columns move all)."""
    L = parent.shape[0]
    mask = np.zeros((L, nv))
    mask[:, :6] = 1.0
    for i in range(1, L):
        a = i
        while a > 0:
            if col[a] >= 0:
                mask[i, col[a]] = 1.0
            a = parent[a]
    return mask


def tree_from_plant(plant, src: str) -> ParsedTree:
    """Return the ParsedTree of a finalized MultibodyPlant holding one floating tree; src
    (the model file) names it in errors. Revolute joints in joint-index order define theta."""
    base, children, floating = _floating_tree(plant, src)
    revolute = [
        plant.get_joint(ji)
        for ji in plant.GetJointIndices()
        if plant.get_joint(ji).type_name() == "revolute"
    ]
    N = len(revolute)
    theta_of_joint = {int(j.index()): k for k, j in enumerate(revolute)}
    order = _link_order(base, children)
    L = len(order)
    a = {  # the Tree's arrays, filled per link below
        "parent": np.array([p for _, _, p in order], dtype=int),
        "q_index": np.full(L, N, dtype=int), "col": np.full(L, -1, dtype=int),
        "R_PF": np.tile(np.eye(3), (L, 1, 1)), "p_PF": np.zeros((L, 3)),
        "R_MC": np.tile(np.eye(3), (L, 1, 1)), "p_MC": np.zeros((L, 3)),
        "axis_F": np.tile([0.0, 0.0, 1.0], (L, 1)), "mass": np.zeros(L),
        "com_L": np.zeros((L, 3)), "I_Lcm": np.zeros((L, 3, 3)), "damping": np.zeros(N),
        "col_link": np.zeros(N, dtype=int),
    }  # fmt: skip
    lower, upper = np.zeros(N), np.zeros(N)
    for i, (body, joint, _) in enumerate(order):
        a["mass"][i], a["com_L"][i], a["I_Lcm"][i] = _mass_properties(body, src)
        if joint is None:
            continue
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_MC = joint.frame_on_child().GetFixedPoseInBodyFrame().inverse()
        a["R_PF"][i], a["p_PF"][i] = X_PF.rotation().matrix(), X_PF.translation()
        a["R_MC"][i], a["p_MC"][i] = X_MC.rotation().matrix(), X_MC.translation()
        if joint.type_name() == "revolute":
            k = theta_of_joint[int(joint.index())]
            a["q_index"][i], a["col"][i], a["col_link"][k] = k, 6 + k, i
            a["axis_F"][i] = np.asarray(joint.revolute_axis())
            a["damping"][k] = float(joint.default_damping())
            lower[k] = float(joint.position_lower_limits()[0])
            upper[k] = float(joint.position_upper_limits()[0])
    depth = np.zeros(L, dtype=int)
    for i in range(1, L):
        depth[i] = depth[a["parent"][i]] + 1
    levels = tuple(np.nonzero(depth == d)[0] for d in range(1, depth.max() + 1 if L > 1 else 1))
    mask = _ancestor_mask(a["parent"], a["col"], 6 + N)
    tree = Tree(levels=levels, mask=mask, **a)
    return ParsedTree(
        tree, order, revolute, floating, [j.name() for j in revolute],
        [b.name() for b, _, _ in order], lower, upper,
    )  # fmt: skip
