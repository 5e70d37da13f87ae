#!/usr/bin/env python3
"""Benchmark: the run's figures (`biped_drake.report.write_figures`), each timed, one run.

    python benchmarks/figures.py [--log FILE] [--duration 10] [--repeat 3]
                                 [--reference REV] [--out DIR] [--no-cold]

The log: FILE (a results folder's log.npz) or else a default walk (`WalkConfig` defaults) of
--duration s by `biped_drake.run_walk`; the robot: the default model's RobotModel. Timed,
best of --repeat:

- each figure function alone (plot_zmp, plot_com, plot_forces, plot_snapshots), warm (after
  one call in this process: matplotlib imported, fonts loaded);
- write_figures warm, serial (workers=1) and as `diagrams/walk.py` calls it (default
  workers);
- write_figures cold: the first call in a fresh Python process that has imported
  biped_drake.report and loaded the robot and the log but not matplotlib, as in
  `diagrams/walk.py` (matplotlib's import and first draw included).

The reference: the figures.py and snapshots.py of git revision --reference REV (default
f8aecff, before the figures were sped up; "none": no reference), loaded as modules and timed
the same way in the same run, interleaved with this tree's; ratio = this / reference (the
machine is noisy: compare ratios, not times across runs). Then the PNGs both wrote from the
log are compared: pixel size, the fraction of pixels that differ, the mean absolute
difference (0-255 scale).

Exit status 0; 2 for bad arguments (a one-line error).
"""

from __future__ import annotations

import argparse
import inspect
import json
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

from biped_drake.cli import ScriptParser, positive, positive_int

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ("zmp.png", "com.png", "forces.png", "snapshots.png")
DEFAULT_REFERENCE = "f8aecff"


def build_parser() -> ScriptParser:
    """Return the command-line parser."""
    p = ScriptParser(prog="figures.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--log", type=Path, help="a log.npz to plot (default: walk --duration s)")
    p.add_argument("--duration", type=positive, default=10.0, help="simulated s to walk (10)")
    p.add_argument("--repeat", type=positive_int, default=3, help="timing repeats (3)")
    p.add_argument(
        "--reference",
        default=DEFAULT_REFERENCE,
        help=f"git revision of the reference figures ({DEFAULT_REFERENCE}; none: no reference)",
    )
    p.add_argument("--out", type=Path, help="folder for the PNGs (default: a temporary one)")
    p.add_argument("--no-cold", action="store_true", help="skip the fresh-process timings")
    p.add_argument("--cold-child", choices=("this", "reference"), help=argparse.SUPPRESS)
    return p


class Impl:
    """One implementation of the figures: its figure functions and its write_figures."""

    def __init__(self, name: str, figures, snapshots):
        self.name, self.figures, self.snapshots = name, figures, snapshots
        self.parallel = "workers" in inspect.signature(figures.write_figures).parameters

    def plot(self, fig: str, log, out: Path, robot) -> None:
        """Draw one figure into out."""
        if fig == "snapshots.png":
            self.snapshots.plot_snapshots(log, out / fig, robot)
        else:
            fn = {"zmp.png": "plot_zmp", "com.png": "plot_com", "forces.png": "plot_forces"}[fig]
            getattr(self.figures, fn)(log, out / fig)

    def write(self, log, out: Path, robot, serial: bool = False) -> list:
        """Run this implementation's write_figures (workers=1 if serial); return its paths."""
        kwargs = {"workers": 1} if serial and self.parallel else {}
        # write_figures imports biped_drake.report.snapshots: give it this one's module
        # (only that entry of sys.modules is swapped: modules imported meanwhile stay).
        key = "biped_drake.report.snapshots"
        saved = sys.modules.get(key)
        sys.modules[key] = self.snapshots
        try:
            return self.figures.write_figures(log, out, robot, **kwargs)
        finally:
            if saved is None:
                del sys.modules[key]
            else:
                sys.modules[key] = saved


def this_impl() -> Impl:
    """Return the implementation in this tree."""
    from biped_drake.report import figures, snapshots

    return Impl("this", figures, snapshots)


def reference_impl(rev: str) -> Impl:
    """Return the implementation of git revision rev (raises ValueError if unavailable)."""
    mods = {}
    for name in ("snapshots", "figures"):
        path = f"biped_drake/report/{name}.py"
        done = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{rev}:{path}"], capture_output=True, text=True
        )
        if done.returncode != 0:
            raise ValueError(f"no {path} at git revision {rev!r}")
        module = types.ModuleType(f"_reference_{name}")
        module.__file__ = f"{rev}:{path}"
        sys.modules[module.__name__] = module
        exec(compile(done.stdout, module.__file__, "exec"), module.__dict__)
        mods[name] = module
    return Impl("reference", mods["figures"], mods["snapshots"])


def load_inputs(args):
    """Return (log dict, robot, description) of the command line."""
    from biped_drake.cli import load_robot
    from biped_drake.config import WalkConfig

    robot = load_robot(WalkConfig(), flag_given=False)
    if args.log is not None:
        log = dict(np.load(args.log))
        return log, robot, f"{args.log} ({log['t'].size} samples)"
    from biped_drake import run_walk

    result = run_walk(WalkConfig(duration=args.duration), robot=robot)
    log = result.log
    return log, robot, f"a {args.duration:g} s walk ({result.outcome}, {log['t'].size} samples)"


def best(fns, repeat: int) -> list[float]:
    """Return the least wall time [s] of repeat calls of each of fns, called interleaved."""
    times = [[] for _ in fns]
    for _ in range(repeat):
        for fn, ts in zip(fns, times, strict=True):
            start = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - start)
    return [min(ts) for ts in times]


def cold_child(args) -> int:
    """Time one write_figures in this fresh process; print the seconds as JSON; return 0."""
    import biped_drake.report  # noqa: F401  (imported before the figures, as in walk.py)

    impl = this_impl() if args.cold_child == "this" else reference_impl(args.reference)
    log, robot, _ = load_inputs(args)
    assert "matplotlib" not in sys.modules, "matplotlib imported before the timing"
    start = time.perf_counter()
    impl.write(log, args.out, robot)
    print(json.dumps({"seconds": time.perf_counter() - start}))
    return 0


def cold_time(args, which: str, log_file: Path, out: Path) -> float:
    """Return the wall time [s] of write_figures in a fresh process (which: this/reference)."""
    cmd = [sys.executable, __file__, "--cold-child", which, "--log", str(log_file)]
    cmd += ["--out", str(out), "--reference", args.reference]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        raise RuntimeError(f"cold {which} run failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])["seconds"]


def compare_png(a: Path, b: Path) -> str:
    """Return 'W x H, differing fraction, mean abs difference' of two PNGs."""
    from matplotlib.image import imread

    A, B = imread(a), imread(b)
    if A.shape != B.shape:
        return f"sizes differ: {A.shape[1]} x {A.shape[0]} vs {B.shape[1]} x {B.shape[0]}"
    diff = np.abs(A.astype(float) - B.astype(float)) * 255.0
    frac = float(np.mean(np.any(diff > 0, axis=-1)))
    return f"{A.shape[1]} x {A.shape[0]}, {100 * frac:6.3f} % px differ, mean |d| {diff.mean():.4f}"


def main(argv=None) -> int:
    """Run the benchmark, print the table; return the exit status."""
    p = build_parser()
    args = p.parse_args(argv)
    if args.log is not None and not args.log.is_file():
        p.error(f"argument --log: not a file: {args.log}")
    if args.reference.lower() == "none":
        args.reference = None
    if args.cold_child:
        return cold_child(args)
    impls = [this_impl()]
    if args.reference is not None:
        try:
            impls.append(reference_impl(args.reference))
        except ValueError as err:
            p.error(f"argument --reference: {err}")
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        log, robot, what = load_inputs(args)
        log_file = Path(tmp) / "log.npz"
        np.savez(log_file, **log)
        dirs = {impl.name: out / impl.name for impl in impls}
        for impl in impls:  # warm-up: imports, fonts, numba
            impl.write(log, dirs[impl.name], robot)
        rows = {}
        for fig in FIGURES:
            rows[fig] = best(
                [lambda i=impl, f=fig: i.plot(f, log, dirs[i.name], robot) for impl in impls],
                args.repeat,
            )
        rows["write_figures, serial"] = best(
            [lambda i=impl: i.write(log, dirs[i.name], robot, serial=True) for impl in impls],
            args.repeat,
        )
        rows["write_figures"] = best(
            [lambda i=impl: i.write(log, dirs[i.name], robot) for impl in impls], args.repeat
        )
        if not args.no_cold:
            cold = {impl.name: [] for impl in impls}
            for _ in range(args.repeat):  # interleaved: this, reference, this, ...
                for impl in impls:
                    cold[impl.name].append(cold_time(args, impl.name, log_file, dirs[impl.name]))
            rows["write_figures, cold"] = [min(cold[impl.name]) for impl in impls]
        print(f"log: {what}; best of {args.repeat}")
        if len(impls) > 1:
            print(f"reference: git revision {args.reference}; ratio = this / reference")
        head = f"{'':24s} {'this [s]':>9s}"
        if len(impls) > 1:
            head += f" {'reference [s]':>14s} {'ratio':>6s}"
        print(head)
        for name, times in rows.items():
            line = f"{name:24s} {times[0]:9.3f}"
            if len(times) > 1:
                line += f" {times[1]:14.3f} {times[0] / times[1]:6.2f}"
            print(line)
        if len(impls) > 1:
            print("PNGs, this vs reference:")
            for fig in FIGURES:
                print(f"  {fig:14s} {compare_png(dirs['this'] / fig, dirs['reference'] / fig)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
