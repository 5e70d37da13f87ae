#!/usr/bin/env python3
"""Walks over ground the controller does not know (or, --known, does): pass/fail and margin
per terrain.

    python diagrams/terrain_sweep.py [--plant impulse] [--duration 10] [--families ...]
        [--adaptation] [--arm-swing] [--touchdown contact] [--step-timing] [--known]
        [--set KEY=VALUE ...]
        [--workers N | --scheduler ADDRESS] [--out results/terrain_sweep]

The default walk (0.25 m/s) over each terrain of the families (every feature starts at x =
0.8 m, which the robot reaches at about t = 4 s): single steps of -8 to +5 cm, slopes of -10
to +10 deg, side slopes of +-3 and +-5 deg, 0.3 m long holes of 1, 3 and 5 cm, random tiles
of +-0.5 to +-2 cm over 0.2 m squares. The controller is blind (it assumes flat ground at z
= 0) unless --known (it is told the terrain: planned footholds, `control.footholds`). A walk
passes when it completes without a fall and its mean speed over the last 5 s is at least 80 %
of the command; its margins: that speed ratio and the minimum ZMP margin. One
Dask task per walk; writes results.csv and sweep.json, terrain_sweep.png (a bar per terrain,
by family) in --out and prints the table. --adaptation: the step adjustment on
(`gait.adaptation`), --arm-swing the arm swing (`gait.arm_swing`), --touchdown contact the
swing ended by the sole's contact (`gait.touchdown`), --step-timing the swing shortened when
its landing is out of reach (`gait.step_timing`, with --adaptation), --set KEY=VALUE any
other config field of every walk (e.g. posture.push_yield=0). Exit status 0 (whatever
passed), 2 bad arguments (or an --out folder that holds another sweep's runs), 130
interrupted.
"""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

from biped_drake.cli import ScriptParser, add_set_argument, controller_label, positive, settings_of
from biped_drake.config import WalkConfig
from biped_drake.sweep import add_sweep_arguments, run_sweep_from_args, setup_errors_exit
from biped_drake.walking.task import walk_task

FAMILIES = {
    "step": [f"step:{h / 100:g}" for h in range(-8, 6) if h != 0],
    "slope": [f"slope:{d}" for d in (-10, -8, -6, -4, -2, 2, 4, 6, 8, 10)],
    "side-slope": [f"side-slope:{d}" for d in (-5, -3, 3, 5)],
    "hole": [f"hole:{d / 100:g},0.3" for d in (1, 3, 5)],
    "tiles": [f"tiles:{a / 1000:g},0.2,1" for a in (5, 10, 15, 20)],
}
SPEED_RATIO = 0.8  # a blind walk passes at >= 80 % of the commanded speed (issue 13's bar)


def passed(row: dict, velocity: float) -> bool:
    """Return True when the walk completed at >= SPEED_RATIO of the commanded speed."""
    speed = row.get("mean_speed")
    return row["outcome"] == "completed" and speed is not None and speed >= SPEED_RATIO * velocity


def build_parser() -> ScriptParser:
    """Return the command-line parser."""
    p = ScriptParser(prog="terrain_sweep.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--plant", choices=("impulse", "drake"), default="impulse")
    p.add_argument("--duration", type=positive, default=10.0, help="simulated s per walk (10)")
    p.add_argument("--adaptation", action="store_true", help="step adjustment on (gait.adaptation)")
    p.add_argument("--arm-swing", action="store_true", help="arm swing on (gait.arm_swing)")
    p.add_argument(
        "--known", action="store_true",
        help="tell the controller the terrain (planned footholds; default: blind)",
    )  # fmt: skip
    p.add_argument(
        "--touchdown", choices=("time", "contact"), default="time",
        help="when a swing ends (gait.touchdown; time)",
    )  # fmt: skip
    p.add_argument(
        "--step-timing", action="store_true",
        help="swings shortened when the landing is out of reach (gait.step_timing)",
    )  # fmt: skip
    add_set_argument(p)
    p.add_argument(
        "--families", nargs="+", choices=list(FAMILIES), default=list(FAMILIES),
        help="terrain families (all)",
    )  # fmt: skip
    add_sweep_arguments(p, default_out="results/terrain_sweep")
    return p


def _at(row: dict) -> str:
    """Return " T s", the end time of a walk that did not complete ("" when the row has none:
    a run whose task raised, its reason in results.csv)."""
    end = row.get("end_time")
    return "" if end is None else f" {float(end):.1f} s"


def plot(
    rows: list[dict], velocity: float, path: Path, plant: str, known: bool = False, label: str = ""
) -> Path:
    """Save terrain_sweep.png: per family the speed ratio of each terrain, colored pass/fail;
    label: the controller's options in the titles (`cli.controller_label`)."""
    from matplotlib.figure import Figure

    families = [f for f in FAMILIES if any(r["terrain"] in FAMILIES[f] for r in rows)]
    fig = Figure(figsize=(13, 2.6 * len(families)))
    for k, fam in enumerate(families):
        ax = fig.add_subplot(len(families), 1, k + 1)
        mine = [r for r in rows if r["terrain"] in FAMILIES[fam]]
        labels = [r["terrain"].split(":", 1)[1] for r in mine]
        # a walk that did not complete has no speed to show: its bar is empty, labelled
        ratio = [
            (r.get("mean_speed") or 0.0) / velocity if r["outcome"] == "completed" else 0.0
            for r in mine
        ]
        colors = ["tab:green" if passed(r, velocity) else "tab:red" for r in mine]
        ax.bar(range(len(mine)), ratio, color=colors)
        for i, r in enumerate(mine):
            if r["outcome"] != "completed":
                ax.text(i, 0.05, f"{r['outcome']}{_at(r)}".replace(" ", "\n", 1), ha="center",
                        fontsize="x-small", color="tab:red")  # fmt: skip
        ax.axhline(SPEED_RATIO, color="k", lw=0.8, ls="--")
        ax.set_xticks(range(len(mine)), labels, fontsize="small")
        ax.set_ylim(0, 1.3)
        ax.set_ylabel("speed / command")
        title = (
            f"{fam} ({'known' if known else 'blind'}, {plant} plant{label}): speed / command; "
            "green passes, red text: fell"
        )
        # a long controller label wraps instead of running off the figure's edge
        ax.set_title(textwrap.fill(title, 150), fontsize="medium", loc="left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def runs_of(args, specs: list[str]) -> list[dict]:
    """Return the sweep's runs (walk params) of the parsed args, one per terrain spec."""
    return [
        {"plant": args.plant, "duration": args.duration, "terrain": s, "blind": not args.known,
         "gait.adaptation": args.adaptation}
        | ({"gait.arm_swing": True} if args.arm_swing else {})
        | ({"gait.touchdown": "contact"} if args.touchdown == "contact" else {})
        | ({"gait.step_timing": True} if args.step_timing else {})
        | dict(args.set)
        for s in specs
    ]  # fmt: skip


def main(argv=None) -> int:
    """Run the terrain sweep; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    settings_of(parser, args)  # a bad --set: exit status 2 before any walk
    v = WalkConfig().gait.velocity
    specs = [s for fam in args.families for s in FAMILIES[fam]]
    runs = runs_of(args, specs)
    with setup_errors_exit(parser.prog):
        result = run_sweep_from_args(runs, walk_task, args)
    rows = sorted(result.rows, key=lambda r: specs.index(r["terrain"]))
    print(f"{'terrain':22s} {'result':>7s} {'outcome':>12s} {'speed':>7s} {'ZMP min':>9s}")
    for r in rows:
        zmp = r.get("zmp_margin_min")
        speed = r.get("mean_speed")
        end = "" if r["outcome"] == "completed" else _at(r)
        print(
            f"{r['terrain']:22s} {'pass' if passed(r, v) else 'FAIL':>7s} "
            f"{r['outcome'] + end:>12s} {'-' if speed is None else f'{speed:.3f}':>7s} "
            f"{'-' if zmp is None else f'{1e3 * zmp:+.1f} mm':>9s}"
        )
    n = sum(passed(r, v) for r in rows)
    if rows:
        fig = plot(
            rows, v, Path(args.out) / "terrain_sweep.png", args.plant, args.known,
            controller_label(args),
        )  # fmt: skip
        print(f"figure: {fig}")
    kind = "known-terrain" if args.known else "blind"
    print(f"{n} of {len(rows)} {kind} walks pass; sweep wall time {result.wall_time:.0f} s")
    return 130 if result.interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
