#!/usr/bin/env python3
"""Benchmark: a 16-walk sweep on 1 vs 2 local Dask workers, the speed-up, in one run.

    python benchmarks/sweep.py [--runs 16] [--duration 2] [--workers 2]

Each run of the sweep is a short default walk (`walking.task.walk_task`; the commanded
velocity varies per run so the runs differ). The same sweep is run on a LocalCluster of 1
worker and of --workers workers, each timed as a whole (cluster start-up, the workers'
imports and numba cache loads, the walks, shut-down), into fresh folders; prints both wall
times and the ratio (the issue's target on this 2-core machine: >= 1.8), and checks that the
two sweeps' metrics are identical (the runs are deterministic). Exit status 0, 2 for bad
arguments.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from biped_drake.cli import ScriptParser, positive, positive_int
from biped_drake.sweep import run_sweep
from biped_drake.walking.task import ROW_METRICS, walk_task


def build_parser() -> ScriptParser:
    """Return the command-line parser."""
    p = ScriptParser(prog="sweep.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=positive_int, default=16, help="walks in the sweep (16)")
    p.add_argument("--duration", type=positive, default=4.0, help="simulated s per walk (4)")
    p.add_argument("--workers", type=positive_int, default=2, help="workers compared to 1 (2)")
    return p


def timed_sweep(runs, workers: int, out: Path) -> tuple[float, list[dict]]:
    """Return (wall time [s] of the whole sweep, its rows) on a new LocalCluster."""
    start = time.perf_counter()
    result = run_sweep(runs, walk_task, out, workers=workers, progress=False)
    return time.perf_counter() - start, result.rows


def main(argv=None) -> int:
    """Run the benchmark; return the exit status."""
    args = build_parser().parse_args(argv)
    runs = [
        {
            "duration": args.duration,
            "gait.velocity": round(0.1 + 0.2 * i / max(args.runs - 1, 1), 6),
        }
        for i in range(args.runs)
    ]
    with tempfile.TemporaryDirectory() as tmp:
        t1, rows1 = timed_sweep(runs, 1, Path(tmp) / "one")
        tn, rowsn = timed_sweep(runs, args.workers, Path(tmp) / "many")
    same = all(
        a[k] == b[k] for a, b in zip(rows1, rowsn, strict=True) for k in ("outcome", *ROW_METRICS)
        if k != "real_time_factor"
    )  # fmt: skip
    ratio = t1 / tn
    verdict = "met" if ratio >= 1.8 else "not met"
    print(f"{args.runs} walks of {args.duration:g} s (whole sweeps: cluster start-up included)")
    print(f"  1 worker : {t1:7.1f} s")
    print(f"  {args.workers} workers: {tn:7.1f} s")
    print(f"speed-up {ratio:.2f} (target >= 1.8 on 2 cores: {verdict}); identical metrics: {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
