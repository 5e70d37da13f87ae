"""Figures report.py does not draw: snapshots of the robot at several instants (paper Fig. 7).

`plot_snapshots(log, path, robot)` draws the robot's illustration geometry (from its model
file) in a side view, one panel per instant, from the paper state `log["x"]` of the results
folder's log. The geometry is projected onto the x-z plane of W (seen from -y, the robot's
right side) and each shape is drawn as the convex hull of its projected outline, nearer
shapes on top. It is `snapshot_panels` (the robot's kinematics: numbers) then
`draw_snapshots` (matplotlib), so that write_figures can draw in a forked worker process.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

_log = logging.getLogger(__name__)

__all__ = [
    "convex_hull_2d",
    "draw_snapshots",
    "plot_snapshots",
    "robot_outlines",
    "snapshot_panels",
]


def convex_hull_2d(points) -> np.ndarray:
    """Return the convex hull (k, 2) of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    P = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)  # sorted by x, then y
    if len(P) <= 2:
        return P
    pts = P.tolist()  # Python floats: the loop below is ~10x faster than on numpy rows

    def half(seq):
        out = []
        for p in seq:
            px, py = p
            while len(out) >= 2:
                (ax, ay), (bx, by) = out[-2], out[-1]
                if (bx - ax) * (py - ay) - (by - ay) * (px - ax) > 0:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _shape_points(shape, n: int = 24) -> np.ndarray | None:
    """Return points (k, 3) [m] in the geometry frame whose hull outlines the shape."""
    from pydrake.geometry import Box, Capsule, Cylinder, Ellipsoid, Sphere

    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    circle = np.stack([np.cos(a), np.sin(a), np.zeros(n)], axis=1)
    # Points on a unit sphere: three great circles plus a latitude grid.
    lat, lon = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, 9), a, indexing="ij")
    ball = np.stack(
        [np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1
    ).reshape(-1, 3)
    if isinstance(shape, Box):
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return signs * half
    if isinstance(shape, Cylinder):
        r, h = shape.radius(), shape.length()
        return np.concatenate([r * circle + [0, 0, -h / 2], r * circle + [0, 0, h / 2]])
    if isinstance(shape, Sphere):
        return shape.radius() * ball
    if isinstance(shape, Ellipsoid):
        return ball * [shape.a(), shape.b(), shape.c()]
    if isinstance(shape, Capsule):
        r, h = shape.radius(), shape.length()
        return np.concatenate([r * ball + [0, 0, -h / 2], r * ball + [0, 0, h / 2]])
    return None


def robot_outlines(robot, model_file=None) -> list[tuple[int, np.ndarray, tuple]]:
    """Return [(link index, outline points p_L (k, 3) [m] in the link frame, rgba)] per visual.

    The visuals are the illustration geometries of the robot's model file (default: the file
    the RobotModel was loaded from); unsupported shapes (meshes) are skipped with a warning.
    """
    from pydrake.geometry import Rgba, Role, SceneGraph
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import BodyIndex

    source = model_file or getattr(robot, "model_file", None)
    if source is None or not Path(source).is_file():
        raise FileNotFoundError(f"model file not found: {source}")
    plant = MultibodyPlant(0.0)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    Parser(plant).AddModels(str(source))
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    link_of = {name: i for i, name in enumerate(robot.link_names)}
    default = Rgba(0.9, 0.9, 0.9, 1.0)
    out = []
    for b in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(b))
        frame = plant.GetBodyFrameIdIfExists(body.index())
        if frame is None or body.name() not in link_of:
            continue
        for gid in inspector.GetGeometries(frame, Role.kIllustration):
            shape = inspector.GetShape(gid)
            pts = _shape_points(shape)
            if pts is None:
                _log.warning("snapshots: %s of %s not drawn", type(shape).__name__, body.name())
                continue
            X_LG = inspector.GetPoseInFrame(gid)
            p_L = pts @ X_LG.rotation().matrix().T + X_LG.translation()
            props = inspector.GetIllustrationProperties(gid)
            c = props.GetPropertyOrDefault("phong", "diffuse", default)
            out.append((link_of[body.name()], p_L, (c.r(), c.g(), c.b(), c.a())))
    return out


def plot_snapshots(
    log, path, robot, *, times=None, count: int = 8, outlines=None, ground_height: float = 0.0
) -> Path:
    """Return path, where Fig. 7 is saved: side views (x, z [m]) of the robot at instants t [s].

    log: a dict (or log.npz) with "t" (T,) [s] and "x" (T, 12+N) paper configurations, and
    optionally "com" (T, 3) [m] (drawn as a dot). times: the instants [s] (each snapped to the
    nearest sample); default: count instants spread evenly from the first to the last sample.
    outlines: robot_outlines(robot) if already computed. ground_height [m]: the ground line.
    """
    panels = snapshot_panels(
        log, robot, times=times, count=count, outlines=outlines, ground_height=ground_height
    )
    return draw_snapshots(panels, path)


def snapshot_panels(
    log, robot, *, times=None, count: int = 8, outlines=None, ground_height: float = 0.0,
    terrain=None,
) -> dict:  # fmt: skip
    """Return what draw_snapshots draws (numbers only: no robot, no matplotlib object).

    The arguments are plot_snapshots'; terrain: a Terrain whose profile along the walk (at
    the COM's mean y) is drawn as the ground instead of the level ground_height. The
    robot's kinematics run here, so that the drawing can happen in another process.
    """
    t = np.asarray(log["t"], dtype=float).reshape(-1)
    X = np.asarray(log["x"], dtype=float)
    if t.size == 0 or X.ndim != 2 or X.shape[0] != t.size:
        raise ValueError(f"log must have t (T,) and x (T, 12+N) with T > 0, got {X.shape}")
    if X.shape[1] != robot.num_positions:
        raise ValueError(f"log x has {X.shape[1]} columns, the robot needs {robot.num_positions}")
    if times is None:
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
            raise ValueError(f"count must be an int >= 1, got {count!r}")
        idx = np.unique(np.round(np.linspace(0, t.size - 1, int(count))).astype(int))
    else:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        if times.size == 0 or not np.all(np.isfinite(times)):
            raise ValueError(f"times must be finite instants [s], got {times!r}")
        if times.min() < t[0] - 1e-9 or times.max() > t[-1] + 1e-9:
            raise ValueError(f"times must lie in the log's [{t[0]:g}, {t[-1]:g}] s")
        idx = np.abs(t[None, :] - times[:, None]).argmin(axis=1)
    outlines = robot_outlines(robot) if outlines is None else outlines
    com = np.asarray(log["com"], dtype=float)[idx][:, [0, 2]] if "com" in log else None

    shapes = []  # per snapshot: [(depth y, hull (k, 2), rgba)]
    for i in idx:
        kin = robot.kinematics(X[i])
        items = []
        for link, p_L, rgba in outlines:
            p_W = kin.p_WL[link] + p_L @ kin.R_WL[link].T
            items.append((float(p_W[:, 1].mean()), convex_hull_2d(p_W[:, [0, 2]]), rgba))
        shapes.append(items)
    panels = {"t": t[idx], "shapes": shapes, "com": com, "ground_height": float(ground_height)}
    if terrain is not None:  # the ground's profile under the walk, 5 mm apart
        xs = np.concatenate([h[:, 0] for items in shapes for _, h, _ in items])
        x = np.arange(xs.min() - 0.5, xs.max() + 0.5, 0.005)
        y = float(np.mean(log["com"][:, 1])) if "com" in log else 0.0
        panels["ground"] = (x, terrain.height(np.stack([x, np.full_like(x, y)], axis=-1)))
    return panels


def draw_snapshots(panels, path) -> Path:
    """Return path, where the snapshots of panels (from snapshot_panels) are saved as PNG."""
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    from biped_drake.report.figures import _save

    shapes, com, g = panels["shapes"], panels["com"], panels["ground_height"]
    lo = min(h[:, 1].min() for items in shapes for _, h, _ in items)
    hi = max(h[:, 1].max() for items in shapes for _, h, _ in items)
    spans = [np.concatenate([h[:, 0] for _, h, _ in items]) for items in shapes]
    width = max(float(xs.max() - xs.min()) for xs in spans)  # the widest snapshot [m]
    half = 0.5 * width + 0.04  # [m] each panel's half width around the robot
    ground = panels.get("ground")  # (x, z) of a terrain's profile, or the level g
    top = max(hi, g if ground is None else float(ground[1].max())) + 0.05
    bottom = min(lo, g if ground is None else float(ground[1].min())) - 0.05

    n = len(shapes)
    aspect = (top - bottom) / (2 * half)
    fig = Figure(figsize=(min(1.7 * n, 16.0), min(1.7 * n, 16.0) / n * aspect + 0.9))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for k, (ax, items, xs) in enumerate(zip(axes, shapes, spans, strict=True)):
        xc = 0.5 * (xs.min() + xs.max())
        if ground is None:
            ax.axhspan(bottom, g, color="0.85", lw=0)
            ax.axhline(g, color="0.3", lw=0.8)
        else:
            ax.fill_between(ground[0], bottom, ground[1], color="0.85", lw=0)
            ax.plot(ground[0], ground[1], color="0.3", lw=0.8)
        # Painter's order: far (large y, the robot's left) first, near (right side) on top.
        # One collection (drawn in order) instead of a patch per shape: the same pixels.
        order = sorted(items, key=lambda it: -it[0])
        faces = [(*rgba[:3], rgba[3]) for _, _, rgba in order]
        edges = [(*(0.55 * c for c in rgba[:3]), rgba[3]) for _, _, rgba in order]
        robot_k = PolyCollection([hull for _, hull, _ in order], closed=True, facecolors=faces,
                                 edgecolors=edges, linewidths=0.4, joinstyle="miter",
                                 capstyle="butt")  # fmt: skip
        ax.add_collection(robot_k, autolim=False)
        if com is not None:
            ax.plot(com[k, 0], com[k, 1], "o", ms=3.5, color="tab:orange", mec="k", mew=0.4)
        ax.set_xlim(xc - half, xc + half)
        ax.set_ylim(bottom, top)
        ax.set_aspect("equal", adjustable="box")  # keeps the limits set above
        ax.set_title(f"t = {panels['t'][k]:.2f} s", fontsize="small")
        ax.set_xlabel("x [m]", fontsize="small")
        ax.tick_params(labelsize="x-small")
        ax.locator_params(axis="x", nbins=3)
        if k == 0:
            ax.set_ylabel("z [m]", fontsize="small")
        else:
            ax.tick_params(labelleft=False)
    fig.suptitle("Snapshots of the walk, side view (cf. paper Fig. 7)", fontsize="medium")
    fig.tight_layout()
    return _save(fig, path)
