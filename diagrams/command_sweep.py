#!/usr/bin/env python3
"""Walking acceptance over a grid of commands (velocity x step period) on each plant, on Dask.

    python diagrams/command_sweep.py [--plants impulse drake] [--velocities 0 0.1 ...]
        [--periods 0.4 0.45 ...] [--duration 10] [--adaptation] [--step-timing]
        [--set KEY=VALUE ...] [--workers N | --scheduler ADDRESS] [--out results/command_sweep]

Every (plant, v, T) is one 10 s walk (`biped_drake.walking.task.walk_task`, one Dask task
each); a walk passes the default walk's acceptance when it completes without a fall, its mean
speed over the last 5 s is within 10 % of v (2 cm/s at v = 0), its COM RMS error is under
1 cm, its ZMP stays inside the support polygon and its lateral drift is under 0.15 m. Writes
results.csv and sweep.json (biped_drake.sweep) and command_sweep.png (a pass/fail map per
plant with the ZMP margins) in --out; a rerun with the same --out skips the walks done.
--adaptation: the step adjustment on (`gait.adaptation`); --step-timing: the swing shortened
when its landing is out of reach (`gait.step_timing`, with --adaptation); --set KEY=VALUE any
other config field of every walk. Exit status 0 all pass, 1 some fail, 2 bad arguments, 130
interrupted.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

from biped_drake.cli import ScriptParser, add_set_argument, nonnegative, positive, settings_of
from biped_drake.config import ConfigError
from biped_drake.sweep import add_sweep_arguments, run_sweep_from_args, setup_errors_exit
from biped_drake.walking.task import config_from_params, walk_task

PLANTS = ("impulse", "drake")


def acceptance(row: dict, velocity: float) -> list[str]:
    """Return the failed acceptance checks of a sweep row (empty: it passed)."""
    if row["outcome"] != "completed":
        return [row["outcome"]]
    failed = []
    speed, com, zmp, drift = (row.get(k) for k in ("mean_speed", "com_rms_error",
                                                   "zmp_margin_min", "lateral_drift"))  # fmt: skip
    if speed is None or not abs(speed - velocity) < max(0.1 * velocity, 0.02):
        failed.append("speed")
    if com is None or not com < 0.01:
        failed.append("COM")
    if zmp is None or not zmp > 0.0:
        failed.append("ZMP")
    if drift is None or not abs(drift) < 0.15:
        failed.append("drift")
    return failed


def build_parser() -> ScriptParser:
    """Return the command-line parser."""
    p = ScriptParser(prog="command_sweep.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--plants", nargs="+", choices=PLANTS, default=list(PLANTS))
    p.add_argument(
        "--velocities", nargs="+", type=nonnegative, default=[0.0, 0.1, 0.2, 0.3, 0.4],
        metavar="M_PER_S", help="commanded velocities [m/s] (0 0.1 0.2 0.3 0.4)",
    )  # fmt: skip
    p.add_argument(
        "--periods", nargs="+", type=positive, default=[0.4, 0.45, 0.5, 0.55, 0.6],
        metavar="S", help="step periods [s] (0.4 0.45 0.5 0.55 0.6)",
    )  # fmt: skip
    p.add_argument("--duration", type=positive, default=10.0, help="simulated s per walk (10)")
    p.add_argument("--adaptation", action="store_true", help="step adjustment on (gait.adaptation)")
    p.add_argument(
        "--step-timing", action="store_true",
        help="swings shortened when the landing is out of reach (gait.step_timing)",
    )  # fmt: skip
    add_set_argument(p)
    add_sweep_arguments(p, default_out="results/command_sweep")
    return p


def plot(rows: list[dict], path: Path) -> Path:
    """Save the pass/fail map: per plant, velocity x step period cells with the ZMP margin."""
    from matplotlib.figure import Figure

    plants = sorted({r["plant"] for r in rows}, key=PLANTS.index)
    fig = Figure(figsize=(5.0 * len(plants), 4.2))
    for k, plant in enumerate(plants):
        ax = fig.add_subplot(1, len(plants), k + 1)
        mine = [r for r in rows if r["plant"] == plant]
        vs = sorted({r["gait.velocity"] for r in mine})
        Ts = sorted({r["gait.step_period"] for r in mine})
        for r in mine:
            i, j = Ts.index(r["gait.step_period"]), vs.index(r["gait.velocity"])
            ok = not acceptance(r, r["gait.velocity"])
            ax.add_patch(_cell(j, i, "tab:green" if ok else "tab:red"))
            zmp = r.get("zmp_margin_min")
            text = "-" if zmp is None else f"{1e3 * zmp:+.0f} mm"
            ax.text(j, i, text, ha="center", va="center", fontsize="small", color="white")
        ax.set_xlim(-0.5, len(vs) - 0.5)
        ax.set_ylim(-0.5, len(Ts) - 0.5)
        ax.set_xticks(range(len(vs)), [f"{v:g}" for v in vs])
        ax.set_yticks(range(len(Ts)), [f"{T:g}" for T in Ts])
        ax.set_xlabel("commanded velocity [m/s]")
        ax.set_ylabel("step period [s]")
        ax.set_title(f"{plant}: pass (green) / fail (red), min ZMP margin", fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def _cell(x, y, color):
    from matplotlib.patches import Rectangle

    return Rectangle((x - 0.48, y - 0.48), 0.96, 0.96, color=color, alpha=0.85)


def main(argv=None) -> int:
    """Run the sweep; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    settings = settings_of(parser, args)
    runs = []
    for plant, v, T in itertools.product(args.plants, args.velocities, args.periods):
        params = {"plant": plant, "gait.velocity": v, "gait.step_period": T,
                  "duration": args.duration, "gait.adaptation": args.adaptation}  # fmt: skip
        if args.step_timing:  # (only when on: the runs' ids unchanged otherwise)
            params["gait.step_timing"] = True
        params |= settings
        try:
            config_from_params(params)
        except ConfigError as err:
            parser.error(str(err))
        runs.append(params)
    with setup_errors_exit(parser.prog):
        result = run_sweep_from_args(runs, walk_task, args)
    rows = result.rows
    print(f"{'plant':8s} {'v [m/s]':>8s} {'T [s]':>6s}  {'speed':>7s} {'COM RMS':>8s}"
          f" {'ZMP min':>9s} {'drift':>8s}  result")  # fmt: skip
    passed = 0
    for r in rows:
        failed = acceptance(r, r["gait.velocity"])
        passed += not failed
        fmt = lambda v, s, k=1.0: "-" if v is None else format(k * v, s)  # noqa: E731
        print(
            f"{r['plant']:8s} {r['gait.velocity']:8.2f} {r['gait.step_period']:6.2f}  "
            f"{fmt(r['mean_speed'], '7.4f')} {fmt(r['com_rms_error'], '5.2f', 1e3)} mm "
            f"{fmt(r['zmp_margin_min'], '+6.1f', 1e3)} mm {fmt(r['lateral_drift'], '+5.1f', 1e3)}"
            f" mm  {'pass' if not failed else ', '.join(failed)}"
        )
    margins = [(r["zmp_margin_min"], r) for r in rows if r.get("zmp_margin_min") is not None]
    line = f"{passed} of {len(rows)} walks pass"
    if margins:
        low, r = min(margins, key=lambda m: m[0])
        line += (
            f"; tightest ZMP margin {1e3 * low:+.2f} mm ({r['plant']}, {r['gait.velocity']:g} "
            f"m/s, {r['gait.step_period']:g} s/step)"
        )
    if rows:
        print(f"figure: {plot(rows, Path(args.out) / 'command_sweep.png')}")
    print(f"{line}; sweep wall time {result.wall_time:.0f} s")
    if result.interrupted:
        return 130
    return 0 if passed == len(runs) else 1


if __name__ == "__main__":
    sys.exit(main())
