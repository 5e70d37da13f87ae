"""Command-line helpers for sweep scripts: ``add_sweep_arguments`` adds ``--workers``,
``--scheduler``, ``--out`` and ``--retries`` to an argparse parser (bad values are argparse
errors, exit status 2), and ``run_sweep_from_args`` runs a sweep with them. Imports
``argparse`` and ``engine``."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from biped_drake.sweep.engine import RunFn, SweepResult, run_sweep
from biped_drake.sweep.results import SweepSetupError

__all__ = ["add_sweep_arguments", "run_sweep_from_args", "setup_errors_exit"]


@contextlib.contextmanager
def setup_errors_exit(prog: str):
    """Inside, a `SweepSetupError` or an OSError (the results folder cannot be used) prints
    'prog: error: ...' on one line and exits with status 2 (no traceback)."""
    try:
        yield
    except (SweepSetupError, OSError) as err:
        print(f"{prog}: error: {err}", file=sys.stderr)
        raise SystemExit(2) from None


def _count(text: str) -> int:
    """Return ``text`` as an int >= 0 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {value}")
    return value


def _address(text: str) -> str:
    """Return ``text`` as a scheduler address (argparse type): non-empty, no spaces."""
    text = text.strip()
    if not text or any(c.isspace() for c in text):
        raise argparse.ArgumentTypeError(f"expected an address like tcp://host:8786, got {text!r}")
    return text


def add_sweep_arguments(
    parser: argparse.ArgumentParser, default_out: str | Path | None = None
) -> argparse._ArgumentGroup:
    """Return the "sweep" argument group added to ``parser``: ``--workers N`` | ``--scheduler
    ADDRESS``, ``--out DIR`` (required unless ``default_out``), ``--retries N``."""
    group = parser.add_argument_group("sweep (Dask)")
    where = group.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=_count,
        default=None,
        metavar="N",
        help="worker processes of the local Dask cluster (default: one per core; "
        "0 runs the sweep in this process, without Dask)",
    )
    where.add_argument(
        "--scheduler",
        type=_address,
        default=None,
        metavar="ADDRESS",
        help="attach to a running Dask scheduler (e.g. tcp://10.0.0.5:8786) instead of "
        "starting a local cluster; it is left running",
    )
    group.add_argument(
        "--out",
        type=Path,
        default=None if default_out is None else Path(default_out),
        required=default_out is None,
        metavar="DIR",
        help="results folder (results.csv, sweep.json); a rerun skips the runs already there"
        + ("" if default_out is None else f" (default: {default_out})"),
    )
    group.add_argument(
        "--retries",
        type=_count,
        default=2,
        metavar="N",
        help="times a task is retried when its worker dies (default: 2)",
    )
    return group


def run_sweep_from_args(
    runs: Sequence[Mapping] | Mapping[str, Mapping],
    fn: RunFn,
    args: argparse.Namespace,
    progress: bool = True,
) -> SweepResult:
    """Return the SweepResult of ``run_sweep`` with the options parsed by
    ``add_sweep_arguments``."""
    return run_sweep(
        runs,
        fn,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        retries=args.retries,
        progress=progress,
    )
