"""Meshcat view of a walk: robot, terrain, foot-force arrows, COM/ZMP markers, planned steps.

`add_visualization(builder, robot, state_port, meshcat, ...)` adds, inside a DiagramBuilder:

  state [x; v] --> PaperStateToDrakePositions --q--> MultibodyPositionToGeometryPose
        --> SceneGraph (robot geometry) --> MeshcatVisualizer (illustration geometry)
  state, foot_wrenches, com, com_ref, plan --> WalkMarkers (periodic publish: Meshcat arrows,
        spheres, footprints set with Meshcat.SetTransform / SetProperty)

The robot's geometry comes from a second MultibodyPlant parsed from the robot's model file
into that SceneGraph. That plant is a geometry source only: it is not added to the diagram,
so the Simulator never integrates it; `MultibodyPositionToGeometryPose` turns the paper state
(converted with `RobotModel.to_drake`) into geometry poses. Nothing here has an output that
feeds the plant or the controller, so the visualization cannot change the simulated motion.

Every Meshcat call passes the context time as `time_in_recording`, so after
`Visualization.start_recording()` the whole run is recorded into Meshcat's animation and
`Visualization.save_replay(path)` writes `Meshcat.StaticHtml()`: one self-contained HTML file
(three.js and the scene inlined) that plays offline.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    Meshcat,
    MeshcatCone,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem
from pydrake.systems.primitives import Demultiplexer
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from biped_drake.control.plan import (
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_YAW,
)
from biped_drake.gait import LEFT, RIGHT
from biped_drake.model.dynamics import GRAVITY
from biped_drake.model.terrain import Flat, Terrain
from biped_drake.report.metrics import zmp
from biped_drake.viz.terrain import GROUND_EXTENT, draw_footholds, draw_terrain

_log = logging.getLogger(__name__)

__all__ = [
    "PaperStateToDrakePositions",
    "Visualization",
    "WalkMarkers",
    "add_visualization",
    "make_meshcat",
]

MARKERS = "biped"  # Meshcat path (under /drake) of the markers

_RIGHT_RGBA = Rgba(0.85, 0.2, 0.2, 0.9)
_LEFT_RGBA = Rgba(0.2, 0.35, 0.85, 0.9)
_COM_RGBA = Rgba(0.95, 0.55, 0.05, 1.0)
_COM_REF_RGBA = Rgba(0.1, 0.75, 0.3, 0.6)
_ZMP_RGBA = Rgba(0.05, 0.6, 0.1, 1.0)
_PUSH_RGBA = Rgba(0.95, 0.8, 0.1, 0.95)
PUSH_SCALE = 0.005  # [m/N] of the push arrow (100 N -> 0.5 m)


def make_meshcat(port: int | None = None, quiet: bool = False) -> Meshcat:
    """Return Drake's Meshcat served on localhost at port (None: 7000-7099, 0: any free port).

    quiet: do not log Drake's "Meshcat listening for connections at ..." line (a Meshcat
    that only records the offline replay, nobody is meant to connect).
    """
    if port is not None:
        if isinstance(port, bool) or not isinstance(port, (int, np.integer)):
            raise TypeError(f"port must be an int or None, got {type(port).__name__}")
        if not 0 <= int(port) <= 65535:
            raise ValueError(f"port must be in [0, 65535] (0: any free port), got {port}")
        port = int(port)
    if not quiet:
        return Meshcat(MeshcatParams(host="localhost", port=port))
    drake_log = logging.getLogger("drake")  # pydrake forwards Drake's C++ log here
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)
    try:
        return Meshcat(MeshcatParams(host="localhost", port=port))
    finally:
        drake_log.setLevel(level)


def _check_period(publish_period) -> float:
    if isinstance(publish_period, bool) or not isinstance(
        publish_period, (int, float, np.integer, np.floating)
    ):
        raise TypeError(
            f"publish_period must be a real number [s], got {type(publish_period).__name__}"
        )
    p = float(publish_period)
    if not math.isfinite(p) or p <= 0.0:
        raise ValueError(f"publish_period must be finite and > 0 [s], got {p}")
    return p


def _model_file(robot) -> Path:
    """Return the model file the RobotModel was parsed from."""
    source = getattr(robot, "model_file", None)
    if source is None:
        raise ValueError("robot has no model file (RobotModel.from_file sets it); pass model_file")
    return Path(source)


def _rotation_z_to(d: np.ndarray) -> RotationMatrix:
    """Return R_WA whose z axis is the unit vector d (any rotation about it)."""
    z = d / np.linalg.norm(d)
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    return RotationMatrix(np.column_stack([x, np.cross(z, x), z]))


# ------------------------------------------------------------------------------- systems
class PaperStateToDrakePositions(LeafSystem):
    """Input "state" [x; v] (paper, 18 + 2N) -> output "q" (MultibodyPlant positions, 7 + N)."""

    def __init__(self, robot, geometry_plant: MultibodyPlant | None = None):
        super().__init__()
        self._robot = robot
        self._geometry_plant = geometry_plant  # kept alive: the pose converter does not own it
        self._nx = robot.num_positions
        nq = robot.plant.num_positions()
        self.DeclareVectorInputPort("state", robot.num_positions + robot.num_velocities)
        self.DeclareVectorOutputPort("q", BasicVector(nq), self._calc_q)

    def _calc_q(self, context, output) -> None:
        x = self.get_input_port().Eval(context)[: self._nx]
        output.SetFromVector(self._robot.to_drake(x)[0])


class WalkMarkers(LeafSystem):
    """Publishes Meshcat markers at a fixed period from the state and optional inputs.

    Inputs (declared only when enabled): "state" [x; v]; "foot_wrenches" (6 per foot, feet in
    robot.feet order, [f [N], n about the sole center [N m]] in W); "com" and "com_ref"
    (first 3 entries: p_WCm [m]); "plan" (biped_drake.control.plan PLAN_* layout);
    "external_force" ([torque, force] in W on the link external_link, e.g. a push).
    Markers (Meshcat paths under /drake/biped): com (sphere), com_ground (its projection on
    the ground plane), com_ref, zmp (disk on z = ground_height, hidden when the feet carry
    less than 1 N), force/<foot> (arrow from the sole center along f, force_scale [m/N],
    hidden below 1 N), plan/land_right|left (footprint at the planned landing point of the
    swing foot), plan/stance (footprint at the stance foot), push (arrow ending at the pushed
    link's origin along the external force, PUSH_SCALE [m/N], hidden when there is none).
    """

    def __init__(
        self,
        robot,
        meshcat: Meshcat,
        publish_period: float,
        *,
        foot_wrenches: bool = False,
        com: bool = False,
        com_ref: bool = False,
        plan: bool = False,
        external_force: bool = False,
        external_link: int = 0,
        force_scale: float | None = None,
        ground_height: float = 0.0,
        sides=None,
    ):
        super().__init__()
        self._robot = robot
        self._meshcat = meshcat
        self._nx = robot.num_positions
        self._feet = list(robot.feet)
        self._ground = float(ground_height)
        if force_scale is None:
            force_scale = 0.5 / (robot.total_mass * GRAVITY)  # body weight -> 0.5 m
        self._force_scale = float(force_scale)
        if not (math.isfinite(self._force_scale) and self._force_scale > 0.0):
            raise ValueError(f"force_scale must be finite and > 0 [m/N], got {force_scale}")
        self._state = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        nf = len(self._feet)
        self._wrench = (
            self.DeclareVectorInputPort("foot_wrenches", 6 * nf) if foot_wrenches and nf else None
        )
        self._com = self.DeclareVectorInputPort("com", 3) if com else None
        self._com_ref = self.DeclareVectorInputPort("com_ref", 3) if com_ref else None
        self._plan = self.DeclareVectorInputPort("plan", PLAN_SIZE) if plan else None
        self._push = self.DeclareVectorInputPort("external_force", 6) if external_force else None
        self._push_link = int(external_link)
        # Stance/swing codes of the plan (biped_drake.gait RIGHT = 1, LEFT = 2) -> foot names.
        self._sides = dict(sides) if sides is not None else self._guess_sides()
        self._names = [f"{MARKERS}/force/{foot.name}" for foot in self._feet]
        self._visible: dict[str, bool] = {}
        self.base_path: list[np.ndarray] = []  # p_B [m] at each publish (for the camera)
        self.DeclareInitializationPublishEvent(self._setup)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)

    def _guess_sides(self) -> dict:
        """Return {RIGHT: foot index, LEFT: foot index} from the feet's y at the zero pose."""
        if len(self._feet) != 2:
            return {}
        kin = self._robot.kinematics(self._robot.neutral_configuration())
        y = [self._robot.foot_pose(kin, f)[1][1] for f in self._feet]
        r = int(np.argmin(y))
        return {RIGHT: r, LEFT: 1 - r}

    # ---------------------------------------------------------------- objects
    def _setup(self, context) -> None:
        """Create the marker objects (Meshcat animations cannot create objects), then draw."""
        m = self._meshcat
        m.Delete(MARKERS)
        self._visible.clear()
        self.base_path.clear()
        geom = self._set_object
        geom(f"{MARKERS}/com", Sphere(0.03), _COM_RGBA)
        geom(f"{MARKERS}/com_ground", Cylinder(0.02, 0.004), _COM_RGBA)
        # Plumb line from the COM to the ground: a unit cylinder on [-1, 0] scaled by height.
        m.SetTransform(f"{MARKERS}/com/plumb/mid", RigidTransform([0.0, 0.0, -0.5]))
        geom(f"{MARKERS}/com/plumb/mid", Cylinder(0.004, 1.0), _COM_RGBA)
        if self._com_ref is not None:
            geom(f"{MARKERS}/com_ref", Sphere(0.022), _COM_REF_RGBA)
        if self._wrench is not None:
            geom(f"{MARKERS}/zmp", Cylinder(0.025, 0.006), _ZMP_RGBA)
            for k, name in enumerate(self._names):
                self._arrow_object(name, self._foot_rgba(k))
        if self._push is not None:
            self._arrow_object(f"{MARKERS}/push", _PUSH_RGBA)
        if self._plan is not None:
            for k, foot in enumerate(self._feet):
                box = Box(2 * foot.half_length, 2 * foot.half_width, 0.004)
                geom(f"{MARKERS}/plan/land_{foot.name}", box, self._foot_rgba(k, 0.45))
            if self._feet:
                foot = self._feet[0]
                box = Box(2 * foot.half_length + 0.01, 2 * foot.half_width + 0.01, 0.002)
                geom(f"{MARKERS}/plan/stance", box, Rgba(0.2, 0.2, 0.2, 0.35))
        self._publish(context)

    def _arrow_object(self, name: str, rgba: Rgba) -> None:
        """Create an arrow at name: a shaft (unit cylinder on [0, 1] along z, scaled along z
        by the length) and a head (a cone whose apex is the tip, its node moved there)."""
        m = self._meshcat
        m.SetTransform(f"{name}/shaft/mid", RigidTransform([0.0, 0.0, 0.5]))
        self._set_object(f"{name}/shaft/mid", Cylinder(0.011, 1.0), rgba)
        m.SetTransform(f"{name}/head/flip", RigidTransform(RotationMatrix.MakeXRotation(math.pi)))
        self._set_object(f"{name}/head/flip", MeshcatCone(0.05, 0.026, 0.026), rgba)

    def _arrow(self, name: str, tail, vector, t: float) -> None:
        """Show the arrow at name from tail along vector [m] (hidden below 1 mm) at time t."""
        L = float(np.linalg.norm(vector))
        self._show(name, L > 1e-3, t)
        if L > 1e-3:
            m = self._meshcat
            m.SetTransform(name, RigidTransform(_rotation_z_to(vector), tail), t)
            m.SetProperty(f"{name}/shaft", "scale", [1.0, 1.0, L], t)
            m.SetTransform(f"{name}/head", RigidTransform([0.0, 0.0, L + 0.05]), t)

    def _set_object(self, path: str, shape, rgba: Rgba) -> None:
        """Set shape at path/geom: transforms go on path, so the shape's own pose is kept."""
        self._meshcat.SetObject(f"{path}/geom", shape, rgba)

    def _foot_rgba(self, k: int, alpha: float = 0.9) -> Rgba:
        c = _RIGHT_RGBA if self._sides.get(RIGHT) == k else _LEFT_RGBA
        return Rgba(c.r(), c.g(), c.b(), alpha)

    def _show(self, path: str, on: bool, t: float) -> None:
        if self._visible.get(path) != on:
            self._meshcat.SetProperty(path, "visible", on, t)
            self._visible[path] = on

    # ---------------------------------------------------------------- publish
    def _publish(self, context) -> None:
        m = self._meshcat
        t = context.get_time()
        robot = self._robot
        x = self._state.Eval(context)[: self._nx]
        kin = robot.kinematics(x)
        self.base_path.append(np.array(x[0:3]))
        com = self._com.Eval(context)[:3] if self._com is not None else robot.com(x, kin)
        m.SetTransform(f"{MARKERS}/com", RigidTransform(com), t)
        drop = max(float(com[2]) - self._ground, 1e-3)
        m.SetProperty(f"{MARKERS}/com/plumb", "scale", [1.0, 1.0, drop], t)
        p_g = np.array([com[0], com[1], self._ground + 0.002])
        m.SetTransform(f"{MARKERS}/com_ground", RigidTransform(p_g), t)
        if self._com_ref is not None:
            m.SetTransform(f"{MARKERS}/com_ref", RigidTransform(self._com_ref.Eval(context)), t)
        if self._wrench is not None:
            W = self._wrench.Eval(context).reshape(-1, 6)
            centers = np.array([robot.foot_pose(kin, foot)[1] for foot in self._feet])
            for k, name in enumerate(self._names):
                f = W[k, :3]  # below 1 N: no contact (the plant reports exact zeros then)
                scale = self._force_scale if np.linalg.norm(f) > 1.0 else 0.0
                self._arrow(name, centers[k], scale * f, t)
            zmp_W = zmp(centers, W, self._ground)
            loaded = not np.isnan(zmp_W[0])
            self._show(f"{MARKERS}/zmp", loaded, t)
            if loaded:
                m.SetTransform(f"{MARKERS}/zmp", RigidTransform(zmp_W + [0.0, 0.0, 0.003]), t)
        if self._plan is not None:
            self._publish_plan(self._plan.Eval(context), t)
        if self._push is not None:  # the arrow ends at the pushed link's origin
            arrow = PUSH_SCALE * self._push.Eval(context)[3:]
            self._arrow(f"{MARKERS}/push", kin.p_WL[self._push_link] - arrow, arrow, t)

    def _publish_plan(self, plan: np.ndarray, t: float) -> None:
        m = self._meshcat
        stance = int(round(plan[PLAN_STANCE]))
        k_stance = self._sides.get(stance)
        for k, foot in enumerate(self._feet):
            path = f"{MARKERS}/plan/land_{foot.name}"
            on = k_stance is not None and k != k_stance
            self._show(path, on, t)
            if on:
                p = np.asarray(plan[PLAN_P_LAND], dtype=float) + [0.0, 0.0, 0.003]
                R = RotationMatrix.MakeZRotation(float(plan[PLAN_YAW][2]))
                m.SetTransform(path, RigidTransform(R, p), t)
        on = k_stance is not None
        self._show(f"{MARKERS}/plan/stance", on, t)
        if on:
            p = np.asarray(plan[PLAN_P_STANCE], dtype=float) + [0.0, 0.0, 0.001]
            R = RotationMatrix.MakeZRotation(float(plan[PLAN_YAW][0]))
            m.SetTransform(f"{MARKERS}/plan/stance", RigidTransform(R, p), t)


# ------------------------------------------------------------------------------- wiring
@dataclass
class Visualization:
    """Handles of the visualization systems in a diagram, and the replay recorder."""

    meshcat: Meshcat
    scene_graph: SceneGraph
    geometry_plant: MultibodyPlant
    to_positions: PaperStateToDrakePositions
    to_pose: MultibodyPositionToGeometryPose
    visualizer: MeshcatVisualizer
    markers: WalkMarkers
    publish_period: float
    camera: tuple | None = None  # (p_WC, p_WT) [m] set by set_camera, else framed on save
    recording: bool = field(default=False, init=False)
    recorded: bool = field(default=False, init=False)  # an animation was published

    def set_camera(self, camera_in_world, target_in_world) -> None:
        """Place the Meshcat camera at p_WC looking at p_WT [m] (also used by the replay)."""
        eye = np.asarray(camera_in_world, dtype=float).reshape(3)
        target = np.asarray(target_in_world, dtype=float).reshape(3)
        if not (np.all(np.isfinite(eye)) and np.all(np.isfinite(target))):
            raise ValueError("camera_in_world and target_in_world must be finite 3-vectors [m]")
        if np.linalg.norm(eye - target) < 1e-6:
            raise ValueError("camera_in_world and target_in_world must differ")
        self.camera = (eye, target)
        self.meshcat.SetCameraPose(eye, target)

    def start_recording(self) -> None:
        """Start recording every publish into Meshcat's animation (call before Initialize)."""
        self.meshcat.DeleteRecording()
        self.meshcat.StartRecording(
            frames_per_second=1.0 / self.publish_period, set_visualizations_while_recording=True
        )
        self.recording = True

    def framing_camera(self) -> tuple[np.ndarray, np.ndarray]:
        """Return (p_WC, p_WT) [m]: a view from the front right of the base's path so far."""
        P = np.array(self.markers.base_path) if self.markers.base_path else np.zeros((1, 3))
        lo, hi = P.min(axis=0), P.max(axis=0)
        # Aim at the middle of the path, at the base's height (about mid-robot for a biped).
        target = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), float(P[:, 2].mean())])
        span = max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 0.0)
        dist = 1.3 + 0.7 * span  # [m] fits a 1 m robot plus its path in a 4:3 view (75 deg fov)
        eye = target + dist * np.array([0.45, -0.85, 0.3]) / np.linalg.norm([0.45, -0.85, 0.3])
        return eye, target

    def save_replay(self, path) -> Path:
        """Stop recording, publish the animation and write the offline replay HTML to path."""
        path = Path(path)
        if self.recording:
            self.meshcat.StopRecording()
            self.meshcat.PublishRecording()
            self.recording = False
            self.recorded = True
        elif not self.recorded:
            _log.warning("save_replay: no recording was started; writing the current scene")
        eye, target = self.camera if self.camera is not None else self.framing_camera()
        self.meshcat.SetCameraPose(eye, target)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.meshcat.StaticHtml(), encoding="utf-8")
        return path


def _check_ports(robot, state_port, foot_wrench_port, com_port, com_ref_port, plan_port):
    """Raise ValueError for a port of the wrong size (names the port and the size wanted)."""
    n_state = robot.num_positions + robot.num_velocities
    if state_port.size() != n_state:
        raise ValueError(
            f"state_port must have size {n_state} ([x; v] of the robot), got {state_port.size()}"
        )
    nf = len(robot.feet)
    if foot_wrench_port is not None and foot_wrench_port.size() != 6 * nf:
        raise ValueError(
            f"foot_wrench_port must have size {6 * nf} (6 per foot), got {foot_wrench_port.size()}"
        )
    for name, port in (("com_port", com_port), ("com_ref_port", com_ref_port)):
        if port is not None and port.size() < 3:
            raise ValueError(f"{name} must have at least 3 entries (p_WCm [m]), got {port.size()}")
    if plan_port is not None and plan_port.size() != PLAN_SIZE:
        raise ValueError(f"plan_port must have size {PLAN_SIZE}, got {plan_port.size()}")


def _add_robot_geometry(builder, robot, state_port, path: Path):
    """Add SceneGraph with a geometry-only plant of the model posed from the paper state;
    return (scene_graph, geometry_plant, to_q, to_pose)."""
    scene_graph = builder.AddSystem(SceneGraph())
    scene_graph.set_name("viz_scene_graph")
    # Geometry only: never added to the diagram, so never integrated (DESIGN).
    geometry_plant = MultibodyPlant(0.0)
    geometry_plant.RegisterAsSourceForSceneGraph(scene_graph)
    Parser(geometry_plant).AddModels(str(path))
    geometry_plant.Finalize()
    nq = robot.plant.num_positions()
    if geometry_plant.num_positions() != nq:
        raise ValueError(f"{path}: geometry plant has {geometry_plant.num_positions()} != {nq} q")
    to_q = builder.AddSystem(PaperStateToDrakePositions(robot, geometry_plant))
    to_q.set_name("viz_paper_to_drake_q")
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(geometry_plant))
    to_pose.set_name("viz_positions_to_poses")
    builder.Connect(state_port, to_q.get_input_port())
    builder.Connect(to_q.get_output_port(), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(), scene_graph.get_source_pose_port(geometry_plant.get_source_id())
    )
    return scene_graph, geometry_plant, to_q, to_pose


def _add_visualizers(builder, scene_graph, meshcat, period, alpha, show_collision):
    """Add the MeshcatVisualizer of the illustration geometry (and the collision geometry,
    hidden); return the first."""
    if not 0.0 < alpha <= 1.0:
        raise ValueError(f"robot_alpha must be in (0, 1], got {alpha}")
    params = MeshcatVisualizerParams(publish_period=period, role=Role.kIllustration)
    if alpha < 1.0:
        params.enable_alpha_slider = True
        params.initial_alpha_slider_value = alpha
    visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    visualizer.set_name("viz_meshcat")
    if show_collision:
        col = MeshcatVisualizerParams(
            publish_period=period,
            role=Role.kProximity,
            prefix="collision",
            visible_by_default=False,
        )
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, col).set_name(
            "viz_meshcat_collision"
        )
    return visualizer


def add_visualization(
    builder,
    robot,
    state_port,
    meshcat: Meshcat,
    *,
    foot_wrench_port=None,
    com_port=None,
    com_ref_port=None,
    plan_port=None,
    external_force_port=None,
    external_link: int = 0,
    publish_period: float = 1.0 / 32,
    terrain: Terrain | None = None,
    ground_extent=GROUND_EXTENT,
    force_scale: float | None = None,
    show_collision: bool = False,
    robot_alpha: float = 1.0,
    model_file=None,
    footholds=None,
) -> Visualization:
    """Return the Visualization added to builder: SceneGraph + Meshcat view of the robot.

    state_port: the plant's "state" output [x; v] (paper order). foot_wrench_port: the
    plant's "foot_wrenches" (arrows and ZMP); com_port / com_ref_port: a port whose first 3
    entries are the COM / its reference [m] in W (default COM: computed from the state);
    plan_port: the footstep planner's "plan"; external_force_port: a push [torque, force]
    (6) in W on the link external_link (an arrow). publish_period [s] throttles all Meshcat
    updates (1/32 s is exact in binary, see DESIGN). terrain: drawn as the ground (default
    Flat()). force_scale [m/N] (default: body weight -> 0.5 m). show_collision: also add the
    collision geometry (hidden by default, toggled in Meshcat's menu). robot_alpha in
    (0, 1]: opacity of the robot (< 1 shows the COM sphere and force arrows inside it; adds
    Meshcat's alpha slider). model_file: the model to draw (default: the robot's own file).
    footholds: (sole centres (K, 3) [m], orientations (K, 3, 3)) of the planned steps, W (a
    steered walk's or known terrain's commanded footholds), drawn as thin soles on the
    ground; the ground is drawn out to cover them.
    """
    if not isinstance(meshcat, Meshcat):
        raise TypeError(
            f"meshcat must be a pydrake.geometry.Meshcat (see make_meshcat), got {meshcat!r}"
        )
    period = _check_period(publish_period)
    terrain = Flat() if terrain is None else terrain
    if not isinstance(terrain, Terrain):
        raise TypeError(f"terrain must be a biped_drake.model.terrain.Terrain, got {terrain!r}")
    _check_ports(robot, state_port, foot_wrench_port, com_port, com_ref_port, plan_port)
    if external_force_port is not None and external_force_port.size() != 6:
        raise ValueError(f"external_force_port must have size 6, got {external_force_port.size()}")
    path = Path(model_file) if model_file is not None else _model_file(robot)
    if not path.is_file():
        raise FileNotFoundError(f"model file not found: {path}")
    scene_graph, geometry_plant, to_q, to_pose = _add_robot_geometry(
        builder, robot, state_port, path
    )
    visualizer = _add_visualizers(
        builder, scene_graph, meshcat, period, float(robot_alpha), show_collision
    )
    ground = float(terrain.height(np.zeros(2))) if isinstance(terrain, Flat) else 0.0
    markers = builder.AddSystem(
        WalkMarkers(
            robot,
            meshcat,
            period,
            foot_wrenches=foot_wrench_port is not None,
            com=com_port is not None,
            com_ref=com_ref_port is not None,
            plan=plan_port is not None,
            external_force=external_force_port is not None,
            external_link=external_link,
            force_scale=force_scale,
            ground_height=ground,
        )  # fmt: skip
    )
    markers.set_name("viz_markers")
    builder.Connect(state_port, markers.GetInputPort("state"))
    for name, port in (
        ("foot_wrenches", foot_wrench_port),
        ("plan", plan_port),
        ("external_force", external_force_port),
    ):
        if port is not None:
            builder.Connect(port, markers.GetInputPort(name))
    if com_port is not None:
        _connect_first3(builder, com_port, markers.GetInputPort("com"), "viz_com")
    if com_ref_port is not None:
        _connect_first3(builder, com_ref_port, markers.GetInputPort("com_ref"), "viz_com_ref")
    if footholds is not None:
        ground_extent = draw_footholds(meshcat, robot, *footholds, extent=ground_extent)
    draw_terrain(meshcat, terrain, ground_extent)
    meshcat.SetProperty("/Axes", "visible", False)  # its blue z axis looks like a force arrow
    meshcat.SetProperty("/Grid", "visible", False)  # the checkered ground replaces it
    return Visualization(
        meshcat, scene_graph, geometry_plant, to_q, to_pose, visualizer, markers, period
    )


def _connect_first3(builder, src, dst, name: str) -> None:
    """Connect the first 3 entries of src to dst (a Demultiplexer when src is longer)."""
    if src.size() == 3:
        builder.Connect(src, dst)
        return
    demux = builder.AddSystem(Demultiplexer([3, src.size() - 3]))
    demux.set_name(name)
    builder.Connect(src, demux.get_input_port())
    builder.Connect(demux.get_output_port(0), dst)
