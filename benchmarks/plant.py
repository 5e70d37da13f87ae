"""Benchmark: wall time per plant step, ImpulsePlant vs DrakePlant (MultibodyPlant, SAP), one run.

Standing: the biped (models/biped20.urdf) stands on flat ground from rest under a joint PD
hold at zero angles (Kp 150 N m/rad, Kd 1 N m s/rad: `biped_drake.sim.joint_pd.add_joint_pd`, one
C++ AffineSystem on the paper state, wired identically to both plants), at the same time
step (2^-10 s), with the same contact points (the 8 sole corners per foot; DrakePlant puts
1 mm spheres at them) and the same friction (0.8). Walking (unless --no-walk): the default
walking diagram (`biped_drake.diagram.build_walking_diagram`, WalkConfig defaults) on each
plant (`config.plant` "impulse" / "drake"): the same controllers, so the difference of the
two times is the difference of the plants.

Each diagram is built, initialized and advanced --warmup s (walking: --walk-warmup s, past
the start of the first step); then --batches batches of --batch s (walking: --walk-batch s)
are timed, alternating between the two plants, and the median batch of each is reported as
CPU time (this process: robust to other load on a shared machine) and wall time per plant
step [us], with the ratio ImpulsePlant / DrakePlant (the issue's target: <= 1.0) of the
medians and the median of the per-batch ratios. Also printed: how ImpulsePlant solved its
contact steps in the timed batches (`ImpulsePlant.solver_stats`). --profile prints a
cProfile of one standing ImpulsePlant batch.

    python benchmarks/plant.py [--batch 0.125] [--batches 15] [--no-walk] [--profile]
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
from biped_drake.model.robot import RobotModel
from biped_drake.sim.drake_plant import DrakePlant
from biped_drake.sim.impulse_plant import ImpulsePlant
from biped_drake.sim.joint_pd import add_joint_pd

H = 2.0**-10  # [s]
KP, KD = 150.0, 1.0  # [N m/rad], [N m s/rad]: Kd h / I < 2 on the lightest joint
FRICTION = 0.8


def standing_state(robot):
    """Rest state: zero joint angles, soles flat on z = 0."""
    x = robot.neutral_configuration()
    low = (robot.contact_points_W(robot.kinematics(x))[:, 2] - robot.contact_radius).min()
    return robot.neutral_configuration(p_B=(0.0, 0.0, -low)), np.zeros(robot.num_velocities)


def standing_simulator(robot, plant):
    """Return (simulator, plant) of plant (either kind) under the joint PD hold, initialized."""
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    add_joint_pd(builder, plant, KP, KD, np.zeros(robot.num_joints))
    sim = Simulator(builder.Build())
    plant.set_state(
        plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), *standing_state(robot)
    )
    sim.Initialize()
    return sim, plant


def walking_simulator(kind: str):
    """Return (simulator, plant) of the default walking diagram on plant `kind`, initialized."""
    from biped_drake import build_walking_diagram
    from biped_drake.config import WalkConfig

    config = WalkConfig()
    config.plant = kind
    wd = build_walking_diagram(config)
    sim = Simulator(wd.diagram)
    context = sim.get_mutable_context()
    robot = wd.setup.robot
    wd.plant.set_state(
        wd.plant.GetMyMutableContextFromRoot(context), wd.setup.x0, np.zeros(robot.num_velocities)
    )
    sim.Initialize()
    return sim, wd.plant


def timed(sim, duration) -> tuple[float, float]:
    """Return (CPU time, wall time) [s] of advancing sim by duration [s]."""
    t0 = sim.get_context().get_time()
    cpu, wall = time.process_time(), time.perf_counter()
    sim.AdvanceTo(t0 + duration)
    return time.process_time() - cpu, time.perf_counter() - wall


def compare(sims, warmup: float, batch: float, batches: int) -> dict:
    """Warm up both simulators, then time alternating batches; return the per-step numbers."""
    (sim_i, plant_i), (sim_s, _) = sims
    timed(sim_i, warmup)
    timed(sim_s, warmup)
    stats0 = plant_i.solver_stats()
    t_i, t_s = [], []
    for _ in range(batches):
        t_i.append(timed(sim_i, batch))
        t_s.append(timed(sim_s, batch))
    steps = round(batch / H)
    stats = plant_i.solver_stats()
    t_i, t_s = np.array(t_i), np.array(t_s)  # (batches, [cpu, wall])
    med_i, med_s = np.median(t_i, axis=0), np.median(t_s, axis=0)
    return dict(
        impulse=1e6 * med_i / steps,  # [cpu, wall] us/step
        drake=1e6 * med_s / steps,
        ratio=med_i / med_s,
        pair_ratio=np.median(t_i / t_s, axis=0),
        solved={k: stats[k] - stats0[k] for k in stats},
        steps=steps * batches,
    )


def report(title: str, r: dict) -> None:
    print(title)
    print("                   CPU time     wall time")
    for label, key in (("ImpulsePlant", "impulse"), ("DrakePlant", "drake")):
        cpu, wall = r[key]
        print(f"  {label:14s} {cpu:8.1f} us   {wall:8.1f} us  per step")
    print(
        f"  ratio ImpulsePlant / DrakePlant: {r['ratio'][0]:.3f} (CPU), {r['ratio'][1]:.3f} "
        f"(wall); median of per-batch ratios {r['pair_ratio'][0]:.3f}, "
        f"{r['pair_ratio'][1]:.3f}; target <= 1.0"
    )
    s = r["solved"]
    print(
        f"  ImpulsePlant contact steps: {s['stick']} stick/separate shortcut, "
        f"{s['active_set']} active set, {s['interior_point']} compiled interior point, "
        f"{s['clarabel']} Clarabel, in {r['steps']} timed steps"
    )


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
    p.add_argument("--batch", type=_positive(float), default=0.125, help="standing [s] per batch")
    p.add_argument("--batches", type=_positive(int), default=15, help="batches per plant")
    p.add_argument("--warmup", type=_positive(float), default=0.1, help="standing [s] first")
    p.add_argument("--walk-batch", type=_positive(float), default=0.125, help="walking [s]")
    p.add_argument("--walk-batches", type=_positive(int), default=8, help="walking batches")
    p.add_argument("--walk-warmup", type=_positive(float), default=0.75, help="walking [s]")
    p.add_argument("--no-walk", action="store_true", help="skip the walking comparison")
    p.add_argument("--profile", action="store_true", help="cProfile one ImpulsePlant batch")
    args = p.parse_args(argv)
    robot = RobotModel.from_file(model_path("biped20.urdf"))
    stand = (
        standing_simulator(robot, ImpulsePlant(robot, time_step=H, friction=FRICTION)),
        standing_simulator(robot, DrakePlant(robot, time_step=H, friction=FRICTION)),
    )
    r = compare(stand, args.warmup, args.batch, args.batches)
    report(
        f"biped20 standing, joint PD hold, h = 2^-10 s: median of {args.batches} batches of "
        f"{args.batch} s",
        r,
    )
    (sim_i, plant_i), (sim_s, plant_s) = stand
    x_i, _ = plant_i.get_state(plant_i.GetMyContextFromRoot(sim_i.get_context()))
    x_s, _ = plant_s.get_state(plant_s.GetMyContextFromRoot(sim_s.get_context()))
    print(f"  base height: ImpulsePlant {x_i[2]:.6f} m, DrakePlant {x_s[2]:.6f} m")
    if not args.no_walk:
        walk = (walking_simulator("impulse"), walking_simulator("drake"))
        r = compare(walk, args.walk_warmup, args.walk_batch, args.walk_batches)
        report(
            f"default walk (same controllers), after {args.walk_warmup} s: median of "
            f"{args.walk_batches} batches of {args.walk_batch} s",
            r,
        )
        diff = r["impulse"][0] - r["drake"][0]
        print(f"  difference (the plants' share): {diff:+.1f} us/step (CPU)")
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        timed(sim_i, args.batch)
        prof.disable()
        out = io.StringIO()
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(20)
        print(out.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
