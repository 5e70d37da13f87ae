"""The paper's figures of a walking run (Figs 8-9), the forces figure, and write_figures.

matplotlib's object API only (no pyplot, no global backend change: ``Figure.savefig``
renders with Agg), imported on the first figure. Input: the log dict of
`biped_drake.report.metrics`. write_figures draws the figures in forked worker processes
(one per core), the same PNGs as one after the other.

Imports: numpy, matplotlib, biped_drake.report (metrics, results, snapshots).
"""

from __future__ import annotations

import contextlib
import logging
from functools import partial
from pathlib import Path

import numpy as np

from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT
from biped_drake.report.metrics import SOLE_SIZE, check_log, runs, sole_corners, touchdowns

_log = logging.getLogger(__name__)

__all__ = [
    "FigureError",
    "FigureWorkers",
    "default_workers",
    "plot_com",
    "plot_forces",
    "plot_path",
    "plot_zmp",
    "push_intervals",
    "write_figures",
]


def _figure(*args, **kwargs):
    """Return a matplotlib Figure not registered with pyplot (renders with Agg on savefig)."""
    from matplotlib.figure import Figure

    return Figure(*args, **kwargs)


def _save(fig, path) -> Path:
    """Save fig as PNG to path (parents created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # tight_layout leaves a placeholder layout engine, which makes savefig draw the figure
    # once more (without rendering) before rendering it: the layout is done, skip that.
    fig.set_layout_engine(None)
    fig.savefig(path, dpi=120)
    return path


_COLORS = {RIGHT: "tab:red", LEFT: "tab:blue"}


def plot_zmp(log, path, *, size=SOLE_SIZE) -> Path:
    """Return path, where Fig. 8 is saved: the ZMP over the footprints, top view (x, y [m])."""
    L = check_log(log)
    s = L["support"]
    fig = _figure(figsize=(10, 4))
    ax = fig.add_subplot()
    _draw_footprints(ax, L, size)
    zmp = np.where((s == NONE)[:, None], np.nan, L["zmp"][:, :2])
    ax.plot(L["com"][:, 0], L["com"][:, 1], color="0.5", ls="--", lw=1.0, label="COM")
    ax.plot(zmp[:, 0], zmp[:, 1], color="k", lw=1.0, label="ZMP")
    _finish_top_view(ax, "Trajectory of the zero moment point (cf. paper Fig. 8)", "upper left", 4)
    fig.tight_layout()
    return _save(fig, path)


def _finish_top_view(ax, title: str, loc: str, ncol: int) -> None:
    """Add the footprints' legend entries to ax's, equal axes in x, y [m], the title, a grid."""
    from matplotlib.patches import Patch

    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Patch(color=_COLORS[RIGHT], alpha=0.3, label="right footprint"),
        Patch(color=_COLORS[LEFT], alpha=0.3, label="left footprint"),
    ]
    ax.legend(handles=handles, loc=loc, fontsize="small", ncol=ncol)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)


def _draw_footprints(ax, L, size) -> None:
    """Draw the soles at the start and at each touchdown (yawed when the log has the yaws)."""
    from matplotlib.patches import Polygon

    s = L["support"]
    prints = [(0, RIGHT), (0, LEFT)] if s[0] != NONE else []
    prints += list(zip(*touchdowns(s), strict=True))
    for i, foot in prints:
        key = "right" if foot == RIGHT else "left"
        yaw = L.get(f"foot_yaw_{key}")
        corners = sole_corners(L[f"foot_{key}"][i], None if yaw is None else yaw[i], size)
        ax.add_patch(
            Polygon(corners, closed=True, fill=True, alpha=0.15, color=_COLORS[foot], lw=1.0)
        )


def plot_path(log, path, *, size=SOLE_SIZE, terrain=None) -> Path:
    """Return path, where the top view of a planned walk (steered, or over known terrain) is
    saved (x, y [m]): the footprints, the COM and its commanded path, the body's heading
    against the command each second, and the terrain's height contours [m] when given."""
    L = check_log(log)
    t, com, ref, psi = L["t"], L["com"], L["com_ref"], L["heading_ref"]
    A = L["x"][:, 3:12]
    yaw = np.arctan2(A[:, 3], A[:, 0])  # the base's yaw: A_B[1, 0], A_B[0, 0]
    points = np.concatenate([L["foot_right"][:, :2], L["foot_left"][:, :2], com[:, :2]])
    lo, hi = points.min(axis=0) - 0.3, points.max(axis=0) + 0.3
    ratio = (hi[0] - lo[0]) / (hi[1] - lo[1])  # the figure's shape follows the path's
    fig = _figure(figsize=(10, float(np.clip(10 / ratio + 1.0, 3.5, 10))))
    ax = fig.add_subplot()
    shaded = False
    if terrain is not None:  # the ground's height under the walk, shaded
        X, Y = np.meshgrid(np.linspace(lo[0], hi[0], 241), np.linspace(lo[1], hi[1], 241))
        Z = terrain.height(np.stack([X, Y], axis=-1))
        shaded = bool(np.ptp(Z) > 1e-6)
        if shaded:
            shade = ax.contourf(X, Y, Z, levels=12, cmap="Greys", alpha=0.5)
            fig.colorbar(shade, ax=ax, label="ground height [m]", shrink=0.8)
    _draw_footprints(ax, L, size)
    ax.plot(ref[:, 0], ref[:, 1], color="tab:green", lw=1.0, label="commanded COM")
    ax.plot(com[:, 0], com[:, 1], color="k", lw=1.0, ls="--", label="COM")
    marks = np.searchsorted(t, np.arange(np.ceil(t[0]), t[-1] + 1e-9, 1.0))
    marks = marks[marks < t.size]
    arrow = 0.08  # [m]
    for angle, color, label in ((psi, "tab:green", "commanded heading"), (yaw, "k", "body")):
        ax.quiver(
            com[marks, 0], com[marks, 1], np.cos(angle[marks]), np.sin(angle[marks]),
            color=color, angles="xy", scale_units="xy", scale=1.0 / arrow, width=0.004,
            label=f"{label}, every 1 s",
        )  # fmt: skip
    title = "Path of the walk, top view" + (": the known ground shaded" if shaded else "")
    _finish_top_view(ax, title, "best", 3)
    fig.tight_layout()
    return _save(fig, path)


def _inset_window(L) -> tuple[float, float]:
    """Return a time window [s] of two step periods around 3/4 of the run (magnified view)."""
    t = L["t"]
    idx, _ = touchdowns(L["support"])
    period = float(np.median(np.diff(t[idx]))) if idx.size > 1 else 0.5
    mid = t[0] + 0.75 * (t[-1] - t[0])
    half = min(period, 0.25 * (t[-1] - t[0]))
    return mid - half, mid + half


def push_intervals(L) -> list[tuple[float, float, np.ndarray]]:
    """Return [(t_start, t_end, force (3,) [N])] of the pushes in the log's external_force."""
    F = L.get("external_force")
    if F is None or not np.any(F):
        return []
    t = L["t"]
    on = np.any(F[:, 3:] != 0.0, axis=1)
    return [(float(t[a]), float(t[min(b, t.size - 1)]), F[a, 3:]) for a, b in runs(on)]


def _vspans(ax, spans, color, alpha: float) -> None:
    """Shade the time intervals [(a, b)] of spans on ax, full height: like one ax.axvspan
    (lw=0) per interval, as a single collection (far fewer artists to draw)."""
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgba

    if not spans:
        return
    verts = [[(a, 0.0), (b, 0.0), (b, 1.0), (a, 1.0)] for a, b in spans]  # axvspan's order
    rgba = to_rgba(color, alpha)
    shade = PolyCollection(verts, closed=True, facecolors=[rgba], edgecolors=[rgba],
                           linewidths=0.0, transform=ax.get_xaxis_transform(which="grid"),
                           joinstyle="miter", capstyle="butt")  # fmt: skip
    ax.add_collection(shade, autolim=False)
    xs = np.asarray(spans, dtype=float).reshape(-1)
    ax.update_datalim(np.column_stack([xs, np.zeros_like(xs)]), updatey=False)
    ax.autoscale_view(scaley=False)


def _mark_pushes(ax, L, label: bool = True) -> None:
    """Shade the pushes of the log on a time axis, labelled with their force [N]."""
    for k, (a, b, f) in enumerate(push_intervals(L)):
        ax.axvspan(a, b, color="gold", alpha=0.5, lw=0, label="push" if label and k == 0 else None)
        text = "(" + ", ".join(f"{c:.0f}" for c in f) + ") N"
        ax.annotate(text, (a, 1.0), xycoords=("data", "axes fraction"), fontsize="x-small",
                    va="bottom", ha="left", color="darkgoldenrod")  # fmt: skip


def plot_com(log, path, *, inset: tuple[float, float] | None = None) -> Path:
    """Return path, where Fig. 9 is saved: COM x, y [m] and reference vs t [s], magnified."""
    L = check_log(log)
    t, com, ref = L["t"], L["com"], L["com_ref"]
    t0, t1 = inset if inset is not None else _inset_window(L)
    sel = (t >= t0) & (t <= t1)
    fig = _figure(figsize=(11, 6.5))
    axes = fig.subplots(2, 2, gridspec_kw={"width_ratios": [2.2, 1.0]})
    for k, name in enumerate(("x", "y")):
        ax, zoom = axes[k, 0], axes[k, 1]
        ax.plot(t, ref[:, k], color="tab:orange", ls="--", lw=1.2, label="reference")
        ax.plot(t, com[:, k], color="tab:blue", lw=1.0, label="COM")
        ax.set_ylabel(f"COM {name} [m]")
        ax.set_title(f"({'ab'[k]}) COM {name}", fontsize="medium", loc="left")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        ax.axvspan(t0, t1, color="0.5", alpha=0.15, lw=0)
        _mark_pushes(ax, L, label=False)
        zoom.set_title(f"({'cd'[k]}) magnified, {t0:.2f}-{t1:.2f} s", fontsize="medium", loc="left")
        zoom.grid(True, alpha=0.3)
        zoom.set_ylabel(f"COM {name} [m]")
        if np.count_nonzero(sel) >= 2:
            zoom.plot(t[sel], ref[sel, k], color="tab:orange", ls="--", lw=1.2)
            zoom.plot(t[sel], com[sel, k], color="tab:blue", lw=1.0)
            zoom.set_xlim(t0, t1)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("Trajectory of the center of mass (cf. paper Fig. 9)")
    fig.tight_layout()
    return _save(fig, path)


def plot_forces(log, path) -> Path:
    """Return path, where each foot's normal force f_z [N] vs t [s] is saved (phases shaded)."""
    from matplotlib.patches import Patch

    L = check_log(log)
    t, s = L["t"], L["support"]
    fig = _figure(figsize=(10, 4))
    ax = fig.add_subplot()
    shade = {DOUBLE: ("0.6", "double support"), RIGHT: ("tab:red", "right support")}
    shade[LEFT] = ("tab:blue", "left support")
    for code, (color, _) in shade.items():
        spans = [(t[a], t[min(b, t.size - 1)]) for a, b in runs(s == code)]
        _vspans(ax, spans, color, 0.12)
    _mark_pushes(ax, L)
    ax.plot(t, L["wrench_right"][:, 2], color="tab:red", lw=1.0, label="right foot f_z")
    ax.plot(t, L["wrench_left"][:, 2], color="tab:blue", lw=1.0, label="left foot f_z")
    ax.plot(
        t,
        L["wrench_right"][:, 2] + L["wrench_left"][:, 2],
        color="k",
        lw=0.8,
        alpha=0.6,
        label="sum",
    )
    total = L["wrench_right"][:, 2] + L["wrench_left"][:, 2]
    loaded = total[s != NONE]
    if loaded.size and np.median(loaded) > 0:  # impact peaks would flatten the plot: clip them
        top = 3.0 * float(np.median(loaded))
        if total.max() > top:
            ax.set_ylim(top=top)
            ax.text(
                0.01,
                0.97,
                f"impact peaks up to {total.max():.0f} N clipped",
                transform=ax.transAxes,
                va="top",
                fontsize="x-small",
            )
    handles, _ = ax.get_legend_handles_labels()
    handles += [Patch(color=c, alpha=0.25, label=lab) for c, lab in shade.values()]
    ax.legend(
        handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize="small", ncol=6
    )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("normal force f_z [N]")
    ax.set_title("Foot normal forces applied by the plant; support phases shaded")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


class FigureError(RuntimeError):
    """A figure of write_figures could not be written (the message names it)."""


_JOBS = []  # in a worker process of write_figures: its jobs (inherited at the fork)


def _set_jobs(jobs) -> None:
    """Store jobs in a worker process (a ProcessPoolExecutor initializer)."""
    _JOBS[:] = jobs


def _run_job_at(k: int):
    """Return the path of the k-th stored job, drawn in this worker process."""
    _, fn, args = _JOBS[k]
    return fn(*args)


def _can_fork() -> bool:
    """Return True if this process may fork worker processes (not a daemon, fork exists)."""
    import multiprocessing

    # Without fork each worker would import matplotlib again (slower than drawing here);
    # a daemonic process (e.g. a multiprocessing pool's worker) may not have children.
    return (
        "fork" in multiprocessing.get_all_start_methods()
        and not multiprocessing.current_process().daemon
    )


def default_workers(jobs: int = 4) -> int:
    """Return the worker processes write_figures uses by default for jobs figures."""
    import os

    if not _can_fork():
        return 1
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(jobs, cores or 1))


def _run_serial(jobs, failed: list) -> list:
    """Return the paths of the jobs drawn here, one after the other; failures go to failed."""
    results = []
    for name, fn, args in jobs:
        try:
            results.append(fn(*args))
        except Exception as err:  # reported by the caller, naming the figure
            failed.append((name, err))
    return results


def _run_parallel(jobs, workers: int, failed: list) -> list | None:
    """Return the paths of the jobs drawn in workers forked processes (failures go to
    failed), or None if no process could be forked (nothing drawn)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # fork: the workers inherit matplotlib's import and the jobs (closures and the log are
    # not pickled); only the results (paths) and exceptions come back.
    context = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_set_jobs,
                               initargs=(jobs,))  # fmt: skip
    with pool:
        try:  # the first submit forks the workers
            futures = {k: pool.submit(_run_job_at, k) for k in _costliest_first(jobs)}
        except OSError as err:  # e.g. no memory or processes left for a fork
            _log.warning("figures drawn one after the other: cannot fork workers (%s)", err)
            pool.shutdown(wait=True, cancel_futures=True)
            return None
        return _gather(futures, jobs, failed)


def _costliest_first(jobs) -> list[int]:
    """Return the job indices, the slowest figures (`_COST`) first."""
    return sorted(range(len(jobs)), key=lambda k: -_COST.get(jobs[k][0], 0.0))


def _gather(futures: dict, jobs, failed: list) -> list:
    """Return the results of the futures {job index: future} in job order (failures, named
    by their figure, go to failed)."""
    results = []
    for k, (name, _, _) in enumerate(jobs):
        try:
            results.append(futures[k].result())
        except Exception as err:  # reported by the caller, naming the figure
            failed.append((name, err))
    return results


def _warm_worker() -> None:
    """Initialize a pre-started figure worker: ignore Ctrl-C (the parent process handles it
    and shuts the workers down) and import matplotlib's figure and Agg modules."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import matplotlib.patches  # noqa: F401


@contextlib.contextmanager
def _sigint_ignored():
    """Ignore SIGINT inside (main thread only; elsewhere nothing changes): processes forked
    inside inherit the disposition."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _ready() -> bool:
    return True


def _draw(fn, args):
    """Return fn(*args) (a figure job sent to a pre-started worker, pickled)."""
    return fn(*args)


class FigureWorkers:
    """Figure worker processes started ahead of write_figures (a context manager).

    Started before a simulation, the workers import matplotlib on another core while the
    walk runs, and write_figures(..., workers=this) then only sends them the log and the
    jobs (pickled). workers: the number of processes (default: `default_workers`); where
    they cannot be forked, `pool` is None and write_figures draws the figures here.
    """

    def __init__(self, workers: int | None = None):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        n = default_workers() if workers is None else int(workers)
        self.pool = None
        if n < 2 or not _can_fork():
            return
        context = multiprocessing.get_context("fork")
        pool = ProcessPoolExecutor(n, mp_context=context, initializer=_warm_worker)
        with _sigint_ignored():  # the workers ignore Ctrl-C from their first instruction
            try:  # n submits at once fork the n workers now
                for _ in range(n):
                    pool.submit(_ready)
            except OSError as err:  # e.g. no memory or processes left for a fork
                _log.warning("figures drawn one after the other: cannot fork workers (%s)", err)
                pool.shutdown(wait=False, cancel_futures=True)
                return
        self.pool = pool

    def close(self) -> None:
        """Stop the workers (idempotent)."""
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _run_on(pool, jobs, failed: list) -> list:
    """Return the paths of the jobs drawn by a started pool (failures go to failed)."""
    futures = {k: pool.submit(_draw, jobs[k][1], jobs[k][2]) for k in _costliest_first(jobs)}
    return _gather(futures, jobs, failed)


def _raise_failed(failed) -> None:
    """Raise FigureError for [(figure name, exception)], naming the figures and the cause."""
    from concurrent.futures.process import BrokenProcessPool

    raised = [(name, err) for name, err in failed if not isinstance(err, BrokenProcessPool)]
    lost = [name for name, err in failed if isinstance(err, BrokenProcessPool)]
    if raised:
        name, err = raised[0]
        others = [n for n, _ in raised[1:]] + lost
        more = f" (also not written: {', '.join(others)})" if others else ""
        raise FigureError(f"{name} not written: {type(err).__name__}: {err}{more}") from err
    err = failed[0][1]
    raise FigureError(f"{', '.join(lost)} not written: a worker process died ({err})") from err


_ORDER = ("zmp.png", "com.png", "forces.png", "path.png", "snapshots.png")  # written order
# Relative drawing times: the longest are started first (the last to start is a short one).
_COST = {"snapshots.png": 4.0, "com.png": 3.0, "zmp.png": 1.5, "path.png": 1.5, "forces.png": 1.0}


def write_figures(log, out_dir, robot=None, *, workers=None, terrain=None) -> list[Path]:
    """Return the paths of zmp.png, com.png, forces.png (path.png for a planned walk: steered
    or over the known terrain, whose contours it draws; snapshots.png given the robot)
    written.

    The figures are drawn in workers processes (forked; default: default_workers(), one per
    figure up to the cores; 1, or where fork is unavailable: in this process, one after the
    other; or a started `FigureWorkers`); the PNGs are the same either way. A figure that
    cannot be drawn raises FigureError naming it (after the others are written).
    """
    out = Path(out_dir)
    L = check_log(log)
    jobs = [
        ("zmp.png", plot_zmp, (L, out / "zmp.png")),
        ("com.png", plot_com, (L, out / "com.png")),
        ("forces.png", plot_forces, (L, out / "forces.png")),
    ]
    if "heading_ref" in L:  # a steered walk: its path from above
        jobs.append(("path.png", partial(plot_path, terrain=terrain), (L, out / "path.png")))
    failed = []  # [(figure name, exception)]
    if robot is not None:
        from biped_drake.report.snapshots import draw_snapshots, snapshot_panels

        try:  # the robot's kinematics here; the drawing may go to a worker
            panels = snapshot_panels(L, robot, terrain=terrain)
        except Exception as err:
            failed.append(("snapshots.png", err))
        else:
            jobs.append(("snapshots.png", draw_snapshots, (panels, out / "snapshots.png")))
    results = None
    if isinstance(workers, FigureWorkers):
        pool = workers.pool
        workers = 1  # no pool (it could not fork): here, one after the other
        if pool is not None:
            results = _run_on(pool, jobs, failed)
    workers = default_workers(len(jobs)) if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if results is None and workers > 1 and len(jobs) > 1 and _can_fork():
        import matplotlib.figure  # noqa: F401  (once here, not in each worker)

        results = _run_parallel(jobs, min(workers, len(jobs)), failed)
    if results is None:
        results = _run_serial(jobs, failed)
    if failed:
        _raise_failed(sorted(failed, key=lambda f: _ORDER.index(f[0])))
    return results
