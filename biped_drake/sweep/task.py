"""The task a sweep runs for one run: ``run_task(fn, params)`` calls the run function, times it,
turns its returned dict into (outcome, reason, metrics) and turns an exception into a
``stopped`` outcome with a one-line reason, so a failing run is a row and never a lost sweep.
It is a module-level function so Dask pickles it by reference. Imports ``values`` and the
standard library; ``distributed`` only lazily, to name the worker."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from biped_drake.sweep.values import flatten

__all__ = ["RESERVED_COLUMNS", "format_reason", "run_task", "split_result", "worker_address"]

RESERVED_COLUMNS = ("id", "outcome", "reason", "wall_time", "worker")


def one_line(text: str) -> str:
    """Return ``text`` with its lines joined by spaces and surrounding blanks removed."""
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())


def format_reason(exc: BaseException) -> str:
    """Return ``"ExceptionType: message"`` on one line (just the type when there is no message)."""
    message = one_line(str(exc))
    name = type(exc).__name__
    return f"{name}: {message}" if message else name


def worker_address() -> str:
    """Return the address of the Dask worker running the caller, or ``"local"`` outside one."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return "local"


def split_result(result: Any) -> tuple[str, str | None, dict[str, Any]]:
    """Return ``(outcome, reason, metrics)`` of a run function's returned dict (outcome defaults
    to ``"completed"``; metrics are the other keys, flattened); raise TypeError/ValueError if
    the dict is malformed."""
    if not isinstance(result, Mapping):
        raise TypeError(f"run function returned {type(result).__name__}, expected a dict")
    rest = dict(result)
    outcome = rest.pop("outcome", "completed")
    reason = rest.pop("reason", None)
    if not isinstance(outcome, str) or not outcome.strip():
        raise ValueError(f"run function returned outcome {outcome!r}, expected a non-empty string")
    for name in ("id", "wall_time", "worker"):
        if name in rest:
            raise ValueError(f"run function returned the reserved key {name!r}")
    metrics = flatten(rest)
    return outcome.strip(), (None if reason is None else one_line(reason)), metrics


def run_task(fn: Callable[[dict], Mapping], params: Mapping) -> dict[str, Any]:
    """Return ``{"outcome", "reason", "metrics", "wall_time", "worker"}`` of ``fn(params)``;
    an Exception in fn (or a malformed result) gives ``outcome: "stopped"`` with its reason."""
    start = time.perf_counter()
    try:
        outcome, reason, metrics = split_result(fn(dict(params)))
    except Exception as exc:  # every failure of a run becomes its row
        outcome, reason, metrics = "stopped", format_reason(exc), {}
    return {
        "outcome": outcome,
        "reason": reason,
        "metrics": metrics,
        "wall_time": time.perf_counter() - start,
        "worker": worker_address(),
    }
