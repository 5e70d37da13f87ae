"""Drop demo: the box and the biped dropped on flat ground, ImpulsePlant vs MultibodyPlant SAP.

Each model is dropped from rest with its lowest contact point at --height above the ground,
once on the paper's ImpulsePlant and once on `biped_drake.DrakePlant` (a
discrete MultibodyPlant with Drake's SAP solver behind the same ports) at the same time
step, touching the ground at the same points (small spheres at the robot's collision-box
vertices) with the same friction. The biped holds its joints at zero with the same joint PD
on the paper state (`biped_drake.sim.joint_pd.add_joint_pd`, Kp 150 N m/rad, Kd 1 N m s/rad) on
both plants. Printed side by side: the base height at the end ("settle height"), the time
after which it stays within 0.1 mm of that ("settle time") and the wall time of the
simulation. With --meshcat both runs are recorded to Drake's Meshcat (the SAP run shifted
0.5 m in y) for replay in the browser.

    python diagrams/drop.py                      # both models, 0.1 m (box), 0.02 m (biped)
    python diagrams/drop.py --model box --height 0.2 --restitution 0.5 --meshcat
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import VectorLogSink

from biped_drake import model_path
from biped_drake.model.robot import RobotModel
from biped_drake.sim.drake_plant import DrakePlant
from biped_drake.sim.impulse_plant import ImpulsePlant
from biped_drake.sim.joint_pd import add_joint_pd

KP, KD = 150.0, 1.0  # [N m/rad], [N m s/rad]: stable under explicit Euler (see tests)
SETTLE_TOL = 1e-4  # [m]
MODELS = {"box": ("box.urdf", 0.1), "biped": ("biped20.urdf", 0.02)}


class _PaperToDrakePositions(LeafSystem):
    """Paper state [x; v] -> MultibodyPlant positions q (for visualization only)."""

    def __init__(self, robot):
        super().__init__()
        self._robot = robot
        self._nx = robot.num_positions
        self.DeclareVectorInputPort("state", robot.num_positions + robot.num_velocities)
        self.DeclareVectorOutputPort("q", robot.plant.num_positions(), self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        s = self.get_input_port().Eval(context)
        output.SetFromVector(self._robot.to_drake(s[: self._nx])[0])


def _add_impulse_visualizer(builder, robot, file, state_port, meshcat):
    """Show the ImpulsePlant's state in Meshcat through a visual-only SceneGraph."""
    from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, SceneGraph
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.rendering import MultibodyPositionToGeometryPose

    scene_graph = builder.AddSystem(SceneGraph())
    viz = MultibodyPlant(0.0)  # geometry source only: never added to the diagram
    viz.RegisterAsSourceForSceneGraph(scene_graph)
    Parser(viz).AddModels(str(file))
    viz.Finalize()
    to_q = builder.AddSystem(_PaperToDrakePositions(robot))
    to_pose = builder.AddSystem(MultibodyPositionToGeometryPose(viz))
    builder.Connect(state_port, to_q.get_input_port())
    builder.Connect(to_q.get_output_port(), to_pose.get_input_port())
    builder.Connect(
        to_pose.get_output_port(), scene_graph.get_source_pose_port(viz.get_source_id())
    )
    params = MeshcatVisualizerParams()
    params.prefix = "impulse"
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    return viz  # keep alive


def _drop_state(robot, height):
    """Rest state with the lowest contact point at `height` [m] above z = 0."""
    x = robot.neutral_configuration()
    low = (robot.contact_points_W(robot.kinematics(x))[:, 2] - robot.contact_radius).min()
    x = robot.neutral_configuration(p_B=(0.0, 0.0, height - low))
    return x, np.zeros(robot.num_velocities)


def _settle(t, z):
    """Return (final height, time after which |z - z_final| <= SETTLE_TOL)."""
    off = np.nonzero(np.abs(z - z[-1]) > SETTLE_TOL)[0]
    return float(z[-1]), float(t[off[-1] + 1]) if off.size else float(t[0])


def _run(builder, plant, robot, args, shift=0.0) -> dict:
    """Drop the robot on `plant` (added to builder); return settle height/time, wall time."""
    state = plant.GetOutputPort("state")
    if robot.num_joints:
        add_joint_pd(builder, plant, KP, KD, np.zeros(robot.num_joints))
    log = builder.AddSystem(VectorLogSink(state.size(), args.time_step))
    builder.Connect(state, log.get_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    x0, v0 = _drop_state(robot, args.height)
    x0[1] += shift
    plant.set_state(plant.GetMyMutableContextFromRoot(context), x0, v0)
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(args.duration)
    wall = time.perf_counter() - start
    data = log.FindLog(context)
    height, settle = _settle(data.sample_times(), data.data()[2])  # paper state: z = x[2]
    return dict(height=height, settle=settle, wall=wall)


def run_impulse(robot, file, args, meshcat=None) -> dict:
    """Drop on the ImpulsePlant; return settle height/time and wall time."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(
        ImpulsePlant(
            robot,
            time_step=args.time_step,
            friction=args.friction,
            restitution=args.restitution,
        )
    )
    state = plant.GetOutputPort("state")
    keep = _add_impulse_visualizer(builder, robot, file, state, meshcat) if meshcat else None
    result = _run(builder, plant, robot, args)
    del keep  # the visual-only plant must outlive the simulation
    return result


def run_sap(robot, file, args, meshcat=None) -> dict:
    """Drop on DrakePlant (MultibodyPlant, SAP, same points, same step); return the same."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(
        DrakePlant(
            robot,
            time_step=args.time_step,
            friction=args.friction,
            restitution=args.restitution,
        )
    )
    shift = 0.0
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams

        params = MeshcatVisualizerParams()
        params.prefix = "sap"
        MeshcatVisualizer.AddToBuilder(
            builder, plant.GetOutputPort("query_object"), meshcat, params
        )
        shift = 0.5  # side by side with the ImpulsePlant run
    return _run(builder, plant, robot, args, shift)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive(name):
    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0.0):
            raise argparse.ArgumentTypeError(f"{name} must be finite and > 0, got {text!r}")
        return value

    return parse


def parse_args(argv=None):
    p = _Parser(description=__doc__.splitlines()[0])
    p.add_argument("--model", choices=["box", "biped", "all"], default="all")
    p.add_argument(
        "--height",
        type=_positive("--height"),
        default=None,
        help="drop height of the lowest contact point [m] (box 0.1, biped 0.02)",
    )
    p.add_argument("--duration", type=_positive("--duration"), default=1.5, help="[s]")
    p.add_argument(
        "--time-step",
        type=_positive("--time-step"),
        default=2.0**-10,
        help="both plants' step [s] (default 2^-10, exact in binary)",
    )
    p.add_argument("--friction", type=float, default=0.8, help="Coulomb mu >= 0")
    p.add_argument(
        "--restitution",
        type=float,
        default=0.0,
        help="lambda in [0, 1] (DrakePlant models it by its contact damping)",
    )
    p.add_argument("--meshcat", action="store_true", help="record both runs to Meshcat")
    args = p.parse_args(argv)  # fmt: skip
    if not (math.isfinite(args.friction) and args.friction >= 0.0):
        p.error(f"--friction must be finite and >= 0, got {args.friction}")
    if not 0.0 <= args.restitution <= 1.0:
        p.error(f"--restitution must be in [0, 1], got {args.restitution}")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    meshcat = None
    if args.meshcat:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
        meshcat.StartRecording()
    names = ["box", "biped"] if args.model == "all" else [args.model]
    print(f"time step {args.time_step:.6g} s, friction {args.friction}, duration {args.duration} s")
    print(f"{'model':8s} {'plant':8s} {'settle height [m]':>18s} {'settle time [s]':>16s} "
          f"{'wall time [s]':>14s}")  # fmt: skip
    height_arg = args.height
    for name in names:
        file, default_height = MODELS[name]
        args.height = default_height if height_arg is None else height_arg
        robot = RobotModel.from_file(model_path(file))
        path = model_path(file)
        for label, run in (("impulse", run_impulse), ("sap", run_sap)):
            r = run(robot, path, args, meshcat)
            print(f"{name:8s} {label:8s} {r['height']:18.6f} {r['settle']:16.4f} {r['wall']:14.3f}")
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        print(f"Meshcat replay at {meshcat.web_url()}")
        if sys.stdin.isatty():  # keep the server up for the browser
            print("Ctrl-C to quit")
            try:
                while True:
                    time.sleep(1.0)
            except KeyboardInterrupt:
                pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
