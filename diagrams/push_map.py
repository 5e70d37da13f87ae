#!/usr/bin/env python3
"""The push map: the largest push the walking robot survives, per gait phase and direction.

    python diagrams/push_map.py [--plant impulse] [--step 4] [--resolution 0.25]
        [--max-impulse 32] [--phases ds 20 50 80] [--directions 8] [--adaptation]
        [--arm-swing] [--touchdown contact] [--step-timing] [--set KEY=VALUE ...]
        [--workers N | --scheduler ADDRESS]
        [--out results/push_map]

The default walk (0.25 m/s, 0.5 s/step) is pushed once at the torso (the base link) for 0.1
s, horizontally, starting at a phase of step --step (default 4, right stance, t = 3 s): "ds"
(the start of its double support) or a percentage of its swing; in one of --directions
directions (0 deg = +x forward, 90 deg = +y left, counter-clockwise). A push of impulse J [N
s] is a force J / 0.1 s. The robot survives a push when its walk completes 4 s after the
push without a fall (DESIGN's one definition) and walks on (mean speed over the last 2 s
within 50 % of the command). Per cell, the survived impulse is found by bisection to
--resolution between 0 and --max-impulse (a cell that survives the max is reported as ">=
max"); every walk is one Dask task, each bisection round one sweep over the open cells (all
rounds on one cluster). Writes results.csv and sweep.json (every walk), push_map.csv (a row
per cell) and push_map.png (polar maps per phase) in --out; prints the table, the worst cell
last. --adaptation walks with the step adjustment on (`gait.adaptation`; default: the
paper's planner), --arm-swing with the arm swing (`gait.arm_swing`), --touchdown contact
with the swing ended by the sole's contact (`gait.touchdown`), --step-timing with the
swing shortened when its landing is out of reach (`gait.step_timing`, with --adaptation);
--set KEY=VALUE sets any other config field of every walk (e.g. posture.push_yield=0).
Exit status 0, 2 bad arguments (or an --out folder that holds another sweep's runs), 130
interrupted.
"""

from __future__ import annotations

import csv
import math
import sys
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_drake.cli import (
    ScriptParser,
    add_set_argument,
    controller_label,
    positive,
    positive_int,
    settings_of,
)
from biped_drake.config import WalkConfig
from biped_drake.model.robot import RobotModel
from biped_drake.sweep import add_sweep_arguments, run_sweep, setup_errors_exit
from biped_drake.walking.task import walk_task

PUSH_DURATION = 0.1  # [s] of each push (the issue: 0.1 s at the torso)
AFTER = 4.0  # [s] the walk goes on after the push


@dataclass
class Cell:
    """One (phase, direction) cell of the map and its bisection interval [lo, hi] [N s]."""

    phase: str  # "ds" or the swing percentage
    angle: float  # [deg] direction of the push in the horizontal plane
    t_push: float  # [s] push start
    lo: float = 0.0  # survived
    hi: float = math.inf  # fell (inf: not found yet)
    walks: int = 0

    def open(self, resolution: float, cap: float) -> bool:
        """Return True while the bisection has not reached the resolution."""
        return self.hi - self.lo > resolution and self.lo < cap

    def next_impulse(self, cap: float) -> float:
        """Return the impulse [N s] of the cell's next walk (the cap first)."""
        return cap if math.isinf(self.hi) else 0.5 * (self.lo + self.hi)


def push_time(phase: str, step: int) -> float:
    """Return the push start [s] of a phase ("ds" or a swing percentage) of a default step."""
    g = WalkConfig().gait
    t_step = g.start_time + step * g.step_period
    if phase == "ds":
        return t_step
    return t_step + g.double_support + float(phase) / 100.0 * (g.step_period - g.double_support)


def params_of(
    cell: Cell,
    impulse: float,
    plant: str,
    adaptation: bool = False,
    arm_swing: bool = False,
    touchdown: str = "time",
    step_timing: bool = False,
) -> dict:
    """Return the walk_task params of one push of the cell (gait.arm_swing and
    gait.step_timing only when on, gait.touchdown only when not "time": the runs' ids
    unchanged otherwise)."""
    f = impulse / PUSH_DURATION
    a = math.radians(cell.angle)
    fx, fy = round(f * math.cos(a), 9) + 0.0, round(f * math.sin(a), 9) + 0.0
    return (
        {
            "plant": plant,
            "duration": round(cell.t_push + PUSH_DURATION + AFTER, 9),
            "push": f"{cell.t_push:g},{fx:g},{fy:g},0,{PUSH_DURATION:g}",
            "gait.adaptation": adaptation,
        }
        | ({"gait.arm_swing": True} if arm_swing else {})
        | ({"gait.touchdown": touchdown} if touchdown != "time" else {})
        | ({"gait.step_timing": True} if step_timing else {})
    )


def survived(row: dict, velocity: float) -> bool:
    """Return True when a pushed walk completed and walks on at the commanded speed."""
    speed = row.get("mean_speed")
    return (
        row["outcome"] == "completed"
        and speed is not None
        and abs(speed - velocity) < 0.5 * velocity
    )


def build_parser() -> ScriptParser:
    """Return the command-line parser."""
    p = ScriptParser(prog="push_map.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--plant", choices=("impulse", "drake"), default="impulse")
    p.add_argument("--step", type=positive_int, default=4, help="the pushed step (4: t = 3 s)")
    p.add_argument("--resolution", type=positive, default=0.25, help="bisection [N s] (0.25)")
    p.add_argument("--max-impulse", type=positive, default=32.0, help="largest push [N s] (32)")
    p.add_argument(
        "--phases", nargs="+", default=["ds", "20", "50", "80"], metavar="PHASE",
        help="ds (double support) or swing percentages (ds 20 50 80)",
    )  # fmt: skip
    p.add_argument("--directions", type=positive_int, default=8, help="directions (8)")
    p.add_argument("--adaptation", action="store_true", help="step adjustment on (gait.adaptation)")
    p.add_argument("--arm-swing", action="store_true", help="arm swing on (gait.arm_swing)")
    p.add_argument(
        "--touchdown", choices=("time", "contact"), default="time",
        help="when a swing ends (gait.touchdown; time)",
    )  # fmt: skip
    p.add_argument(
        "--step-timing", action="store_true",
        help="swings shortened when the landing is out of reach (gait.step_timing)",
    )  # fmt: skip
    add_set_argument(p)
    add_sweep_arguments(p, default_out="results/push_map")
    return p


def _check_phases(parser, phases) -> None:
    for phase in phases:
        if phase != "ds":
            try:
                ok = 0.0 <= float(phase) < 100.0
            except ValueError:
                ok = False
            if not ok:
                parser.error(
                    f"argument --phases: {phase!r} is not 'ds' or a percentage in [0, 100)"
                )


def bisect(cells, args, session) -> list:
    """Run the bisection rounds (one sweep each) until every cell is resolved; return rows."""
    v = WalkConfig().gait.velocity
    rows_all = []
    while True:
        todo = [c for c in cells if c.open(args.resolution, args.max_impulse)]
        if not todo:
            return rows_all
        runs = {}
        for c in todo:
            J = c.next_impulse(args.max_impulse)
            runs[f"{c.phase}/{c.angle:g}/{J:g}"] = params_of(
                c,
                J,
                args.plant,
                args.adaptation,
                args.arm_swing,
                args.touchdown,
                args.step_timing,
            ) | dict(args.set)
        result = run_sweep(
            runs, walk_task, args.out, workers=args.workers, scheduler=args.scheduler,
            retries=args.retries, session=session,
        )  # fmt: skip
        rows_all += result.rows
        if result.interrupted:
            raise KeyboardInterrupt
        by_id = {r["id"]: r for r in result.rows}
        for c in todo:
            J = c.next_impulse(args.max_impulse)
            row = by_id[f"{c.phase}/{c.angle:g}/{J:g}"]
            c.walks += 1
            if survived(row, v):
                c.lo = J
            else:
                c.hi = J


def describe(angle: float) -> str:
    """Return the push direction's name for the right-stance step (left = outward)."""
    names = {0: "+x fwd", 45: "fwd-left", 90: "+y left (out)", 135: "back-left", 180: "-x back",
             225: "back-right", 270: "-y right (in)", 315: "fwd-right"}  # fmt: skip
    return names.get(int(round(angle)) % 360, f"{angle:g} deg")


def write_table(cells, path: Path, cap: float) -> None:
    """Write push_map.csv: a row per cell (phase, angle, survived, fell, walks)."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["phase", "angle_deg", "direction", "t_push", "survived_Ns", "fell_Ns",
                    "at_least_max", "walks"])  # fmt: skip
        for c in cells:
            fell = "" if math.isinf(c.hi) else f"{c.hi:g}"
            w.writerow([c.phase, f"{c.angle:g}", describe(c.angle), f"{c.t_push:g}",
                        f"{c.lo:g}", fell, c.lo >= cap, c.walks])  # fmt: skip


def plot(cells, phases, path: Path, cap: float, plant: str, label: str = "") -> Path:
    """Save push_map.png: per phase a polar plot of the survived impulse per direction."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.6 * len(phases), 4.0))
    for k, phase in enumerate(phases):
        ax = fig.add_subplot(1, len(phases), k + 1, projection="polar")
        mine = sorted((c for c in cells if c.phase == phase), key=lambda c: c.angle)
        th = np.radians([c.angle for c in mine] + [mine[0].angle])
        J = [c.lo for c in mine] + [mine[0].lo]
        ax.plot(th, J, "o-", color="tab:blue")
        ax.fill(th, J, color="tab:blue", alpha=0.25)
        ax.set_ylim(0, cap)
        title = "double support" if phase == "ds" else f"{phase} % of swing"
        ax.set_title(f"{title}\nmin {min(c.lo for c in mine):g} N s", fontsize="medium")
    fig.suptitle(
        f"Survived push [N s] by direction (0 deg: forward; {plant}{label})", fontsize="medium"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def main(argv=None) -> int:
    """Run the push map; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    settings_of(parser, args)  # a bad --set: exit status 2 before any walk
    _check_phases(parser, args.phases)
    angles = [360.0 * i / args.directions for i in range(args.directions)]
    cells = [Cell(ph, a, push_time(ph, args.step)) for ph in args.phases for a in angles]
    out = Path(args.out)
    from biped_drake.sweep.cluster import open_client

    try:
        with setup_errors_exit(parser.prog), ExitStack() as stack:
            session = None
            if args.workers != 0:
                session = stack.enter_context(
                    open_client(args.workers, args.scheduler, args.retries)
                )
            bisect(cells, args, session)
    except KeyboardInterrupt:
        print("push_map.py: interrupted (finished walks are in results.csv)", file=sys.stderr)
        return 130
    write_table(cells, out / "push_map.csv", args.max_impulse)
    print(f"{'phase':>6s} {'direction':>14s}  survived [N s]  (dv [m/s], walks)")
    mass = RobotModel.from_file(WalkConfig().model_file()).total_mass  # [kg]: dv = J / m
    for c in sorted(cells, key=lambda c: -c.lo):
        at_least = ">= " if c.lo >= args.max_impulse else ""
        print(f"{c.phase:>6s} {describe(c.angle):>14s}  {at_least}{c.lo:6.2f}"
              f"         ({c.lo / mass:.3f}, {c.walks})")  # fmt: skip
    worst = min(cells, key=lambda c: c.lo)
    label = controller_label(args)
    figure = plot(cells, args.phases, out / "push_map.png", args.max_impulse, args.plant, label)
    print(f"figure: {figure}")
    print(f"worst cell: {worst.phase} {describe(worst.angle)}: {worst.lo:g} N s "
          f"(dv {worst.lo / mass:.3f} m/s)")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
