"""RobotModel: a model file -> MultibodyPlant -> the kinematic tree as numpy arrays.

The model file is the single source of truth: the tree (parents, joint frames and axes,
masses, COMs, inertias, damping) and the contact points (vertices of collision boxes, bottoms
of collision spheres; DESIGN "Contact points") are read once from a `MultibodyPlant` parsed
from it. Conversion between the paper's coordinates and Drake's lives here, in one place:

  paper  x = [p_B (3), A_B (3x3 row-major), theta (N)],  v = [v_B, omega_B, omega]
  Drake  q = [qw qx qy qz, p_WB, joints],                 v = [w_WB, v_WB, joints]
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Capsule, Cylinder, SceneGraph, Sphere
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from biped_drake.model import collide, dynamics
from biped_drake.model.dynamics import GRAVITY_W, Kinematics
from biped_drake.model.probes import flat_fall_signals, lowest_probe_points, tilt_deg_of
from biped_drake.model.terrain.base import Flat
from biped_drake.model.tree import tree_from_plant
from biped_drake.rotation import quaternion_from_rotation, rotation_from_quaternion

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Foot:
    """A contact body with a collision box: its sole (bottom face) in the link frame."""

    name: str  # link name
    link: int  # link index in the tree
    center_L: np.ndarray  # (3,) [m] sole center p_LSo in the link frame
    R_LS: np.ndarray  # (3,3) sole frame S: z out of the sole (up), x along the length
    half_length: float  # d_x [m] (Eq 21)
    half_width: float  # d_y [m] (Eq 20)
    half_height: float = 0.0  # [m] the box's half extent along the sole normal (S z)


def _drake_reason(err: Exception) -> str:
    """Return the first line of a Drake error without its source-file location prefix."""
    text = str(err).strip()
    first = text.splitlines()[0] if text else type(err).__name__
    first = re.sub(r"Failure at \S+ in \S+\(\): ", "", first)  # C++ file:line in function
    return re.sub(r"^\S+:(\d+): error: ", r"line \1: ", first)  # "file.urdf:7: error: "


def _gravity(gravity) -> np.ndarray:
    """Return gravity [m/s^2] (3,) in W (default (0, 0, -9.81)), or raise ValueError."""
    if gravity is None:
        return GRAVITY_W
    return _vector("gravity", gravity, 3)


def _vector(name: str, value, size: int) -> np.ndarray:
    """Return value as a finite float vector of the given size, or raise ValueError."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.nonzero(~np.isfinite(arr))[0].tolist()
        raise ValueError(f"{name} must be finite, got non-finite entries at {bad}")
    return arr


def _freeze(*arrays) -> None:
    """Make the memoized arrays read-only (callers share them)."""
    for a in arrays:
        a.flags.writeable = False


class RobotModel:
    """A floating tree of revolute joints read from a model file (URDF or SDFormat)."""

    def __init__(self, plant: MultibodyPlant, scene_graph: SceneGraph, source: str):
        self._source = source
        self.plant = plant
        self.plant_context = plant.CreateDefaultContext()
        # the last state's dynamics (keys: the bytes of x, and of v and gravity for b)
        self._memo = {"x": None, "kin": None, "H": None, "b_key": None, "b": None}
        self._extract(scene_graph)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_file(cls, path) -> RobotModel:
        """Parse a model file into a MultibodyPlant and extract its tree; raises on bad models.

        A missing file raises FileNotFoundError, a folder IsADirectoryError, an empty,
        unreadable or malformed file (or one that is not a single floating tree of revolute
        joints with positive masses) ValueError; each message names the file and the cause.
        """
        path = Path(path)
        if path.is_dir():
            raise IsADirectoryError(f"model file {path} is a directory, not a URDF/SDFormat file")
        if not path.is_file():
            raise FileNotFoundError(f"model file not found: {path}")
        try:
            text = path.read_bytes()
        except OSError as err:
            raise ValueError(f"cannot read model file {path}: {err.strerror or err}") from err
        if not text.strip():
            raise ValueError(f"model file {path} is empty")
        plant = MultibodyPlant(0.0)
        scene_graph = SceneGraph()
        plant.RegisterAsSourceForSceneGraph(scene_graph)
        try:
            parser = Parser(plant)
            parser.SetStrictParsing()  # Drake's warnings (e.g. non-physical inertia) are errors
            parser.AddModels(str(path))
            plant.Finalize()
        except RuntimeError as err:  # Drake's parser reports through RuntimeError
            raise ValueError(f"cannot load model file {path}: {_drake_reason(err)}") from err
        return cls(plant, scene_graph, str(path))

    def _extract(self, scene_graph: SceneGraph) -> None:
        """Read the tree, the Drake index maps and the contact points from the plant."""
        parsed = tree_from_plant(self.plant, self._source)
        self.tree = parsed.tree
        self._floating = parsed.floating
        self.joint_names = parsed.joint_names
        self.link_names = parsed.link_names
        self.joint_lower, self.joint_upper = parsed.joint_lower, parsed.joint_upper
        self.joint_effort = np.zeros(len(parsed.revolute))
        self._theta_link = parsed.tree.col_link.copy()
        self._link_of_body = {int(b.index()): i for i, (b, _, _) in enumerate(parsed.order)}
        self._drake_maps(parsed.revolute)
        self._extract_contacts(scene_graph, parsed.order)

    def _drake_maps(self, revolute) -> None:
        """Index maps between the paper's and MultibodyPlant's q and v."""
        fj = self._floating
        self._q_quat = fj.position_start() + np.arange(4)
        self._q_pos = fj.position_start() + 4 + np.arange(3)
        self._v_ang = fj.velocity_start() + np.arange(3)
        self._v_lin = fj.velocity_start() + 3 + np.arange(3)
        self._q_joint = np.array([j.position_start() for j in revolute], dtype=int)
        self._v_joint = np.array([j.velocity_start() for j in revolute], dtype=int)
        # Paper velocity index of each Drake velocity: v_paper[perm] = v_drake.
        nv = self.num_velocities
        perm = np.empty(nv, dtype=int)
        perm[self._v_lin] = np.arange(3)
        perm[self._v_ang] = 3 + np.arange(3)
        perm[self._v_joint] = 6 + np.arange(self.num_joints)
        self.drake_to_paper_velocity = perm
        if self.plant.num_velocities() != nv:
            raise ValueError(f"{self._source}: unexpected number of velocities")
        for k, j in enumerate(revolute):
            act = [
                self.plant.get_joint_actuator(a)
                for a in self.plant.GetJointActuatorIndices()
                if self.plant.get_joint_actuator(a).joint().index() == j.index()
            ]
            self.joint_effort[k] = act[0].effort_limit() if act else np.inf

    def _extract_contacts(self, scene_graph: SceneGraph, order) -> None:
        """Contact points: collision-box vertices and collision-sphere centers (with radius)."""
        inspector = scene_graph.model_inspector()
        links, points, radii, feet = [], [], [], []
        # Zero-configuration link orientations, to find which box face is the sole.
        x0 = self.neutral_configuration()
        R_WL0 = dynamics.kinematics(self.tree, x0).R_WL
        for i, (body, _, _) in enumerate(order):
            for gid in self.plant.GetCollisionGeometriesForBody(body):
                shape = inspector.GetShape(gid)
                X_LG = inspector.GetPoseInFrame(gid)
                R_LG, p_LG = X_LG.rotation().matrix(), np.asarray(X_LG.translation())
                if isinstance(shape, Box):
                    half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
                    signs = np.array(
                        [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
                    )
                    verts = p_LG + (signs * half) @ R_LG.T
                    links += [i] * 8
                    points += list(verts)
                    radii += [0.0] * 8
                    feet.append(self._sole(body.name(), i, R_WL0[i], R_LG, p_LG, half))
                elif isinstance(shape, Sphere):
                    links.append(i)
                    points.append(p_LG)
                    radii.append(shape.radius())
                else:
                    _log.warning(
                        "%s: collision shape %s of %s is not a box or sphere; ignored for contact",
                        self._source,
                        type(shape).__name__,
                        body.name(),
                    )
        self.contact_links = np.array(links, dtype=int)
        self.contact_p_L = np.array(points, dtype=float).reshape(-1, 3)
        self.contact_radius = np.array(radii, dtype=float)
        self.feet = feet
        # the first two feet's links, sole frames and collision-box half extents in their
        # sole frames, stacked for collide.sole_boxes_penetration (foot_penetration)
        pair = feet[:2]
        self._foot_pair = (
            np.array([f.link for f in pair], dtype=np.int64),
            np.array([f.R_LS for f in pair], dtype=float).reshape(-1, 3, 3),
            np.array([f.center_L for f in pair], dtype=float).reshape(-1, 3),
            np.array([[f.half_length, f.half_width, f.half_height] for f in pair]).reshape(-1, 3),
        )
        self._extract_probes(inspector, order, {foot.link for foot in feet})

    def _extract_probes(self, inspector, order, foot_links) -> None:
        """Body probes: points, spheres and disks bounding every non-foot link's geometry.

        From the visual and collision shapes of each link that is not a foot (for fall
        detection, `body_clearance`): a sphere is itself, a box its 8 vertices (radius 0), a
        capsule a sphere at each end (its hemispherical caps), a cylinder a disk at each end
        (radius r about its axis: the lowest point of a cylinder lies on one of its end rims).
        Other shapes (meshes) are not probed.
        """
        links, centers, radii, axes = [], [], [], []
        plant = self.plant
        for i, (body, _, _) in enumerate(order):
            if i in foot_links:
                continue
            gids = list(plant.GetVisualGeometriesForBody(body))
            gids += list(plant.GetCollisionGeometriesForBody(body))
            for gid in gids:
                shape = inspector.GetShape(gid)
                X_LG = inspector.GetPoseInFrame(gid)
                R_LG, p_LG = X_LG.rotation().matrix(), np.asarray(X_LG.translation())
                axis = np.zeros(3)  # zero: a sphere probe; else the disk's axis in L
                if isinstance(shape, Sphere):
                    pts, r = [p_LG], shape.radius()
                elif isinstance(shape, Box):
                    half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
                    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
                    pts, r = list(p_LG + (signs * half) @ R_LG.T), 0.0
                elif isinstance(shape, (Cylinder, Capsule)):
                    half_z = 0.5 * shape.length() * R_LG[:, 2]
                    pts, r = [p_LG - half_z, p_LG + half_z], shape.radius()
                    if isinstance(shape, Cylinder):
                        axis = R_LG[:, 2].copy()
                else:
                    continue
                links += [i] * len(pts)
                centers += pts
                radii += [r] * len(pts)
                axes += [axis] * len(pts)
        self.probe_links = np.array(links, dtype=int)
        self.probe_p_L = np.array(centers, dtype=float).reshape(-1, 3)
        self.probe_radius = np.array(radii, dtype=float)
        self.probe_axis_L = np.array(axes, dtype=float).reshape(-1, 3)
        self._probe_work = (np.empty((len(links), 3)), np.empty(len(links)))  # body_clearance

    @staticmethod
    def _sole(name, link, R_WL, R_LG, p_LG, half) -> Foot:
        """The box face whose outward normal points most downward at the zero pose."""
        axes_W = R_WL @ R_LG  # box axes in W
        k = int(np.argmax(np.abs(axes_W[2])))
        sign = -np.sign(axes_W[2, k])  # outward normal of the bottom face along box axis k
        down_L = sign * R_LG[:, k]
        center_L = p_LG + half[k] * down_L
        z_L = -down_L
        others = [a for a in range(3) if a != k]
        kx = max(others, key=lambda a: abs(axes_W[0, a]))
        ky = [a for a in others if a != kx][0]
        x_L = R_LG[:, kx] * (np.sign(axes_W[0, kx]) or 1.0)
        y_L = np.cross(z_L, x_L)
        return Foot(
            name=name,
            link=link,
            center_L=center_L,
            R_LS=np.column_stack([x_L, y_L, z_L]),
            half_length=float(half[kx]),
            half_width=float(half[ky]),
            half_height=float(half[k]),
        )

    # ------------------------------------------------------------------ properties
    @property
    def model_file(self) -> str:
        """The model file this robot was parsed from."""
        return self._source

    @property
    def num_joints(self) -> int:
        """Number N of revolute joints."""
        return self.tree.num_joints

    @property
    def num_velocities(self) -> int:
        """Size 6 + N of the paper velocity v."""
        return self.tree.num_velocities

    @property
    def num_positions(self) -> int:
        """Size 12 + N of the paper configuration x."""
        return 12 + self.tree.num_joints

    @property
    def total_mass(self) -> float:
        """Total mass [kg]."""
        return float(self.tree.mass.sum())

    @property
    def damping(self) -> np.ndarray:
        """Viscous joint damping D (N,) [N m s/rad] (Eq 62)."""
        return self.tree.damping

    def link_index(self, name: str) -> int:
        """Return the tree index of the link called name."""
        try:
            return self.link_names.index(name)
        except ValueError:
            raise ValueError(f"no link named {name!r}; links: {self.link_names}") from None

    def joint_index(self, name: str) -> int:
        """Return the index in theta of the joint called name."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ValueError(f"no joint named {name!r}; joints: {self.joint_names}") from None

    # ------------------------------------------------------------------ state helpers
    def neutral_configuration(self, p_B=(0.0, 0.0, 0.0), theta=None) -> np.ndarray:
        """Return x with A_B = I, base origin p_B [m] and joint angles theta (default 0)."""
        th = np.zeros(self.num_joints) if theta is None else np.asarray(theta, float)
        return np.concatenate([np.asarray(p_B, float), np.eye(3).ravel(), th])

    def random_state(self, rng: np.random.Generator, joint_range: float = 1.5):
        """Return a seeded random paper state (x, v): any attitude, joints in +-joint_range."""
        quat = rng.normal(size=4)
        A = rotation_from_quaternion(quat / np.linalg.norm(quat))
        x = np.concatenate(
            [rng.normal(size=3), A.ravel(), rng.uniform(-joint_range, joint_range, self.num_joints)]
        )
        return x, rng.normal(size=self.num_velocities)

    def check_x(self, x) -> np.ndarray:
        """Return x validated: shape (12+N,), finite, A_B a rotation (to 1e-6)."""
        x = _vector("x", x, self.num_positions)
        A = x[3:12].reshape(3, 3)
        err = np.abs(A.T @ A - np.eye(3)).max()
        if err > 1e-6 or np.linalg.det(A) < 0:
            raise ValueError(f"x: A_B is not a rotation matrix (|A^T A - I| = {err:.2e})")
        return x

    def check_v(self, v, name: str = "v") -> np.ndarray:
        """Return v validated: shape (6+N,), finite."""
        return _vector(name, v, self.num_velocities)

    # ------------------------------------------------------------------ dynamics
    def kinematics(self, x) -> Kinematics:
        """Return link poses and spatial quantities at x (no validation: hot path).

        The last result is memoized (keyed by x's bytes): the plant and the controllers
        evaluate the same state each tick, so the second call is a lookup. Returned arrays
        are read-only.
        """
        x = np.asarray(x, dtype=float)
        memo = self._memo
        key = x.tobytes()
        if key == memo["x"]:
            return memo["kin"]
        kin = dynamics.kinematics(self.tree, x)
        _freeze(kin.R_WL, kin.p_WL, kin.S, kin.p_WCm, kin.I_Wo)
        memo.update(x=key, kin=kin, H=None, b_key=None, b=None)
        return kin

    def dynamics_terms(self, x, v, gravity=None) -> tuple[Kinematics, np.ndarray, np.ndarray]:
        """Return (kinematics, H (6+N, 6+N), b = C v + g (6+N,)) at (x, v) [SI], memoized.

        No validation (hot path: the plant's step and the whole-body controller). One
        compiled pass (`dynamics.dynamics_terms`) when x is new; lookups when the same
        (x, v, gravity) was asked before. Returned arrays are read-only.
        """
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        g = GRAVITY_W if gravity is None else np.asarray(gravity, dtype=float)
        memo = self._memo
        key = x.tobytes()
        if key == memo["x"] and memo["H"] is not None:
            kin = memo["kin"]
            return kin, memo["H"], self.bias(x, v, kin, g)
        # new x, or only its kinematics known (e.g. the fall monitor's): one pass for all
        kin, H, b = dynamics.dynamics_terms(self.tree, x, v, g)
        _freeze(kin.R_WL, kin.p_WL, kin.S, kin.p_WCm, kin.I_Wo, H, b)
        memo.update(x=key, kin=kin, H=H, b_key=v.tobytes() + g.tobytes(), b=b)
        return kin, H, b

    def mass_matrix(self, x, kin: Kinematics | None = None) -> np.ndarray:
        """Return H(x) (6+N, 6+N), Newton-Euler with vdot = e_j (paper) [SI]."""
        if kin is None:
            kin = self.kinematics(self.check_x(x))
        memo = self._memo
        if memo["kin"] is kin and memo["H"] is not None:
            return memo["H"]
        H = dynamics.mass_matrix(kin)
        H.setflags(write=False)
        if memo["kin"] is kin:
            memo["H"] = H
        return H

    def bias(self, x, v, kin: Kinematics | None = None, gravity=None) -> np.ndarray:
        """Return b = C(x, v) v + g(x) (6+N,) [N, N m]; gravity [m/s^2] default (0, 0, -9.81)."""
        if kin is None:  # the public call: validate (the hot path passes kin)
            kin = self.kinematics(self.check_x(x))
            v = self.check_v(v)
            g = _gravity(gravity)
        else:
            g = GRAVITY_W if gravity is None else np.asarray(gravity, dtype=float)
        v = np.asarray(v, float)
        memo = self._memo
        if memo["kin"] is kin:
            key = v.tobytes() + g.tobytes()
            if key == memo["b_key"]:
                return memo["b"]
        b = dynamics.rnea(kin, v, None, g)
        b.setflags(write=False)
        if memo["kin"] is kin:
            memo.update(b_key=key, b=b)
        return b

    def gravity(self, x, gravity=None) -> np.ndarray:
        """Return the generalized gravity force g(x) (6+N,) [N, N m] (as in H vdot + C v + g)."""
        kin = self.kinematics(self.check_x(x))
        return dynamics.rnea(kin, np.zeros(self.num_velocities), None, _gravity(gravity))

    def inverse_dynamics(self, x, v, vdot, gravity=None) -> np.ndarray:
        """Return u = H vdot + C v + g + D omega (6+N,): [f_B, n_B about Bo (W), tau]."""
        kin = self.kinematics(self.check_x(x))
        v = self.check_v(v)
        vdot = self.check_v(vdot, "vdot")
        u = dynamics.rnea(kin, v, vdot, _gravity(gravity))
        u[6:] += self.tree.damping * v[6:]  # Eq 62: viscous joint damping
        return u

    def point_jacobians(self, kin: Kinematics, links, p_W) -> np.ndarray:
        """Return J (m, 3, 6+N) with v_p = J v, world points p_W (m,3) fixed on links (m,)."""
        return dynamics.point_jacobians(kin, np.asarray(links, int), np.asarray(p_W, float))

    def contact_points_W(self, kin: Kinematics) -> np.ndarray:
        """Return the candidate contact points (box vertices, sphere centers) in W (m,3) [m]."""
        R = kin.R_WL[self.contact_links]
        return kin.p_WL[self.contact_links] + np.einsum("mij,mj->mi", R, self.contact_p_L)

    def body_clearance(self, kin: Kinematics, terrain=None) -> tuple[float, str]:
        """Return (clearance [m], link name): the lowest body probe's height above the ground.

        Over the non-foot links' probes (`_extract_probes`): the terrain's signed distance phi
        of each sphere center minus its radius, and of each disk's lowest rim point (terrain:
        a `biped_drake.model.terrain.Terrain`, default flat ground z = 0); (inf, "") without
        probes.
        """
        n = self.probe_links.size
        if n == 0:
            return math.inf, ""
        p, radius = self._probe_work
        lowest_probe_points(
            kin.R_WL, kin.p_WL, self.probe_links, self.probe_p_L, self.probe_axis_L,
            self.probe_radius, p, radius,
        )  # fmt: skip
        phi = p[:, 2] if terrain is None else terrain.phi(p)
        gap = phi - radius
        j = int(np.argmin(gap))
        return float(gap[j]), self.link_names[self.probe_links[j]]

    def fall_signals(
        self, x, kin: Kinematics, terrain=None
    ) -> tuple[float, float, float, str, float]:
        """Return (tilt [deg], COM height above the ground below it [m], clearance [m] and
        its link name (`body_clearance`), the feet's penetration [m] (`foot_penetration`)).

        terrain: a `biped_drake.model.terrain.Terrain` (None: flat ground z = 0). On flat
        ground one compiled call; elsewhere the terrain's heights and distances.
        """
        if terrain is None or type(terrain) is Flat:
            height = 0.0 if terrain is None else float(terrain.height0)
            p, radius = self._probe_work
            tilt, com_height, clearance, j, feet = flat_fall_signals(
                x, self.tree.mass, self.tree._total_mass, kin.R_WL, kin.p_WL, kin.p_WCm,
                self.probe_links, self.probe_p_L, self.probe_axis_L, self.probe_radius, p,
                radius, *self._foot_pair, height,
            )  # fmt: skip
            link = self.link_names[self.probe_links[j]] if j >= 0 else ""
            return tilt, com_height, clearance, link, max(feet, 0.0)
        com = self.com(x, kin)
        clearance, link = self.body_clearance(kin, terrain)
        height = float(com[2] - terrain.height(com[:2]))
        tilt = float(tilt_deg_of(x))
        return tilt, height, clearance, link, self.foot_penetration(kin)

    def foot_penetration(self, kin: Kinematics) -> float:
        """Return the penetration depth [m] of the first two feet's collision boxes (0.0:
        apart; `model.collide`): the self-collision the plants do not model."""
        if len(self.feet) < 2:
            return 0.0
        return float(collide.sole_boxes_penetration(kin.R_WL, kin.p_WL, *self._foot_pair))

    def com(self, x, kin: Kinematics | None = None) -> np.ndarray:
        """Return p_WCm (3,) [m], the center of mass in W."""
        if kin is None:
            kin = self.kinematics(self.check_x(x))
        return dynamics.center_of_mass(self.tree, kin)

    def com_jacobian(self, x, kin: Kinematics | None = None) -> np.ndarray:
        """Return J_com (3, 6+N): the COM velocity in W is J_com v."""
        if kin is None:
            kin = self.kinematics(self.check_x(x))
        return dynamics.com_jacobian(self.tree, kin)

    def foot_pose(self, kin: Kinematics, foot: Foot) -> tuple[np.ndarray, np.ndarray]:
        """Return (R_WS (3,3), p_WSo (3,)): the sole frame of a foot in W [m]."""
        R_WL = kin.R_WL[foot.link]
        return R_WL @ foot.R_LS, kin.p_WL[foot.link] + R_WL @ foot.center_L

    # ------------------------------------------------------------------ Drake conversion
    def to_drake(self, x, v=None):
        """Return (q, v) of the MultibodyPlant for paper (x, v); v may be None.

        Raises ValueError if x is not a valid configuration (A_B not a rotation) or v has
        the wrong size or non-finite entries.
        """
        x = self.check_x(x)
        q = np.empty(self.plant.num_positions())
        q[self._q_quat] = quaternion_from_rotation(x[3:12].reshape(3, 3))
        q[self._q_pos] = x[0:3]
        q[self._q_joint] = x[12:]
        if v is None:
            return q, None
        v = self.check_v(v)
        return q, v[self.drake_to_paper_velocity]

    def from_drake(self, q, v=None):
        """Return paper (x, v) for MultibodyPlant (q, v); v may be None."""
        q = np.asarray(q, dtype=float)
        x = np.concatenate(
            [q[self._q_pos], rotation_from_quaternion(q[self._q_quat]).ravel(), q[self._q_joint]]
        )
        if v is None:
            return x, None
        v = np.asarray(v, dtype=float)
        v_paper = np.empty(self.num_velocities)
        v_paper[self.drake_to_paper_velocity] = v
        return x, v_paper

    def velocity_permutation(self) -> np.ndarray:
        """Return perm with v_drake = v_paper[perm], so H_drake = H_paper[perm][:, perm]."""
        return self.drake_to_paper_velocity

    def __repr__(self) -> str:
        return (
            f"RobotModel({self._source!r}, N={self.num_joints}, links={self.tree.num_links}, "
            f"mass={self.total_mass:.6g} kg, contact points={len(self.contact_links)})"
        )
