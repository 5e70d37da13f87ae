"""The sweep engine: ``run_sweep(runs, fn, out_dir, ...)`` evaluates a list of runs (plain dicts
of parameters) with a picklable run function ``fn(params) -> dict``, one Dask task per run, and
writes ``results.csv`` and ``sweep.json`` in ``out_dir``; ``run_id`` gives a run's stable id and
``SweepResult`` what a sweep returns. It knows nothing of walking. Imports ``task``, ``values``,
``results`` and ``progress``; ``cluster`` (hence ``distributed``) only when a sweep uses Dask."""

from __future__ import annotations

import contextlib
import hashlib
import json
import time
import uuid
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from biped_drake.sweep.progress import Progress
from biped_drake.sweep.results import (
    ResultsTable,
    SweepSetupError,
    package_versions,
    write_sweep_json,
)
from biped_drake.sweep.task import RESERVED_COLUMNS, format_reason, run_task
from biped_drake.sweep.values import flatten, to_plain

__all__ = ["SweepResult", "normalize_runs", "run_id", "run_sweep"]

RunFn = Callable[[dict], Mapping[str, Any]]


@dataclass
class SweepResult:
    """What ``run_sweep`` returns: the rows of the sweep's runs found in results.csv at the end
    (run order, every column of the file, None for an empty cell; rows of an earlier sweep are
    read back from the file), the rows per outcome, ``done`` (run now), ``skipped`` (found
    done), wall time [s], whether it was interrupted, the scheduler address ("local" in-process,
    None if nothing ran), the number of workers and the ids of the runs left to do."""

    rows: list[dict[str, Any]]
    counts: dict[str, int]
    done: int
    skipped: int
    wall_time: float
    interrupted: bool
    out_dir: Path
    scheduler: str | None
    workers: int
    remaining: list[str] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        """Return the exit status for a script: 130 if interrupted, else 0."""
        return 130 if self.interrupted else 0


def run_id(params: Mapping[str, Any]) -> str:
    """Return the stable id of a run: the first 12 hex digits of the SHA-1 of its parameters as
    sorted, compact JSON."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def normalize_runs(runs: Sequence[Mapping] | Mapping[str, Mapping]) -> list[tuple[str, dict]]:
    """Return ``[(id, params), ...]`` of a list of parameter dicts (ids by ``run_id``) or of a
    dict id -> parameters; raise ValueError naming the bad run."""
    if isinstance(runs, Mapping):
        items = [(str(k), v) for k, v in runs.items()]
    elif isinstance(runs, (str, bytes)) or not isinstance(runs, Sequence):
        raise ValueError(f"runs must be a list of parameter dicts, got {type(runs).__name__}")
    else:
        items = [(None, v) for v in runs]
    if not items:
        raise ValueError("the sweep has no runs (empty run list)")
    out, seen = [], {}
    for index, (rid, params) in enumerate(items):
        if not isinstance(params, Mapping):
            raise ValueError(f"run {index} is a {type(params).__name__}, expected a dict")
        try:
            params = json.loads(json.dumps(to_plain(params)))  # plain, JSON-able copy
            columns = flatten(params)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"run {index} parameters are not JSON-serialisable: {exc}") from exc
        clash = sorted(set(columns) & set(RESERVED_COLUMNS))
        if clash:
            raise ValueError(f"run {index} uses reserved column name(s) {clash} as parameters")
        rid = run_id(params) if rid is None else rid
        if not rid or any(c in rid for c in '\r\n,"') or rid != rid.strip():
            raise ValueError(f"run {index} has an unusable id {rid!r}")
        if rid in seen:
            raise ValueError(
                f"runs {seen[rid]} and {index} have the same id {rid!r} (identical parameters?); "
                "give distinct ids as a dict id -> params, or add a 'repeat' parameter"
            )
        seen[rid] = index
        out.append((rid, params))
    return out


def _check_options(fn, workers, scheduler, retries, connect_timeout) -> None:
    """Raise ValueError for an unusable run function or option."""
    if not callable(fn):
        raise ValueError(f"fn must be callable, got {type(fn).__name__}")
    for name, value in (("workers", workers), ("retries", retries)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
            raise ValueError(f"{name} must be an int, got {value!r}")
        if value is not None and value < 0:
            raise ValueError(f"{name} must be >= 0, got {value}")
    if workers is not None and scheduler is not None:
        raise ValueError("give workers (a local cluster) or scheduler (an existing one), not both")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler must be an address like tcp://host:8786, got {scheduler!r}")
    if not connect_timeout > 0:
        raise ValueError(f"connect_timeout must be > 0 s, got {connect_timeout!r}")
    if workers != 0:
        import cloudpickle

        try:
            cloudpickle.dumps(fn)
        except Exception as exc:  # any pickling failure means the same
            reason = format_reason(exc)
            raise ValueError(f"fn cannot be pickled for Dask workers: {reason}") from exc


def _row(rid: str, params: Mapping, task: Mapping) -> tuple[dict, list[str]]:
    """Return the table row of one run (parameters flattened to dotted columns) and its metric
    column names (a metric named like a parameter column is stored as ``result.<name>``)."""
    params = flatten(params)
    metrics = {(f"result.{k}" if k in params else k): v for k, v in task["metrics"].items()}
    row = {"id": rid, **params, "outcome": task["outcome"], "reason": task["reason"]}
    row.update(metrics)
    row.update(wall_time=task["wall_time"], worker=task["worker"])
    return row, list(metrics)


def _lost(exc: BaseException) -> dict[str, Any]:
    """Return the task dict of a run whose task was lost (its worker died, it was cancelled)."""
    return {
        "outcome": "stopped",
        "reason": format_reason(exc),
        "metrics": {},
        "wall_time": None,
        "worker": getattr(getattr(exc, "last_worker", None), "address", None),
    }


class _Sweep:
    """The state of one sweep while it runs (table, counts, progress)."""

    def __init__(self, todo, table: ResultsTable, counts: Counter, progress: Progress, done0):
        self.todo = todo
        self.table = table
        self.counts = counts
        self.progress = progress
        self.done = 0
        self.done0 = done0
        self.workers = 0
        self.rows: dict[str, dict] = {}

    def record(self, rid: str, params: Mapping, task: Mapping) -> None:
        """Write one finished run to the table and report it."""
        row, metric_columns = _row(rid, params, task)
        self.table.add(row, metric_columns)
        self.rows[rid] = row
        self.counts[row["outcome"]] += 1
        self.done += 1
        self.progress.update(
            self.done0 + self.done, self.counts, self.workers, finished=f"{rid} {row['outcome']}"
        )

    def run_here(self, fn: RunFn) -> None:
        """Run every run in this process, one after the other."""
        self.workers = 1
        for rid, params in self.todo:
            self.record(rid, params, run_task(fn, params))

    def run_on_dask(self, client, fn: RunFn, retries: int) -> None:
        """Submit every run as a task and record the tasks as they finish."""
        from distributed import as_completed

        token = uuid.uuid4().hex[:8]  # unique task keys; not part of any result
        futures, runs = [], {}
        for rid, params in self.todo:
            future = client.submit(
                run_task, fn, params, key=f"sweep-{token}-{rid}", pure=False, retries=retries
            )
            futures.append(future)
            runs[future.key] = (rid, params)
        pending = as_completed(futures, loop=client.loop)
        del futures
        counted = -1.0
        while not pending.is_empty():
            if time.monotonic() - counted > 1.0:
                self.workers = _count_workers(client, self.workers)
                counted = time.monotonic()
            if not pending.has_ready():
                self.progress.update(self.done0 + self.done, self.counts, self.workers)
                time.sleep(0.05)
                continue
            future = next(pending)
            rid, params = runs.pop(future.key)
            self.record(rid, params, _collect(future))
            future.release()


def _collect(future) -> dict[str, Any]:
    """Return the task dict of a done future (a lost or cancelled task becomes a stopped one)."""
    try:
        if future.status == "finished":
            return future.result()
        exc = future.exception()
    except KeyboardInterrupt:
        raise
    except BaseException as lost:  # CancelledError, a result lost with its worker
        exc = lost
    return _lost(exc if exc is not None else RuntimeError(f"task ended {future.status}"))


def _count_workers(client, default: int) -> int:
    """Return the number of workers of the client's scheduler (``default`` if unknown)."""
    try:
        info = client.scheduler_info(n_workers=0)
    except Exception:  # progress only
        return default
    return int(info.get("n_workers", len(info.get("workers", ()))))


def _history(path: Path) -> list[dict]:
    """Return the earlier sweeps of a sweep.json (each without its run list), oldest first."""
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    history = old.pop("history", [])
    old.pop("runs", None)
    return [*history, old] if isinstance(history, list) else [old]


def _now() -> str:
    """Return the current UTC time in ISO 8601, seconds."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _write_meta(out, meta, sweep, todo_all, earlier, remaining, counts, wall, interrupted, error):
    """Complete and write sweep.json (totals, runs, history) at the end of a sweep."""
    meta.update(
        finished=_now(),
        interrupted=interrupted,
        workers=sweep.workers,
        totals={
            "runs": len(todo_all),
            "done": sweep.done,
            "skipped": len(earlier),
            "remaining": len(remaining),
            "outcomes": dict(sorted(counts.items())),
            "wall_time": round(wall, 3),
        },
        runs=[{"id": rid, "params": params} for rid, params in todo_all],
    )
    if error is not None:
        meta["error"] = format_reason(error)
    meta["history"] = _history(out / "sweep.json")
    write_sweep_json(out / "sweep.json", meta)


def _execute(sweep, todo, fn, where, meta) -> None:
    """Run the todo runs: in this process (workers == 0), on the given session, or on a
    cluster opened here (where = (workers, scheduler, retries, connect_timeout, session))."""
    workers, scheduler, retries, connect_timeout, session = where
    if not todo:
        return
    if workers == 0:
        meta.update(cluster="in-process", scheduler="local")
        sweep.run_here(fn)
        return
    from biped_drake.sweep.cluster import open_client

    with contextlib.ExitStack() as stack:
        if session is None:
            session = stack.enter_context(open_client(workers, scheduler, retries, connect_timeout))
        client, info = session
        meta.update(cluster=info.kind, scheduler=info.address)
        sweep.workers = _count_workers(client, workers or 0)
        sweep.progress.note(
            f"{len(todo)} runs on {sweep.workers} workers ({info.kind} {info.address}), "
            f"results in {sweep.table.path.parent}"
        )
        sweep.run_on_dask(client, fn, retries)


def run_sweep(
    runs: Sequence[Mapping] | Mapping[str, Mapping],
    fn: RunFn,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    retries: int = 2,
    progress: bool = True,
    connect_timeout: float = 10.0,
    session=None,
) -> SweepResult:
    """Return the SweepResult of evaluating ``fn(params)`` for every run not yet in
    ``out_dir/results.csv``, one Dask task each, on a new LocalCluster of ``workers`` processes
    (default one per core; 0 runs them in this process) or on the scheduler at ``scheduler``.

    ``runs`` is a list of JSON-serialisable parameter dicts (ids by ``run_id``) or a dict
    id -> parameters. ``fn`` must be importable by the workers (a module-level function; a
    script using a LocalCluster needs ``if __name__ == "__main__":``). It returns a dict with
    an optional ``outcome`` (default "completed") and ``reason``; its other keys are metrics.
    An exception in ``fn`` gives a ``stopped`` row with its reason; a task whose worker died
    more than ``retries`` times (local cluster; an external scheduler uses its own
    ``allowed-failures``) is a stopped row too. Ctrl-C keeps the finished rows, writes
    sweep.json with ``interrupted: true`` and returns (``exit_code`` 130).
    Raises ValueError for bad input (no runs, fn not callable, a bad option), TimeoutError
    (an OSError) if no scheduler answers within ``connect_timeout`` [s], OSError if something
    else answers. session: a ``(client, info)`` of `biped_drake.sweep.cluster.open_client`
    to run on (left open: several sweeps, e.g. the rounds of a bisection, share a cluster).
    """
    todo_all = normalize_runs(runs)
    _check_options(fn, workers, scheduler, retries, connect_timeout)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    columns: list[str] = []
    for _, params in todo_all:
        columns.extend(k for k in flatten(params) if k not in columns)
    table = ResultsTable(out / "results.csv", columns)
    finished = table.ids()
    for rid, params in todo_all:  # a finished run is reused only with the same parameters
        if rid in finished and (diff := table.mismatch(rid, flatten(params))):
            raise SweepSetupError(
                f"{table.path} holds run {rid!r} with other parameters ({diff}); give "
                "another --out folder (or remove it) to run this sweep"
            )
    todo = [(rid, p) for rid, p in todo_all if rid not in finished]
    earlier = {rid: table.row(rid) for rid, _ in todo_all if rid in finished}
    counts = Counter(row["outcome"] for row in earlier.values())
    show = Progress(len(todo_all), enabled=progress)
    sweep = _Sweep(todo, table, counts, show, done0=len(earlier))
    meta: dict[str, Any] = {
        "started": _now(),
        "fn": f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}",
        "retries": retries,
        "cluster": None,  # none started when every run is already done
        "scheduler": None,
        "versions": package_versions(),
    }
    start = time.monotonic()
    interrupted = False
    error: BaseException | None = None
    if earlier:
        show.note(f"{len(earlier)} of {len(todo_all)} runs already in {table.path}, skipped")
    try:
        _execute(sweep, todo, fn, (workers, scheduler, retries, connect_timeout, session), meta)
    except KeyboardInterrupt:
        interrupted = True
    except BaseException as exc:
        error = exc
        raise
    finally:
        show.close()
        wall = time.monotonic() - start
        rows = [sweep.rows.get(rid) or earlier.get(rid) for rid, _ in todo_all]
        rows = [{c: row.get(c) for c in table.columns} for row in rows if row is not None]
        remaining = [rid for rid, _ in todo if rid not in sweep.rows]
        _write_meta(
            out, meta, sweep, todo_all, earlier, remaining, counts, wall, interrupted, error
        )
    if interrupted:
        show.note(f"interrupted: {sweep.done} runs saved, {len(remaining)} left for a rerun")
    elif todo:
        show.note(
            f"{len(todo_all)}/{len(todo_all)} done in {wall:.0f} s: "
            + ", ".join(f"{k} {n}" for k, n in sorted(counts.items()))
        )
    return SweepResult(
        rows=rows,
        counts=dict(sorted(counts.items())),
        done=sweep.done,
        skipped=len(earlier),
        wall_time=wall,
        interrupted=interrupted,
        out_dir=out,
        scheduler=meta["scheduler"],
        workers=sweep.workers,
        remaining=remaining,
    )
