#!/usr/bin/env python3
"""Sweep the walking command: every (velocity, step period) of a grid, on each plant.

Each grid point is a walk of --duration s with the default configuration but for
`gait.velocity` and `gait.step_period`, judged by the default walk's acceptance
(tests/test_walk.py): no fall; mean forward COM speed over the last 5 s within 10 % of the
command (2 cm/s at 0); horizontal COM tracking RMS error < 1 cm; the ZMP of the applied
wrenches inside the support polygon (margin > 0); lateral drift < 0.15 m. Prints one row
per walk and a last line with the number that passed and the tightest ZMP margin.

    python diagrams/command_sweep.py                                  # 5 x 5 grid, both plants
    python diagrams/command_sweep.py --plants impulse --velocities 0 0.4 --periods 0.4 0.6

Exit status 0 when every walk passes, 1 when some fails, 2 for bad arguments (one line).
"""

from __future__ import annotations

import itertools
import sys
import time

from biped_drake.cli import ScriptParser, nonnegative, positive
from biped_drake.config import ConfigError, WalkConfig
from biped_drake.walking.run import run_walk

PLANTS = ("impulse", "drake")


def acceptance(m: dict, velocity: float) -> list[str]:
    """Return the failed acceptance checks of a walk's metrics (empty: it passed)."""
    failed = []
    if m["fell"]:
        failed.append("fell")
    if not abs(m["mean_speed"] - velocity) < max(0.1 * velocity, 0.02):
        failed.append("speed")
    if not m["com_rms_error"] < 0.01:
        failed.append("COM")
    if m["zmp_margin_min"] is None or not m["zmp_margin_min"] > 0.0:
        failed.append("ZMP")
    if not abs(m["lateral_drift"]) < 0.15:
        failed.append("drift")
    return failed


def build_parser() -> ScriptParser:
    """Return the command-line parser."""
    p = ScriptParser(description=__doc__.split("\n\n")[0])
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
    return p


def main(argv=None) -> int:
    """Run the sweep; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configs = []
    for plant, v, T in itertools.product(args.plants, args.velocities, args.periods):
        config = WalkConfig(duration=args.duration, plant=plant, verify_every=0)
        config.gait.velocity, config.gait.step_period = v, T
        try:
            config.validate()
        except ConfigError as err:
            parser.error(str(err))
        configs.append(config)
    start = time.perf_counter()
    passed, margins = 0, []
    print(f"{'plant':8s} {'v [m/s]':>8s} {'T [s]':>6s}  {'speed':>7s} {'COM RMS':>8s}"
          f" {'ZMP min':>8s} {'drift':>7s}  result")  # fmt: skip
    for config in configs:
        m = run_walk(config).metrics
        failed = acceptance(m, config.gait.velocity)
        passed += not failed
        if m["zmp_margin_min"] is not None:
            margins.append((m["zmp_margin_min"], config.plant, config.gait))
        zmp = "-" if m["zmp_margin_min"] is None else f"{1e3 * m['zmp_margin_min']:+.1f} mm"
        print(
            f"{config.plant:8s} {config.gait.velocity:8.2f} {config.gait.step_period:6.2f}  "
            f"{m['mean_speed']:7.4f} {1e3 * m['com_rms_error']:5.2f} mm {zmp:>8s} "
            f"{1e3 * m['lateral_drift']:+5.1f} mm  {'pass' if not failed else ', '.join(failed)}",
            flush=True,
        )
    line = f"{passed} of {len(configs)} walks pass"
    if margins:
        low, plant, gait = min(margins, key=lambda r: r[0])
        line += (
            f"; tightest ZMP margin {1e3 * low:+.2f} mm ({plant}, {gait.velocity:g} m/s, "
            f"{gait.step_period:g} s/step)"
        )
    print(f"{line}; wall time {time.perf_counter() - start:.0f} s")
    return 0 if passed == len(configs) else 1


if __name__ == "__main__":
    sys.exit(main())
