#!/usr/bin/env python3
"""Benchmark: the default walk on ImpulsePlant and on DrakePlant (MultibodyPlant, SAP), one run.

The same configuration (`biped_drake.config.WalkConfig` defaults: the paper's 0.25 m/s,
0.5 s/step, 10 s) is walked once with `config.plant = "impulse"` (the paper's simulator) and
once with `config.plant = "drake"` (`biped_drake.drake_plant.DrakePlant`: a discrete
MultibodyPlant with SAP, contact at the same sole corners, the same friction and time step),
by `biped_drake.diagram.run_walk`, which times the simulation loop only (not the build).
Printed side by side: wall time, real-time factor (simulated / wall time), the wall-time
ratio impulse / drake (the issue's target: <= 1.0, the paper's simulator no slower than
Drake's), and the metrics of `biped_drake.report.compute_metrics` with two contact metrics
computed here from the log:

- foot slip [mm]: the largest horizontal displacement of a supporting sole's center from
  where it was at the start of its support phase (a phase: consecutive samples in which the
  schedule has that foot in support and it carries more than 5 % of the weight);
- lowest sole corner [mm]: the minimum height over the run of the robot's contact points
  (the collision-box vertices): negative = penetration into the ground.

If `biped_drake.diagram.make_plant` cannot build the "drake" plant yet, this script
replaces it, for this process only, by one that builds DrakePlant from the config (and says
so). Exit status 0; 2 for bad arguments (a one-line error).

    python benchmarks/walk.py [--duration 10] [--repeat 1] [--plants impulse drake]
                              [--json results/walk_benchmark.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from biped_drake import diagram
from biped_drake.cli import ScriptParser, positive, positive_int
from biped_drake.config import WalkConfig
from biped_drake.drake_plant import DrakePlant
from biped_drake.robot import RobotModel

PLANTS = ("impulse", "drake")
SUPPORT_LOAD = 0.05  # a supporting foot carries more than this fraction of the weight
G = 9.81  # [m/s^2]
DOUBLE, RIGHT, LEFT = 0, 1, 2  # log["support"] codes (DESIGN)


def _drake_make_plant(config: WalkConfig, robot: RobotModel):
    """Return DrakePlant for config.plant == "drake" (the lead's make_plant change)."""
    c = config.contact
    return DrakePlant(
        robot, time_step=config.time_step, friction=c.friction, restitution=c.restitution
    )


def ensure_drake_plant() -> str:
    """Make diagram.make_plant build "drake"; return how ("built in" or "patched")."""
    config = WalkConfig(plant="drake", duration=1.0)
    robot = RobotModel.from_file(config.model_file())
    try:
        diagram.make_plant(config, robot)
        return "built in (biped_drake.diagram.make_plant)"
    except ValueError:
        original = diagram.make_plant

        def make_plant(config, robot):
            if config.plant == "drake":
                return _drake_make_plant(config, robot)
            return original(config, robot)

        diagram.make_plant = make_plant
        return "patched by benchmarks/walk.py (make_plant does not build 'drake' yet)"


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Return [start, stop) index pairs of the runs of True in a boolean array."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(int)))
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True))


def foot_slip(log, robot: RobotModel) -> dict:
    """Return the horizontal slip of supporting soles: max and mean over support phases [m]."""
    weight = robot.total_mass * G
    support = np.asarray(log["support"])
    slips = []
    sides = ((RIGHT, "foot_right", "wrench_right"), (LEFT, "foot_left", "wrench_left"))
    for code, p_key, w_key in sides:
        p = np.asarray(log[p_key])[:, :2]
        loaded = np.asarray(log[w_key])[:, 2] > SUPPORT_LOAD * weight
        for a, b in _runs(((support == DOUBLE) | (support == code)) & loaded):
            slips.append(float(np.linalg.norm(p[a:b] - p[a], axis=1).max()))
    return {
        "foot_slip_max": max(slips) if slips else None,
        "foot_slip_mean": float(np.mean(slips)) if slips else None,
        "support_phases": len(slips),
    }


def lowest_contact_point(log, robot: RobotModel) -> float:
    """Return the lowest height [m] reached by any contact point (box vertex) in the log."""
    X = np.asarray(log["x"])
    return float(min(robot.contact_points_W(robot.kinematics(x))[:, 2].min() for x in X))


def walk(plant: str, duration: float, robot: RobotModel) -> tuple[dict, dict]:
    """Walk the default configuration on plant for duration [s]; return (log, metrics)."""
    config = WalkConfig(plant=plant, duration=duration)
    result = diagram.run_walk(config)
    log, metrics = result.log, dict(result.metrics)
    metrics.update(foot_slip(log, robot))
    metrics["lowest_contact_point"] = lowest_contact_point(log, robot)
    return log, metrics


ROWS = (  # (label, key, scale, format)
    ("wall time [s]", "wall_time", 1.0, ".2f"),
    ("real-time factor [-]", "real_time_factor", 1.0, ".3f"),
    ("simulated [s]", "duration", 1.0, ".3f"),
    ("fell", "fell", None, ""),
    ("steps", "steps", None, ""),
    ("mean speed [m/s]", "mean_speed", 1.0, ".4f"),
    ("COM RMS error [mm]", "com_rms_error", 1e3, ".2f"),
    ("ZMP margin min [mm]", "zmp_margin_min", 1e3, ".2f"),
    ("ZMP outside fraction [-]", "zmp_outside_fraction", 1.0, ".4f"),
    ("foot slip max [mm]", "foot_slip_max", 1e3, ".3f"),
    ("foot slip mean [mm]", "foot_slip_mean", 1e3, ".3f"),
    ("lowest sole corner [mm]", "lowest_contact_point", 1e3, ".3f"),
    ("max tilt [deg]", "max_tilt_deg", 1.0, ".2f"),
)


def _cell(value, scale, spec) -> str:
    if value is None:
        return "-"
    if scale is None or isinstance(value, bool):
        return str(value)
    return format(value * scale, spec)


def table(results: dict) -> str:
    """Return the metrics of each plant side by side (and drake - impulse when both ran)."""
    names = list(results)
    both = names == list(PLANTS)
    head = f"{'metric':<28}" + "".join(f"{n:>14}" for n in names)
    head += f"{'drake-impulse':>16}" if both else ""
    lines = [head, "-" * len(head)]
    for label, key, scale, spec in ROWS:
        vals = [results[n].get(key) for n in names]
        line = f"{label:<28}" + "".join(f"{_cell(v, scale, spec):>14}" for v in vals)
        if both and scale is not None and None not in vals and not isinstance(vals[0], bool):
            line += f"{_cell(vals[1] - vals[0], scale, spec):>16}"
        lines.append(line)
    return "\n".join(lines)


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
    how = ensure_drake_plant() if "drake" in plants else "-"
    robot = RobotModel.from_file(WalkConfig().model_file())
    print(f"walk benchmark: {args.duration:g} s default walk, repeat {args.repeat}")
    print(f"drake plant: {how}")
    results: dict = {}
    for _ in range(args.repeat):
        for name in plants:  # interleaved, so drifts of the machine hit both alike
            _, m = walk(name, args.duration, robot)
            if name not in results or m["wall_time"] < results[name]["wall_time"]:
                results[name] = m
            print(f"  {name:8s} wall {m['wall_time']:.2f} s", flush=True)
    print()
    print(table(results))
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
