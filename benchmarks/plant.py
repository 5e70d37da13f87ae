"""Benchmark: wall time per simulated second, ImpulsePlant vs MultibodyPlant (SAP), biped standing.

The biped (models/biped20.urdf) stands on flat ground from rest under a joint PD hold at
zero angles (Kp 150 N m/rad, Kd 1 N m s/rad, a C++ AffineSystem on both sides), at the same
time step (2^-10 s) and with the same contact points (the 8 sole corners per foot; small
spheres at the box vertices for MultibodyPlant, `biped_drake.verify.add_sap_plant`) and the
same friction. Both diagrams are built, initialized and warmed up for --warmup s, then the
wall time of --duration s of simulation is measured, --repeat times each, interleaved, and
the best run of each is kept. Printed: wall time per simulated second of each plant, their
ratio (ImpulsePlant / MultibodyPlant; the issue's target is <= 1.0) and how the ImpulsePlant
solved its contact steps. --profile prints a cProfile of the ImpulsePlant run.

    python benchmarks/plant.py [--duration 2] [--repeat 3] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import math
import pstats
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from biped_drake import model_path
from biped_drake.plant import ImpulsePlant
from biped_drake.robot import RobotModel
from biped_drake.verify import add_joint_pd, add_sap_plant, paper_pd_rows, sap_pd_rows

H = 2.0**-10  # [s]
KP, KD = 150.0, 1.0
FRICTION = 0.8


def standing_state(robot):
    """Rest state: zero joint angles, soles flat on z = 0."""
    x = robot.neutral_configuration()
    low = (robot.contact_points_W(robot.kinematics(x))[:, 2] - robot.contact_radius).min()
    return robot.neutral_configuration(p_B=(0.0, 0.0, -low)), np.zeros(robot.num_velocities)


def impulse_simulator(robot):
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=H, friction=FRICTION))
    add_joint_pd(
        builder, plant.GetOutputPort("state"), plant.get_input_port(), paper_pd_rows(robot),
        KP, KD, np.zeros(robot.num_joints),
    )  # fmt: skip
    sim = Simulator(builder.Build())
    plant.set_state(
        plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), *standing_state(robot)
    )
    sim.Initialize()
    return sim, plant


def sap_simulator(robot, file):
    builder = DiagramBuilder()
    plant, _ = add_sap_plant(builder, robot, file, H, FRICTION)
    add_joint_pd(
        builder, plant.get_state_output_port(), plant.get_actuation_input_port(),
        sap_pd_rows(robot, plant), KP, KD, np.zeros(robot.num_joints),
    )  # fmt: skip
    sim = Simulator(builder.Build())
    pc = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    q, v = robot.to_drake(*standing_state(robot))
    plant.SetPositions(pc, q)
    plant.SetVelocities(pc, v)
    sim.Initialize()
    return sim, plant


def timed(sim, duration) -> float:
    """Return the wall time [s] of advancing sim by duration [s]."""
    t0 = sim.get_context().get_time()
    start = time.perf_counter()
    sim.AdvanceTo(t0 + duration)
    return time.perf_counter() - start


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit status 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive(kind):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {kind.__name__}, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
        return value

    return parse


def main(argv=None) -> int:
    p = _Parser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=_positive(float), default=2.0, help="simulated [s] per run")
    p.add_argument("--warmup", type=_positive(float), default=0.1, help="simulated [s] first")
    p.add_argument("--repeat", type=_positive(int), default=3, help="runs per plant (best kept)")
    p.add_argument("--profile", action="store_true", help="cProfile one ImpulsePlant run")
    args = p.parse_args(argv)
    file = model_path("biped20.urdf")
    robot = RobotModel.from_file(file)
    sim_i, plant_i = impulse_simulator(robot)
    sim_s, plant_s = sap_simulator(robot, file)
    timed(sim_i, args.warmup)
    timed(sim_s, args.warmup)
    stats0 = plant_i.solver_stats()
    best_i = best_s = math.inf
    for _ in range(args.repeat):
        best_i = min(best_i, timed(sim_i, args.duration))
        best_s = min(best_s, timed(sim_s, args.duration))
    per_i, per_s = best_i / args.duration, best_s / args.duration
    x, _ = plant_i.get_state(plant_i.GetMyContextFromRoot(sim_i.get_context()))
    q = plant_s.GetPositions(plant_s.GetMyContextFromRoot(sim_s.get_context()))
    steps = round(args.repeat * args.duration / H)
    print(f"biped20 standing, PD hold, h = 2^-10 s, {args.duration} s x {args.repeat} runs")
    print(f"  ImpulsePlant     {per_i:8.4f} s wall / s simulated ({1e6 * per_i * H:7.1f} us/step)")
    print(f"  MultibodyPlant   {per_s:8.4f} s wall / s simulated ({1e6 * per_s * H:7.1f} us/step)")
    print(f"  ratio ImpulsePlant / MultibodyPlant = {per_i / per_s:.3f}  (target <= 1.0)")
    stats = plant_i.solver_stats()
    print(
        f"  ImpulsePlant contact steps: {stats['stick'] - stats0['stick']} exact shortcuts, "
        f"{stats['clarabel'] - stats0['clarabel']} Clarabel solves in {steps} steps"
    )
    print(f"  base height: ImpulsePlant {x[2]:.6f} m, MultibodyPlant {q[6]:.6f} m")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        timed(sim_i, args.duration)
        prof.disable()
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(20)
        print(out.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
