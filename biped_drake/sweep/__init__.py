"""Grids of runs on Dask, generic (it knows nothing of walking): a run is a dict of parameters,
evaluated by an importable function ``fn(params) -> dict`` (outcome, reason, metrics), one Dask
task per run, on a LocalCluster or an existing scheduler; results in ``results.csv`` and
``sweep.json``. Re-exports ``run_sweep``, ``SweepResult``, ``run_id`` from ``engine`` and
``add_sweep_arguments``, ``run_sweep_from_args``, ``setup_errors_exit`` from ``cli`` and
``SweepSetupError`` from ``results``; ``distributed`` is imported only
when a sweep starts."""

from biped_drake.sweep.cli import add_sweep_arguments, run_sweep_from_args, setup_errors_exit
from biped_drake.sweep.engine import SweepResult, normalize_runs, run_id, run_sweep
from biped_drake.sweep.results import SweepSetupError

__all__ = [
    "SweepResult",
    "SweepSetupError",
    "add_sweep_arguments",
    "normalize_runs",
    "run_id",
    "run_sweep",
    "run_sweep_from_args",
    "setup_errors_exit",
]
