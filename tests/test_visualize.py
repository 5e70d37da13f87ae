"""Meshcat visualization and snapshots (issue 5): wiring, no effect on the motion, replay HTML."""

import base64
import logging
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from conftest import require_tool
from pydrake.geometry import Meshcat
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from biped_drake import model_path
from biped_drake.model.robot import RobotModel
from biped_drake.model.terrain import Flat, Slope, Steps, Terrain
from biped_drake.report.snapshots import convex_hull_2d, plot_snapshots, robot_outlines
from biped_drake.sim.impulse_plant import ImpulsePlant
from biped_drake.viz.meshcat import (
    PaperStateToDrakePositions,
    Visualization,
    WalkMarkers,
    _rotation_z_to,
    add_visualization,
    make_meshcat,
)
from biped_drake.viz.terrain import draw_footholds, draw_terrain

h = 2.0**-10  # [s] plant step, exact in binary (DESIGN, drake#15021)
DROP = 0.05  # [m] initial height of the soles above the ground
T_END = 0.25  # [s] simulated: the fall (~0.1 s) and the impact


def replay_commands(path):
    """Return the Meshcat commands embedded in a replay HTML file, decoded (msgpack dicts)."""
    import msgpack

    html = Path(path).read_text(encoding="utf-8")
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [msgpack.unpackb(base64.b64decode(b), raw=False, strict_map_key=False) for b in blobs]


def visual_links(name="biped20.urdf"):
    """Return the names of the model's links that have a <visual> (what Meshcat draws)."""
    urdf = ET.parse(model_path(name)).getroot()
    return {link.get("name") for link in urdf.findall("link") if link.find("visual") is not None}


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_file(model_path("biped20.urdf"))


@pytest.fixture(scope="module")
def meshcat():
    return make_meshcat(port=0)


def drop_pose(robot):
    """Return x: the zero pose with the soles DROP above the ground."""
    x = robot.neutral_configuration()
    kin = robot.kinematics(x)
    x[2] += DROP - min(robot.foot_pose(kin, f)[1][2] for f in robot.feet)
    return x


def drop(robot, meshcat=None, record=False, **viz_kwargs):
    """Drop the biped from DROP for T_END s; return (states (K, 18+2N), viz, diagram)."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=h))
    state = plant.GetOutputPort("state")
    sink = builder.AddSystem(VectorLogSink(state.size(), h))
    builder.Connect(state, sink.get_input_port())
    viz = None
    if meshcat is not None:
        viz = add_visualization(
            builder, robot, state, meshcat,
            foot_wrench_port=plant.GetOutputPort("foot_wrenches"), **viz_kwargs,
        )  # fmt: skip
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    plant.set_state(
        plant.GetMyMutableContextFromRoot(ctx), drop_pose(robot), np.zeros(robot.num_velocities)
    )
    if viz is not None and record:
        viz.start_recording()
    sim.Initialize()
    sim.AdvanceTo(T_END)
    return sink.FindLog(ctx).data().T.copy(), viz, diagram


@pytest.fixture(scope="module")
def recorded(robot, tmp_path_factory):
    """A recorded drop and its replay file."""
    m = make_meshcat(port=0)
    states, viz, diagram = drop(robot, m, record=True)
    path = viz.save_replay(tmp_path_factory.mktemp("replay") / "replay.html")
    return states, viz, diagram, path


def test_make_meshcat_serves_localhost_on_a_free_port():
    """make_meshcat(0) returns a Drake Meshcat listening on localhost at some free port."""
    m = make_meshcat(port=0)
    assert isinstance(m, Meshcat)
    assert m.port() > 0
    assert m.web_url().startswith("http://localhost:")


@pytest.mark.parametrize(
    "port, exc, match",
    [(-1, ValueError, "port must be in"), (70000, ValueError, "port must be in"),
     ("7000", TypeError, "port must be an int"), (True, TypeError, "port must be an int")],
)  # fmt: skip
def test_make_meshcat_rejects_bad_ports(port, exc, match):
    """A bad port is a clear error naming the argument."""
    with pytest.raises(exc, match=match):
        make_meshcat(port)


def test_visualization_does_not_change_the_motion(robot, recorded):
    """The drop with visualization has bitwise the same state trajectory as without it."""
    plain, _, _ = drop(robot)
    states, _, _, _ = recorded
    assert plain.shape == states.shape
    # Tolerance 0: the visualization only publishes; it has no state and feeds no input.
    np.testing.assert_array_equal(states, plain)
    # The robot did fall and land (the comparison covers an impact, not a resting state).
    nx = robot.num_positions
    assert states[0, 2] - states[-1, 2] > 0.8 * DROP
    assert np.abs(states[:, nx + 2]).max() > 0.5  # [m/s] impact speed ~ sqrt(2 g DROP) = 1


def test_visualization_feeds_nothing_back(robot, recorded):
    """No visualization output reaches the plant: only viz systems read viz outputs."""
    _, viz, diagram, _ = recorded
    plant = next(s for s in diagram.GetSystems() if isinstance(s, ImpulsePlant))
    assert not plant.HasAnyDirectFeedthrough()
    viz_systems = {
        viz.scene_graph, viz.to_positions, viz.to_pose, viz.visualizer, viz.markers,
    }  # fmt: skip
    names = {s.get_name() for s in viz_systems}
    assert all(n.startswith("viz_") for n in names)
    for (dst, _), (src, _) in diagram.connection_map().items():
        if src.get_name() in names:
            assert dst.get_name() in names, f"{src.get_name()} feeds {dst.get_name()}"
    assert viz.markers.num_output_ports() == 0
    # The state -> q conversion is the only feedthrough it adds, and it ends in the visualizer.
    assert viz.to_positions.HasDirectFeedthrough(0, 0)


def test_geometry_plant_is_never_integrated(recorded):
    """The geometry MultibodyPlant is not a diagram system; the diagram has no continuous state."""
    _, viz, diagram, _ = recorded
    assert viz.geometry_plant not in list(diagram.GetSystems())
    assert diagram.CreateDefaultContext().num_continuous_states() == 0


def test_paper_state_to_drake_q_matches_robot_to_drake(robot):
    """The converter's q equals RobotModel.to_drake(x) for a random configuration."""
    rng = np.random.default_rng(5)
    x = robot.neutral_configuration(p_B=rng.normal(size=3), theta=rng.normal(size=robot.num_joints))
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    x[3:12] = (R * np.sign(np.linalg.det(R))).ravel()
    sys = PaperStateToDrakePositions(robot)
    ctx = sys.CreateDefaultContext()
    sys.get_input_port().FixValue(ctx, np.r_[x, np.zeros(robot.num_velocities)])
    # Exact: both call the same conversion.
    np.testing.assert_array_equal(sys.get_output_port().Eval(ctx), robot.to_drake(x)[0])


def test_replay_is_written_and_self_contained(recorded):
    """replay.html is non-empty, loads nothing by URL and embeds the recorded animation."""
    _, _, _, path = recorded
    html = path.read_text(encoding="utf-8")
    assert len(html) > 100_000  # three.js alone is ~2 MB inlined
    # No resource loaded by URL: src/href attributes of HTML tags, src set from script, CSS
    # url(), ES imports, fetch() of anything but data: URLs.
    remote = r"""\s*=\s*["']?\s*(?:https?:)?//"""
    assert not re.search(r"<[a-z][^>]*\s(?:src|href)" + remote, html, re.I)
    assert not re.search(r"\.src" + remote, html)
    assert not re.search(r"""url\(\s*["']?\s*(?:https?:)?//""", html, re.I)
    assert not re.search(r"""\bimport\b[^;\n]{0,200}["'](?:https?:)?//""", html)
    fetched = re.findall(r"""fetch\(\s*["']([^"']{0,40})""", html)
    assert fetched, "the scene commands are expected as fetch(data:...) calls"
    assert all(u.startswith("data:") for u in fetched), {u for u in fetched if "data:" not in u}
    # The remaining http(s) strings are inert: an XML namespace, comments, WebXR-only links.
    inert = (
        "http://www.w3.org/", "https://immersiveweb.dev/", "https://beej.us/",
        "https://developer.mozilla.org/", "https://cdn.jsdelivr.net/npm/@webxr-input-profiles",
    )  # fmt: skip
    urls = set(re.findall(r"https?://[^\s\"'`<>)]+", html))
    assert all(u.startswith(inert) for u in urls), sorted(
        u for u in urls if not u.startswith(inert)
    )
    # Decode the embedded msgpack commands: one animation that moves every robot link (the
    # MeshcatVisualizer's paths) and our markers.
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    commands = [base64.b64decode(b) for b in blobs]
    anim = [c for c in commands if b"set_animation" in c]
    assert len(anim) == 1
    links = set(re.findall(rb"/drake/visualizer/biped20/(\w+)", anim[0]))
    assert {b"body", b"head", b"r_foot", b"l_foot"} <= links
    urdf = ET.parse(model_path("biped20.urdf")).getroot()
    drawn = {
        link.get("name").encode()
        for link in urdf.findall("link")
        if link.find("visual") is not None
    }
    assert links == drawn  # every link with a <visual> (22: body, head, 20 joints' links)
    for path in ("force/r_foot", "force/l_foot", "zmp", "com"):
        assert f"/drake/biped/{path}".encode() in anim[0]


def test_recording_has_one_frame_per_publish(recorded):
    """The animation runs at 1 / publish_period frames per second over the simulated time."""
    _, viz, _, _ = recorded
    anim = viz.meshcat.get_mutable_recording()
    assert anim.frames_per_second() == pytest.approx(1.0 / viz.publish_period, rel=1e-12)
    assert anim.frame(T_END) == round(T_END / viz.publish_period)
    assert len(viz.markers.base_path) == int(T_END / viz.publish_period) + 2  # + initialization


def test_save_replay_without_recording_writes_the_scene(robot, tmp_path, caplog):
    """Without start_recording the replay is still a valid static scene (and says so)."""
    m = make_meshcat(port=0)
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=h))
    viz = add_visualization(builder, robot, plant.GetOutputPort("state"), m)
    diagram = builder.Build()
    Simulator(diagram).Initialize()
    with caplog.at_level(logging.WARNING, logger="biped_drake.viz.meshcat"):
        path = viz.save_replay(tmp_path / "sub" / "scene.html")
    assert any("no recording was started" in r.getMessage() for r in caplog.records)
    assert not viz.recording
    commands = replay_commands(path)
    # the scene: every drawn link's geometry and the ground, posed; no animation
    objects = {c["path"] for c in commands if c.get("type") == "set_object"}
    drawn = {p.split("/")[4] for p in objects if p.startswith("/drake/visualizer/biped20/")}
    assert drawn == visual_links()
    assert any(p.startswith("/drake/terrain/") for p in objects)
    assert not any(c.get("type") == "set_animation" for c in commands)


def test_rotation_z_to_maps_z_onto_the_direction():
    """_rotation_z_to(d) is a rotation whose z axis is d / |d| (also for d along +-x)."""
    rng = np.random.default_rng(11)
    for d in [*rng.normal(size=(5, 3)), np.array([1.0, 0, 0]), np.array([-3.0, 0, 0])]:
        R = _rotation_z_to(d).matrix()
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)  # round-off
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(R[:, 2], d / np.linalg.norm(d), atol=1e-12)


@pytest.mark.parametrize(
    "terrain",
    [Flat(), Flat(0.1), Slope(0.1, direction=(1.0, 1.0)), Steps(0.05, 0.3, start=0.5, count=3),
     Steps(-0.04, 0.25, direction=(0.0, 1.0))],
)  # fmt: skip
def test_draw_terrain_draws_each_terrain(meshcat, terrain):
    """draw_terrain adds objects under /drake/terrain for the flat, slope and step terrains."""
    draw_terrain(meshcat, terrain)
    assert meshcat.HasPath("/drake/terrain")
    if isinstance(terrain, Steps):
        assert meshcat.HasPath("/drake/terrain/tread_0")
    else:
        assert meshcat.HasPath("/drake/terrain/ground/tiles")


def test_draw_terrain_height_mesh_for_other_terrains(meshcat):
    """Any other Terrain is drawn as a height mesh from its height()."""

    class Bumps(Terrain):
        def height(self, p_xy):
            p = np.asarray(p_xy, dtype=float)
            return 0.02 * np.sin(p[..., 0]) * np.cos(p[..., 1])

        def normal(self, p_xy):
            return np.broadcast_to([0.0, 0.0, 1.0], np.shape(p_xy)[:-1] + (3,))

        def phi_and_normal(self, p_W):
            p = np.asarray(p_W, dtype=float)
            return p[..., 2] - self.height(p[..., :2]), self.normal(p[..., :2])

    draw_terrain(meshcat, Bumps(), extent=((0.0, 1.0), (0.0, 0.5)))
    assert meshcat.HasPath("/drake/terrain/ground")


def test_draw_footholds_draws_each_planned_step_and_grows_the_ground(robot, meshcat):
    """Each planned foothold is one object under /drake/biped_footholds; the ground extent
    grows to hold them with 1 m to spare; malformed footholds are a ValueError."""
    P = np.array([[0.0, 0.0, 0.0], [0.3, 2.0, 0.0], [6.5, -0.1, 0.0]])
    R = np.array([RotationMatrix.MakeZRotation(a).matrix() for a in (0.0, 0.5, -0.2)])
    extent = draw_footholds(meshcat, robot, P, R)
    for k in range(3):
        assert meshcat.HasPath(f"/drake/biped_footholds/{k}")
    assert extent == ((-1.0, 7.5), (-1.5, 3.0))
    with pytest.raises(ValueError, match="footholds"):
        draw_footholds(meshcat, robot, P, R[:2])


def test_bad_arguments_are_clear_errors(robot, meshcat, tmp_path):
    """Bad inputs name the argument: meshcat, period, ports, alpha, terrain, model file."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=h))
    state = plant.GetOutputPort("state")
    wrenches = plant.GetOutputPort("foot_wrenches")
    cases = [
        (dict(meshcat=None), TypeError, "meshcat must be"),
        (dict(publish_period=0.0), ValueError, "publish_period must be"),
        (dict(publish_period="fast"), TypeError, "publish_period must be"),
        (dict(state_port=wrenches), ValueError, "state_port must have size"),
        (dict(foot_wrench_port=state), ValueError, "foot_wrench_port must have size"),
        (dict(plan_port=state), ValueError, "plan_port must have size"),
        (dict(robot_alpha=0.0), ValueError, "robot_alpha must be"),
        (dict(terrain="flat"), TypeError, "terrain must be"),
        (dict(model_file=tmp_path / "missing.urdf"), FileNotFoundError, "model file not found"),
    ]
    for kwargs, exc, match in cases:
        args = dict(state_port=state, meshcat=meshcat) | kwargs
        with pytest.raises(exc, match=match):
            add_visualization(builder, robot, args.pop("state_port"), args.pop("meshcat"), **args)
    with pytest.raises(ValueError, match="extent must be"):
        draw_terrain(meshcat, Flat(), extent=((1.0, 0.0), (0.0, 1.0)))
    with pytest.raises(ValueError, match="force_scale must be"):
        WalkMarkers(robot, meshcat, 1 / 32, foot_wrenches=True, force_scale=-1.0)


def camera_of(path):
    """Return (eye, target) [m] in W that a replay's camera commands set (Meshcat is y-up:
    its (x, y, z) is Drake's (x, z, -y))."""
    commands = replay_commands(path)
    pos = [c["value"] for c in commands if c.get("type") == "set_property"
           and c.get("path") == "/Cameras/default/rotated/<object>"
           and c.get("property") == "position"]  # fmt: skip
    target = [c["value"] for c in commands if c.get("type") == "set_target"]
    assert pos and target, "the replay sets no camera"

    def to_world(p):
        return np.array([p[0], -p[2], p[1]])

    return to_world(pos[-1]), to_world(target[-1])


def test_set_camera_validates_and_is_used_by_the_replay(recorded, tmp_path):
    """set_camera rejects coincident points; a set camera replaces the automatic framing."""
    _, viz, _, _ = recorded
    assert isinstance(viz, Visualization)
    with pytest.raises(ValueError, match="must differ"):
        viz.set_camera([1.0, 0.0, 0.5], [1.0, 0.0, 0.5])
    eye, target = viz.framing_camera()
    assert np.linalg.norm(eye - target) > 1.0  # [m] at least the robot's size away
    framed = camera_of(viz.save_replay(tmp_path / "framed.html"))
    np.testing.assert_allclose(framed[0], eye, atol=1e-12)  # rounding of the y-up swap
    np.testing.assert_allclose(framed[1], target, atol=1e-12)
    viz.set_camera([2.0, -2.0, 1.0], [0.0, 0.0, 0.4])
    try:
        cam = camera_of(viz.save_replay(tmp_path / "cam.html"))
    finally:
        viz.camera = None
    np.testing.assert_allclose(cam[0], [2.0, -2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(cam[1], [0.0, 0.0, 0.4], atol=1e-12)


# ------------------------------------------------------------------ snapshots (paper Fig. 7)
def test_convex_hull_2d_contains_all_points_and_is_ccw():
    """The hull is counter-clockwise, made of input points, and every point is inside it."""
    rng = np.random.default_rng(7)
    P = rng.normal(size=(200, 2))
    H = convex_hull_2d(P)
    assert all(any(np.array_equal(v, p) for p in P) for v in H)
    E = np.roll(H, -1, axis=0) - H  # edges
    cross = E[:, 0, None] * (P[None, :, 1] - H[:, 1, None]) - E[:, 1, None] * (
        P[None, :, 0] - H[:, 0, None]
    )
    assert cross.min() >= -1e-12  # every point left of (or on) every edge; round-off
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.0]], dtype=float)
    np.testing.assert_array_equal(convex_hull_2d(square), [[0, 0], [1, 0], [1, 1], [0, 1]])


def test_robot_outlines_are_the_model_visuals(robot):
    """One outline per <visual> of the URDF; at the zero pose they span the 0.99 m of Table 2."""
    outlines = robot_outlines(robot)
    visuals = ET.parse(model_path("biped20.urdf")).getroot().findall("./link/visual")
    assert len(outlines) == len(visuals)
    kin = robot.kinematics(robot.neutral_configuration())
    P = np.concatenate([kin.p_WL[k] + p @ kin.R_WL[k].T for k, p, _ in outlines])
    assert P[:, 2].max() - P[:, 2].min() == pytest.approx(0.99, abs=1e-9)  # [m] Table 2
    # The torso box (0.15 x 0.24 x 0.4 m at z = 0.2 m in the body frame) is outlined exactly.
    body = robot.link_names.index("body")
    box = [p for k, p, _ in outlines if k == body and len(p) == 8][0]
    np.testing.assert_allclose(box.min(axis=0), [-0.075, -0.12, 0.0], atol=1e-12)
    np.testing.assert_allclose(box.max(axis=0), [0.075, 0.12, 0.4], atol=1e-12)


def standing_log(robot, T=5):
    """Return a log of T samples of the zero pose on the ground, moved 0.1 m per sample in x."""
    x = drop_pose(robot)
    x[2] -= DROP  # soles on the ground
    X = np.tile(x, (T, 1))
    X[:, 0] += 0.1 * np.arange(T)
    com = np.array([robot.com(xi) for xi in X])
    return {"t": 0.5 * np.arange(T), "x": X, "com": com}


def torso_groups(path) -> int:
    """Return how many times the torso is drawn side by side in a snapshots PNG."""
    from PIL import Image

    with Image.open(path) as im:
        img = np.asarray(im.convert("RGB")).astype(int)
    # Torso color (0.25, 0.35, 0.6) -> (64, 89, 153): count its connected column groups.
    torso = (np.abs(img - [64, 89, 153]).max(axis=2) <= 3).any(axis=0)
    return int(np.count_nonzero(np.diff(torso.astype(int)) == 1) + int(torso[0]))


def test_plot_snapshots_writes_one_panel_per_instant(robot, tmp_path):
    """plot_snapshots writes a PNG with the torso drawn once per requested instant."""
    path = plot_snapshots(standing_log(robot), tmp_path / "snapshots.png", robot, count=4)
    assert torso_groups(path) == 4
    path = plot_snapshots(standing_log(robot), tmp_path / "two.png", robot, times=[0.0, 2.0])
    assert torso_groups(path) == 2  # the two instants asked for


def test_plot_snapshots_bad_arguments(robot, tmp_path):
    """Bad logs, counts and times are clear errors naming the argument."""
    log = standing_log(robot)
    with pytest.raises(ValueError, match="count must be"):
        plot_snapshots(log, tmp_path / "a.png", robot, count=0)
    with pytest.raises(ValueError, match="times must lie"):
        plot_snapshots(log, tmp_path / "a.png", robot, times=[10.0])
    with pytest.raises(ValueError, match="log x has"):
        plot_snapshots(log | {"x": log["x"][:, :12]}, tmp_path / "a.png", robot)
    with pytest.raises(ValueError, match="log must have"):
        plot_snapshots(log | {"t": log["t"][:2]}, tmp_path / "a.png", robot)


# ------------------------------------------------------------------ the walking diagram
def test_walking_diagram_replay_and_same_motion(tmp_path):
    """With a Meshcat the walk writes a replay.html that animates the robot along the logged
    motion, and moves exactly as without one (0.3 s)."""
    from biped_drake import build_walking_diagram, run_walk
    from biped_drake.config import WalkConfig

    config = WalkConfig()
    config.duration = 0.3  # [s] the start of the weight shift: ~1 s of wall time
    wd = build_walking_diagram(config, meshcat=make_meshcat(port=0))
    assert wd.visualization is not None, "the walking diagram has no visualization"
    log = run_walk(config, out_dir=tmp_path, wd=wd, figures=False).log
    plain = run_walk(config, wd=build_walking_diagram(config)).log
    # Tolerance 0: the visualization only publishes (see test_visualization_does_not_change...).
    np.testing.assert_array_equal(log["x"], plain["x"])
    np.testing.assert_array_equal(log["wrench_right"], plain["wrench_right"])
    # The replay: one animation of every drawn link and the markers, whose base track is the
    # logged base position at each frame time k / fps.
    commands = replay_commands(tmp_path / "replay.html")
    anim = [c for c in commands if c.get("type") == "set_animation"]
    assert len(anim) == 1
    tracks = {a["path"]: a["clip"] for a in anim[0]["animations"]}
    drawn = {p.split("/")[4] for p in tracks if p.startswith("/drake/visualizer/biped20/")}
    assert drawn == visual_links()
    for marker in ("com", "zmp", "force/r_foot", "force/l_foot"):
        assert f"/drake/biped/{marker}" in tracks
    body = tracks["/drake/visualizer/biped20/body"]
    fps = body["fps"]
    assert fps == pytest.approx(1.0 / wd.visualization.publish_period, rel=1e-12)
    keys = next(tr for tr in body["tracks"] if tr["name"] == ".position")["keys"]
    frames = np.array([k["time"] for k in keys])
    assert frames[0] == 0 and frames[-1] == int(config.duration * fps)  # the whole run
    for k in keys:
        i = int(np.flatnonzero(np.isclose(log["t"], k["time"] / fps, rtol=0, atol=1e-12))[0])
        # the body link's origin is the base origin p_B: rounding of Drake's pose only
        np.testing.assert_allclose(k["value"], log["x"][i, :3], rtol=0, atol=1e-12)


# ------------------------------------------------------------------ the diagram picture
def _render_module():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "diagrams" / "render_diagram.py"
    spec = importlib.util.spec_from_file_location("render_diagram", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_render_diagram_writes_the_walking_svg(tmp_path):
    """render_diagram.py writes an SVG naming the diagram's systems (needs graphviz `dot`:
    skipped without it, failed under CI=true, where .ci/run installs it)."""
    import shutil

    require_tool(shutil.which("dot"), "graphviz `dot` (Debian's graphviz)")
    out = tmp_path / "walking.svg"
    assert _render_module().main(["--out", str(out)]) == 0
    svg = out.read_text(encoding="utf-8")
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    for name in ("plant", "footstep_planner", "posture_controller", "leg_controller"):
        assert f"name={name}" in svg


def test_missing_tool_skips_here_and_fails_under_ci(monkeypatch):
    """require_tool: a missing tool skips the test on a developer machine and fails it when
    CI=true (CI installs it); a present tool does neither."""
    require_tool("/usr/bin/tool", "tool")  # found: returns
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="not installed"):
        require_tool(None, "tool")
    monkeypatch.setenv("CI", "false")
    with pytest.raises(pytest.skip.Exception):
        require_tool(None, "tool")
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        require_tool(None, "tool")


def test_render_diagram_without_dot_exits_2(tmp_path, monkeypatch, capsys):
    """Without `dot` on PATH the script prints one clear line and exits 2."""
    mod = _render_module()
    monkeypatch.setattr(mod.shutil, "which", lambda name: None)
    assert mod.main(["--out", str(tmp_path / "x.svg")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "graphviz `dot` not found" in err[0]
    assert not (tmp_path / "x.svg").exists()
