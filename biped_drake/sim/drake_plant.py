"""DrakePlant: the robot on Drake's MultibodyPlant (discrete, SAP) behind ImpulsePlant's ports.

The same model file the RobotModel was read from is parsed again into a discrete
`MultibodyPlant` (time step h = the plant's step, `discrete_contact_approximation = "sap"`,
`contact_model = "point"`, sampled output ports) with its `SceneGraph`. Joint damping and the
actuators (one per revolute joint, from the URDF transmissions) come from the model; gravity,
friction and the terrain are the plant's arguments, as for `biped_drake.ImpulsePlant`.

Contact at the same points as ImpulsePlant (DESIGN "Contact points"). The model's collision
boxes are kept for display but excluded from every collision pair (a SceneGraph collision
filter); instead a small sphere (radius r = 1 mm by default) is registered at each candidate
point of `RobotModel.contact_p_L`:

- at a box vertex, the sphere is moved by r toward the box center along the box axis that
  is vertical at the neutral pose (the sole normal of a foot), so its extreme point along that
  axis is the vertex itself: a flat sole touches the ground exactly at its four corners, and
  the penetration of a sphere is the penetration of its vertex;
- a collision sphere of the model is registered as the same sphere.

Why spheres with point contact, not the boxes with hydroelastic contact: the point set, and so
the support polygon, the lever arms of the foot wrenches and the friction torque of a sole,
is then exactly ImpulsePlant's, and only the contact *law* differs. SAP's point contact is a
compliant, linear Kelvin-Voigt normal force per point, f_n = (k (-phi) - k tau_d v_n)_+, with
regularized Coulomb friction |f_t| <= mu f_n (Castro et al. 2022):

- k = `point_stiffness` [N/m] per point (default 1e6 N/m: the biped at rest on 8 sole corners
  sinks m g / (8 k) = 35 um, on one foot 70 um, the order of ImpulsePlant's 0.1 mm slop).
  The spheres and the ground each get 2k, which Drake combines in series to k (an infinite
  ground stiffness, Drake's "rigid" value, makes SAP's step NaN in Drake 1.51);
- tau_d = `relaxation_time` [s] per point (the ground adds 0, Drake sums them); by default it
  is derived from `restitution` e as tau_d = 2 zeta sqrt(m_ref / k), zeta the damping ratio of
  a linear oscillator with restitution e (zeta = 1 for e = 0) and m_ref = the robot's mass over
  its number of lowest points at the neutral pose (the load of one sole corner: 3.6 kg for
  biped20, 0.25 kg for the box). This is a model of ImpulsePlant's restitution, not the
  same law: the force clamp (.)_+ releases a critically damped point with up to e^-2 = 0.14
  of its impact speed, and SAP's implicit step dissipates more where h does not resolve the
  contact's period (the box: 2 pi sqrt(m_ref / k) = 3 ms = 3 steps). Measured on the box
  dropped 0.1 m at h = 2^-10 s: rebound speed ratios 0.11, 0.18, 0.21 for e = 0, 0.5, 1
  (diagrams/compare_plants.py); pass relaxation_time to set tau_d directly;
- SAP's near-rigid regime (`near_rigid_threshold` beta, Drake's sap_near_rigid_threshold)
  softens a contact whose k h (h + tau_d) exceeds about 4 pi^2 m / beta^2 (m: the mass the
  contact moves); at the defaults k h (h + tau_d) = 1.9 kg (box) and 4.7 kg (biped) against
  4 pi^2 m_ref = 9.9 kg and 142 kg: k is the stiffness simulated.

SAP's friction cone is convex, as ImpulsePlant's velocity-level cone: a sliding contact
separates at up to mu |v_t| ("gliding", Drake's DiscreteContactApproximation notes), so a box
launched at 1 m/s on mu = 0.5 hops 6.8 mm (ImpulsePlant: 8.2 mm; bound (mu v0)^2 / (2 g) =
12.7 mm). A stuck contact creeps below 1e-4 m/s (SAP's friction regularization).

The ground is the union of the terrain's boxes (`Terrain.boxes()` over
`biped_drake.model.terrain.EXTENT`, x in [-2, 12] m, |y| <= 3 m, unless ``terrain_extent`` says
otherwise), registered on the world body with the same proximity properties: their top faces
are the terrain's surface and their vertical faces its risers and tile sides, so a point's
penetration is the one ImpulsePlant computes from `Terrain.phi_and_normal`. Flat ground and a
`Slope` are one large box each (200 m square, 1 m thick, top face the plane), not a HalfSpace
(Drake warns per context that rigid half-spaces do not take part in deformable contact); a
step or stairs one box per tread, tiles one per tile. SceneGraph's registration time grows
with the square of the number of geometries (measured: 724 boxes of 0.1 m tiles build in
0.5 s, 2884 of 0.05 m tiles in 14 s, plus 2 s per context), the step's time hardly (the
broadphase only tests the boxes near the spheres). A terrain without boxes() (a user's own
height field) is rejected.

Joint position limits: ImpulsePlant ignores the model's joint limits, so by default they are
removed here too (`joint_limits=False`) and only the contact model differs; pass True to let
SAP enforce them as constraints.

Ports (the same names, sizes and order as ImpulsePlant's): inputs "joint_torque" (N) [N m] in
`robot.joint_names` order (mapped to the plant's actuation input order) and "external_force"
(6: [torque (3) [N m], force (3) [N]] in W about the origin of the ``external_body`` link,
zero when unconnected; MultibodyPlant's applied spatial force input); outputs "state" =
paper [x; v] (robot.from_drake of the plant's state), "foot_wrenches" (6 per foot,
`robot.feet` order, [f [N], n [N m] about the sole center] in world: the contact forces SAP
applied over the last step, summed over the foot's points), "contact_impulses" (3 per
candidate point, world [N s]: force x h), "contact_active" (1.0 for a point in contact in the
last step), then "query_object" (SceneGraph's, for visualizers) and "contact_results" (the
plant's ContactResults). The plant's output ports are sampled (state and the last step's
contact results), so no output depends on an input directly. A state whose speeds leave
the physical range (`biped_drake.sim.divergence`) raises SimulationDiverged when read.

The moment of a foot wrench is taken about the sole center of the *current* state, the
contact points are those of the step's start configuration (SAP's); for a supporting foot the
two differ by the foot's motion in one step (~1e-5 m), the moment error by |f| times that.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    Box,
    CollisionFilterDeclaration,
    GeometrySet,
    ProximityProperties,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.systems.framework import (
    Diagram,
    DiagramBuilder,
)
from pydrake.systems.primitives import MatrixGain

from biped_drake.model.dynamics import GRAVITY
from biped_drake.model.terrain import EXTENT, Flat, Terrain
from biped_drake.sim.drake_adapters import ExternalForce, PaperAdapter

__all__ = ["DrakePlant", "relaxation_time_for_restitution"]

POINT_STIFFNESS = 1.0e6  # [N/m] per contact point (module docstring)
SPHERE_RADIUS = 1.0e-3  # [m] contact spheres at the candidate points
_MATCH_TOL = 1e-9  # [m] a registered sphere belongs to a RobotModel contact point


def _positive(name: str, value, unit: str, allow_zero: bool = False) -> float:
    """Return value as a finite float > 0 (>= 0 with allow_zero) or raise naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number [{unit}], got {type(value).__name__}")
    v = float(value)
    ok = math.isfinite(v) and (v >= 0.0 if allow_zero else v > 0.0)
    if not ok:
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound} [{unit}], got {v}")
    return v


def relaxation_time_for_restitution(restitution: float, stiffness: float, mass: float) -> float:
    """Return tau_d [s] = 2 zeta sqrt(m/k): a linear oscillator of restitution e (zeta(0) = 1).

    zeta = -ln(e) / sqrt(pi^2 + ln(e)^2) is the damping ratio whose free oscillation loses the
    factor e of its speed in one half period; e = 1 gives 0 (no dissipation). stiffness k
    [N/m], mass m [kg].
    """
    e = float(restitution)
    if not (0.0 <= e <= 1.0):
        raise ValueError(f"restitution must be in [0, 1], got {restitution!r}")
    if e == 0.0:
        zeta = 1.0
    else:
        log_e = math.log(e)
        zeta = -log_e / math.sqrt(math.pi**2 + log_e**2)
    return 2.0 * zeta * math.sqrt(mass / stiffness)


def _model_file(robot) -> Path:
    """Return the model file the RobotModel was parsed from."""
    path = getattr(robot, "model_file", None)
    if path is None:
        raise TypeError(f"robot must be a biped_drake.RobotModel, got {robot!r}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"robot's model file not found: {path}")
    return path


def _restitution(restitution) -> float:
    """Return the restitution coefficient as a float in [0, 1], or raise naming it."""
    if isinstance(restitution, bool) or not isinstance(
        restitution, (int, float, np.integer, np.floating)
    ):
        raise TypeError(f"restitution must be a real number, got {type(restitution).__name__}")
    e = float(restitution)
    if not (0.0 <= e <= 1.0):
        raise ValueError(f"restitution must be in [0, 1], got {e}")
    return e


def _terrain_boxes(terrain, extent):
    """Return (terrain (default Flat), its boxes over extent); raise naming a bad terrain."""
    terrain = Flat() if terrain is None else terrain
    if not isinstance(terrain, Terrain):
        raise TypeError(f"terrain must be a biped_drake.model.terrain.Terrain, got {terrain!r}")
    try:
        return terrain, terrain.boxes(extent)
    except NotImplementedError:
        raise ValueError(
            f"terrain {terrain!r} has no boxes(): DrakePlant needs them as collision geometry"
        ) from None


def _reference_mass(robot, path: Path) -> float:
    """Return the load [kg] of one sole corner: the mass over the lowest points at neutral."""
    p0 = robot.contact_points_W(robot.kinematics(robot.neutral_configuration()))
    if p0.shape[0] == 0:
        raise ValueError(f"robot {path.name} has no contact points (no collision geometry)")
    z0 = p0[:, 2] - np.asarray(robot.contact_radius)
    return robot.total_mass / int(np.count_nonzero(z0 <= z0.min() + 1e-6))


def _add_plant(builder, path: Path, h: float, beta: float, g, joint_limits: bool):
    """Return (mbp, scene_graph): the discrete SAP MultibodyPlant of the model file at step h."""
    config = MultibodyPlantConfig(
        time_step=h,
        discrete_contact_approximation="sap",
        contact_model="point",
        use_sampled_output_ports=True,
        sap_near_rigid_threshold=beta,
    )
    mbp, scene_graph = AddMultibodyPlant(config, builder)
    mbp.set_name("multibody_plant")
    parser = Parser(mbp)
    parser.SetStrictParsing()
    parser.AddModels(str(path))
    mbp.mutable_gravity_field().set_gravity_vector(g)
    if not joint_limits:
        for ji in mbp.GetJointIndices():
            joint = mbp.get_joint(ji)
            n = joint.num_positions()
            if joint.type_name() == "revolute":
                joint.set_position_limits(np.full(n, -np.inf), np.full(n, np.inf))
    return mbp, scene_graph


def _materials(mu: float, k: float, tau: float) -> tuple:
    """Return the (sphere, ground) ProximityProperties: each 2k (k in series), friction mu."""
    friction = CoulombFriction(mu, mu)
    out = []
    for relaxation in (tau, 0.0):  # Drake sums the relaxation times: the ground adds none
        props = ProximityProperties()
        AddContactMaterial(properties=props, point_stiffness=2.0 * k, friction=friction)
        props.AddProperty("material", "relaxation_time", relaxation)
        out.append(props)
    return tuple(out)


def _sphere_candidates(shape, R_LG, p_LG, R_L0, r):
    """Return [(vertex, center, radius)] of the contact spheres of one collision shape [m]."""
    if isinstance(shape, Sphere):
        return [(p_LG, p_LG, shape.radius())]
    if not isinstance(shape, Box):
        return []  # RobotModel ignores other shapes for contact, so do we
    half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
    axis = int(np.argmax(np.abs((R_L0 @ R_LG)[2])))  # vertical at neutral
    out = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                s = np.array([sx, sy, sz], dtype=float)
                vertex = p_LG + R_LG @ (s * half)
                out.append((vertex, vertex - r * s[axis] * R_LG[:, axis], r))
    return out


def _register_spheres(mbp, scene_graph, robot, r: float, props):
    """Register a sphere at each RobotModel contact point; return ({id: point}, sphere ids)."""
    inspector = scene_graph.model_inspector()
    R_WL0 = robot.kinematics(robot.neutral_configuration()).R_WL
    point_L = np.asarray(robot.contact_p_L)
    point_link = np.asarray(robot.contact_links)
    matched = np.full(len(point_link), False)
    name_of_file = Path(robot.model_file).name
    to_add = []  # (body, j, center_L, radius)
    for name in robot.link_names:
        body = mbp.GetBodyByName(name)
        link = robot.link_index(name)
        # N.B. the ids are read before any geometry is registered: pydrake's list aliases
        # the plant's vector, which a registration may reallocate.
        for gid in list(mbp.GetCollisionGeometriesForBody(body)):
            X_LG = inspector.GetPoseInFrame(gid)
            cands = _sphere_candidates(
                inspector.GetShape(gid), X_LG.rotation().matrix(),
                np.asarray(X_LG.translation()), R_WL0[link], r,
            )  # fmt: skip
            for vertex, center, radius in cands:
                d = np.linalg.norm(point_L - vertex, axis=1)
                d[point_link != link] = np.inf
                j = int(np.argmin(d))
                if d[j] > _MATCH_TOL or matched[j]:
                    raise ValueError(
                        f"{name_of_file}: collision geometry of {name!r} does not match the "
                        "RobotModel's contact points"
                    )
                matched[j] = True
                to_add.append((body, j, center, radius))
    if not matched.all():
        raise ValueError(f"{name_of_file}: contact points {np.flatnonzero(~matched)} not found")
    point_of_geometry, spheres = {}, []
    for body, j, center, radius in to_add:
        sid = mbp.RegisterCollisionGeometry(
            body, RigidTransform(center), Sphere(radius), f"{body.name()}_contact_{j}", props
        )
        point_of_geometry[sid.get_value()] = j
        spheres.append(sid)
    return point_of_geometry, spheres


def _filter_collisions(mbp, scene_graph, robot, point_of_geometry, spheres, ground) -> None:
    """Exclude the model's own collision geometry from every pair, and robot-robot pairs."""
    own = set(point_of_geometry)
    parsed = [
        gid
        for name in robot.link_names
        for gid in list(mbp.GetCollisionGeometriesForBody(mbp.GetBodyByName(name)))
        if gid.get_value() not in own
    ]
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration()
        .ExcludeWithin(GeometrySet(parsed + spheres))
        .ExcludeBetween(GeometrySet(parsed), GeometrySet(ground))
    )


def _export_inputs(builder, mbp, robot, path: Path, body_name: str) -> None:
    """Export "joint_torque" (paper joint order -> actuation input order) and
    "external_force" (a spatial force on body_name -> the plant's applied spatial forces)."""
    N = robot.num_joints
    nu = mbp.num_actuated_dofs()
    B = np.zeros((nu, N))
    missing = []
    for col, jname in enumerate(robot.joint_names):
        joint = mbp.GetJointByName(jname)
        acts = [
            mbp.get_joint_actuator(a)
            for a in mbp.GetJointActuatorIndices()
            if mbp.get_joint_actuator(a).joint().index() == joint.index()
        ]
        if not acts:
            missing.append(jname)
            continue
        B[acts[0].input_start(), col] = 1.0
    if missing or nu != N:
        raise ValueError(
            f"{path.name}: every revolute joint needs one actuator (a transmission); "
            f"joints without: {missing}, actuators: {nu}, joints: {N}"
        )
    if np.array_equal(B, np.eye(N)):
        builder.ExportInput(mbp.get_actuation_input_port(), "joint_torque")
    else:
        gain = builder.AddSystem(MatrixGain(B))
        gain.set_name("joint_torque_to_actuation")
        builder.Connect(gain.get_output_port(), mbp.get_actuation_input_port())
        builder.ExportInput(gain.get_input_port(), "joint_torque")
    push = builder.AddSystem(ExternalForce(mbp.GetBodyByName(body_name).index()))
    push.set_name("external_force_to_spatial_forces")
    builder.Connect(push.get_output_port(), mbp.get_applied_spatial_force_input_port())
    builder.ExportInput(push.get_input_port(), "external_force")


class DrakePlant(Diagram):
    """The robot on a discrete MultibodyPlant (SAP, point contact) with ImpulsePlant's ports.

    robot: a `biped_drake.RobotModel` (its model file is parsed again); time_step h [s]
    > 0 (the MultibodyPlant's step); friction mu >= 0 (Coulomb, ground and soles); restitution
    e in [0, 1] (sets the default relaxation time, see the module docstring); gravity (3,)
    [m/s^2] in W; terrain: a `biped_drake.model.terrain.Terrain` with boxes() (default `Flat`),
    whose boxes over terrain_extent ((x_min, x_max), (y_min, y_max)) [m] (default
    `terrain.EXTENT`) are the ground's collision geometry. point_stiffness k [N/m] > 0 and
    relaxation_time tau_d [s] >= 0 (None: from restitution) of each contact point;
    sphere_radius [m] > 0; joint_limits: enforce the model's joint position limits (default
    False, as ImpulsePlant); near_rigid_threshold: SAP's beta >= 0; external_body: the link
    the "external_force" input acts on (default the base); initial_configuration: the
    default state's paper configuration x (default the model's zero configuration), at rest.
    """

    def __init__(
        self,
        robot,
        time_step: float = 1e-3,
        friction: float = 0.8,
        restitution: float = 0.0,
        gravity=(0.0, 0.0, -GRAVITY),
        terrain: Terrain | None = None,
        *,
        point_stiffness: float = POINT_STIFFNESS,
        relaxation_time: float | None = None,
        sphere_radius: float = SPHERE_RADIUS,
        joint_limits: bool = False,
        near_rigid_threshold: float = 1.0,
        terrain_extent=EXTENT,
        external_body: str | None = None,
        initial_configuration=None,
    ):
        super().__init__()
        h = _positive("time_step", time_step, "s")
        mu = _positive("friction", friction, "-", allow_zero=True)
        e = _restitution(restitution)
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be a finite 3-vector [m/s^2], got {gravity!r}")
        terrain, ground_boxes = _terrain_boxes(terrain, terrain_extent)
        k = _positive("point_stiffness", point_stiffness, "N/m")
        r = _positive("sphere_radius", sphere_radius, "m")
        beta = _positive("near_rigid_threshold", near_rigid_threshold, "-", allow_zero=True)
        if not isinstance(joint_limits, bool):
            raise TypeError(f"joint_limits must be True or False, got {joint_limits!r}")
        path = _model_file(robot)
        body_name = robot.link_names[0] if external_body is None else external_body
        robot.link_index(body_name)  # ValueError naming the links if there is no such body
        self.reference_mass = _reference_mass(robot, path)  # [kg] m_ref of the relaxation time
        if relaxation_time is None:
            tau = relaxation_time_for_restitution(e, k, self.reference_mass)
        else:
            tau = _positive("relaxation_time", relaxation_time, "s", allow_zero=True)

        self.robot = robot
        self.time_step = h
        self.friction = mu
        self.restitution = e
        self.gravity = g
        self.terrain = terrain
        self.point_stiffness = k
        self.relaxation_time = tau
        self.sphere_radius = r
        self.joint_limits = joint_limits
        self.model_file = path
        self.external_body = body_name

        builder = DiagramBuilder()
        mbp, scene_graph = _add_plant(builder, path, h, beta, g, joint_limits)
        materials = _materials(mu, k, tau)
        point_of_geometry, spheres = _register_spheres(mbp, scene_graph, robot, r, materials[0])
        ground = [
            mbp.RegisterCollisionGeometry(
                mbp.world_body(),
                RigidTransform(RotationMatrix(R_WG), p_WG),
                Box(*size),
                "ground" if len(ground_boxes) == 1 else f"ground_{i}",
                materials[1],
            )  # fmt: skip
            for i, ((R_WG, p_WG), size) in enumerate(ground_boxes)
        ]  # boxes, not a HalfSpace (module docstring): their union is the ground
        mbp.Finalize()
        if initial_configuration is not None:
            q0, _ = robot.to_drake(
                robot.check_x(initial_configuration), np.zeros(robot.num_velocities)
            )
            mbp.SetDefaultPositions(q0)
        _filter_collisions(mbp, scene_graph, robot, point_of_geometry, spheres, ground)
        self._check_same_model(mbp, robot, path)
        _export_inputs(builder, mbp, robot, path, body_name)
        adapter = builder.AddSystem(
            PaperAdapter(robot, h, mbp.num_positions(), mbp.num_velocities(), point_of_geometry)
        )
        adapter.set_name("paper_adapter")
        builder.Connect(mbp.get_state_output_port(), adapter.GetInputPort("mbp_state"))
        builder.Connect(
            mbp.get_contact_results_output_port(), adapter.GetInputPort("contact_results")
        )
        for name in ("state", "foot_wrenches", "contact_impulses", "contact_active"):
            builder.ExportOutput(adapter.GetOutputPort(name), name)
        builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
        builder.ExportOutput(mbp.get_contact_results_output_port(), "contact_results")
        builder.BuildInto(self)
        self.set_name("drake_plant")
        self.multibody_plant = mbp
        self.scene_graph = scene_graph
        self.contact_geometries = spheres
        self.ground_geometries = ground  # GeometryIds of the terrain's boxes
        self._adapter = adapter
        self._mc = len(robot.contact_links)

    def get_input_port(self, port_index=None):
        """Return input port port_index; without one, "joint_torque" (DESIGN "Public API":
        ``plant.get_input_port()`` is the torque input, "external_force" is the other)."""
        if port_index is None:
            return self.GetInputPort("joint_torque")
        return Diagram.get_input_port(self, port_index)

    @staticmethod
    def _check_same_model(mbp, robot, path) -> None:
        """Raise ValueError unless mbp's coordinates are laid out as the robot's plant's."""
        ref = robot.plant
        same = mbp.num_positions() == ref.num_positions() and (
            mbp.num_velocities() == ref.num_velocities()
        )
        for ji in ref.GetJointIndices():
            j_ref = ref.get_joint(ji)
            if not same or not mbp.HasJointNamed(j_ref.name()):
                same = False
                break
            j = mbp.GetJointByName(j_ref.name())
            same = (j.position_start(), j.velocity_start()) == (
                j_ref.position_start(),
                j_ref.velocity_start(),
            )
            if not same:
                break
        if not same:
            raise ValueError(f"{path.name}: parsed coordinates differ from the RobotModel's")

    # ------------------------------------------------------------------ public helpers
    @property
    def num_contact_points(self) -> int:
        """Number of candidate contact points (spheres registered at the robot's points)."""
        return self._mc

    def set_state(self, context, x, v) -> None:
        """Set the MultibodyPlant's state to paper (x, v) in this plant's context.

        The plant's other state (the sampled contact results) is reset to its default (no
        contact), as ImpulsePlant clears its contact info.
        """
        x = self.robot.check_x(x)
        v = self.robot.check_v(v)
        q, vd = self.robot.to_drake(x, v)
        mbp = self.multibody_plant
        mbp_context = self.GetMutableSubsystemContext(mbp, context)
        mbp.SetDefaultState(mbp_context, mbp_context.get_mutable_state())
        mbp.SetPositions(mbp_context, q)
        mbp.SetVelocities(mbp_context, vd)

    def get_state(self, context) -> tuple[np.ndarray, np.ndarray]:
        """Return copies of paper (x, v) from this plant's context."""
        mbp = self.multibody_plant
        mbp_context = self.GetSubsystemContext(mbp, context)
        x, v = self.robot.from_drake(mbp.GetPositions(mbp_context), mbp.GetVelocities(mbp_context))
        return x.copy(), v.copy()
