#!/usr/bin/env python3
"""Benchmark: the default walk on ImpulsePlant and on DrakePlant (MultibodyPlant, SAP), one run.

The same configuration (`biped_drake.config.WalkConfig` defaults: the paper's 0.25 m/s,
0.5 s/step, 10 s) is walked once with `config.plant = "impulse"` (the paper's simulator) and
once with `config.plant = "drake"` (`biped_drake.DrakePlant`: a discrete
MultibodyPlant with SAP, contact at the same sole corners, the same friction and time step),
by `biped_drake.run_walk`, which times the simulation loop only (not the build).
Printed side by side: wall time, real-time factor (simulated / wall time), the wall-time
ratio impulse / drake (the issue's target: <= 1.0, the paper's simulator no slower than
Drake's), and the metrics of `biped_drake.report.compute_metrics` with two contact metrics
(`biped_drake.report.metrics.foot_slip` and `lowest_contact_point`):

- foot slip [mm]: the largest horizontal displacement of a supporting sole's center from
  where it was at the start of its support phase (a phase: consecutive samples in which the
  schedule has that foot in support and it carries more than 5 % of the weight);
- lowest sole corner [mm]: the minimum height over the run of the robot's contact points
  (the collision-box vertices): negative = penetration into the ground.

Exit status 0; 2 for bad arguments (a one-line error).

    python benchmarks/walk.py [--duration 10] [--repeat 1] [--plants impulse drake]
                              [--json results/walk_benchmark.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from biped_drake.cli import ScriptParser, positive, positive_int
from biped_drake.config import WalkConfig
from biped_drake.model.robot import RobotModel
from biped_drake.walking.compare import metrics_table, walk_metrics

PLANTS = ("impulse", "drake")


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser (errors: one line, exit status 2)."""
    p = ScriptParser(prog="walk.py", description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=positive, default=10.0, help="simulated s (10)")
    p.add_argument(
        "--repeat", type=positive_int, default=1, help="runs per plant, best wall time kept (1)"
    )
    p.add_argument(
        "--plants", nargs="+", choices=PLANTS, default=list(PLANTS), help="plants to walk (both)"
    )
    p.add_argument("--json", type=Path, default=None, help="also write the metrics to this file")
    return p


def main(argv=None) -> int:
    """Run the benchmark; return the exit status."""
    args = build_parser().parse_args(argv)
    plants = [n for n in PLANTS if n in args.plants]
    robot = RobotModel.from_file(WalkConfig().model_file())
    print(f"walk benchmark: {args.duration:g} s default walk, repeat {args.repeat}")
    results: dict = {}
    for _ in range(args.repeat):
        for name in plants:  # interleaved, so drifts of the machine hit both alike
            _, m = walk_metrics(name, args.duration, robot)
            if name not in results or m["wall_time"] < results[name]["wall_time"]:
                results[name] = m
            print(f"  {name:8s} wall {m['wall_time']:.2f} s", flush=True)
    print()
    print(metrics_table(results))
    if len(results) == 2:
        ratio = results["impulse"]["wall_time"] / results["drake"]["wall_time"]
        verdict = "met" if ratio <= 1.0 else "not met"
        print(f"\nwall-time ratio impulse / drake = {ratio:.3f} (target <= 1.0: {verdict})")
    if "impulse" in results:
        rtf = results["impulse"]["real_time_factor"]
        verdict = "met" if rtf >= 2.0 else "not met"
        print(f"impulse plant real-time factor = {rtf:.2f} (issue 4 target >= 2: {verdict})")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        keep = {n: {k: m[k] for k in m if k != "touchdown_times"} for n, m in results.items()}
        args.json.write_text(json.dumps(keep, indent=2, sort_keys=True))
        print(f"metrics written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
