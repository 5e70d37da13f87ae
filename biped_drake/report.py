"""Metrics, summary table, results folder and figures (paper Figs 8-9) of a walking run.

Input is the log dict of DESIGN's results folder, sampled every control period (T samples):

    t (T,) [s]; x (T, 12+N), v (T, 6+N) paper state; com, com_ref (T, 3) [m]; zmp (T, 3) [m];
    wrench_right, wrench_left (T, 6) [f (N), n (N m) about the foot center], world frame;
    foot_right, foot_left (T, 3) foot-center (sole center) positions in world [m];
    support (T,) 0 = double, 1 = right, 2 = left, 3 = none.
    Optional: foot_yaw_right, foot_yaw_left (T,) sole yaw about world z [rad] (default 0).

Everything here is numpy (+ matplotlib's object API for figures, no pyplot and no global
backend change: ``Figure.savefig`` renders with Agg). Frames: world W, x forward, y left, z up.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

__all__ = [
    "FALL_CLEARANCE",
    "FALL_HEIGHT_RATIO",
    "FALL_TILT_DEG",
    "FIGURES",
    "OUTCOMES",
    "PAPER",
    "SOLE_SIZE",
    "RESULT_FILES",
    "check_log",
    "clear_results",
    "holds_results",
    "compute_metrics",
    "fall_mask",
    "fall_reason",
    "fall_signals",
    "plot_com",
    "plot_forces",
    "plot_zmp",
    "polygon_margin",
    "sole_corners",
    "summary_table",
    "support_polygon_points",
    "tilt_deg",
    "touchdowns",
    "write_figures",
    "write_results",
    "zmp_margins",
]

SOLE_SIZE = (0.2, 0.1)  # [m] sole depth (x) x width (y) of the paper's foot, Table 2
# The one definition of a fall (DESIGN "How a run ends"), used by the run's FallMonitor, the
# metrics and the sweeps: any of these three.
FALL_TILT_DEG = 30.0  # base z axis tilted more than this from the world z axis [deg]
FALL_HEIGHT_RATIO = 0.7  # COM height above the ground below this fraction of its nominal
FALL_CLEARANCE = 0.0  # [m] a link other than a foot at or below this height: touches ground
OUTCOMES = ("completed", "fell", "stopped", "interrupted")
PAPER = {"mean_speed": 0.25, "step_period_mean": 0.5, "double_support_mean": 0.05}  # Sim. res.
FIGURES = ("zmp.png", "com.png", "forces.png")

DOUBLE, RIGHT, LEFT, NONE = 0, 1, 2, 3
_REQUIRED = {  # key: trailing shape (None = any width)
    "t": (),
    "x": (None,),
    "v": (None,),
    "com": (3,),
    "com_ref": (3,),
    "zmp": (3,),
    "wrench_right": (6,),
    "wrench_left": (6,),
    "foot_right": (3,),
    "foot_left": (3,),
    "support": (),
}


def check_log(log) -> dict:
    """Return the log's arrays as numpy arrays after checking keys, shapes and sample count."""
    if not hasattr(log, "keys"):
        raise TypeError(f"log must be a mapping of arrays, got {type(log).__name__}")
    missing = [k for k in _REQUIRED if k not in log]
    if missing:
        raise ValueError(f"log is missing keys {missing}")
    out = {k: np.asarray(log[k]) for k in log.keys()}
    T = out["t"].shape[0] if out["t"].ndim == 1 else -1
    if T < 1:
        raise ValueError(f"log['t'] must be 1-D with at least 1 sample, got shape {out['t'].shape}")
    for key, tail in _REQUIRED.items():
        a = out[key]
        if a.ndim != 1 + len(tail) or a.shape[0] != T:
            raise ValueError(f"log[{key!r}] must have shape ({T}, ...) with ndim {1 + len(tail)}")
        if tail and tail[0] is not None and a.shape[1] != tail[0]:
            raise ValueError(f"log[{key!r}] must have shape ({T}, {tail[0]}), got {a.shape}")
    if out["x"].shape[1] < 12:
        raise ValueError(f"log['x'] must have at least 12 columns (p_B, A_B), got {out['x'].shape}")
    if np.any(np.diff(out["t"]) <= 0):
        raise ValueError("log['t'] must be strictly increasing")
    s = out["support"]
    if not np.all(np.isin(s, (DOUBLE, RIGHT, LEFT, NONE))):
        raise ValueError("log['support'] values must be 0 (double), 1 (right), 2 (left), 3 (none)")
    out["support"] = s.astype(int)
    for key in ("foot_yaw_right", "foot_yaw_left"):
        if key in out and out[key].shape != (T,):
            raise ValueError(f"log[{key!r}] must have shape ({T},), got {out[key].shape}")
    return out


# --- support polygon ------------------------------------------------------------------------


def sole_corners(center, yaw=None, size=SOLE_SIZE) -> np.ndarray:
    """Return the 4 sole corners (..., 4, 2) in world xy [m], CCW, of soles at center (..., >=2)."""
    c = np.asarray(center, dtype=float)[..., :2]
    a, b = 0.5 * float(size[0]), 0.5 * float(size[1])
    local = np.array([[a, b], [-a, b], [-a, -b], [a, -b]])  # sole frame, CCW seen from +z
    if yaw is None:
        return c[..., None, :] + local
    yaw = np.asarray(yaw, dtype=float)
    cz, sz = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    x = cz * local[:, 0] - sz * local[:, 1]
    y = sz * local[:, 0] + cz * local[:, 1]
    return c[..., None, :] + np.stack([x, y], axis=-1)


def polygon_margin(points, p) -> np.ndarray:
    """Return the signed distance [m] of p (T, 2) to the convex hull of points (T, K, 2).

    Positive inside (distance to the hull's boundary), negative outside (minus the distance
    to the hull). Vectorized over T: a pair (i, j) of points is a hull edge when every point
    lies on one side of its line; collinear or repeated points are harmless.
    """
    P = np.asarray(points, dtype=float)
    q = np.asarray(p, dtype=float)
    if P.ndim != 3 or P.shape[2] != 2 or P.shape[1] < 3:
        raise ValueError(f"points must have shape (T, K >= 3, 2), got {P.shape}")
    if q.shape != (P.shape[0], 2):
        raise ValueError(f"p must have shape ({P.shape[0]}, 2), got {q.shape}")
    K = P.shape[1]
    i, j = np.triu_indices(K, k=1)
    A, B = P[:, i, :], P[:, j, :]  # (T, E, 2) candidate edges
    d = B - A
    length = np.linalg.norm(d, axis=-1)  # (T, E)
    ok = length > 1e-12
    safe = np.where(ok, length, 1.0)
    n = np.stack([d[..., 1], -d[..., 0]], axis=-1) / safe[..., None]  # unit right normal
    s = np.einsum("tek,tmk->tem", n, P) - np.einsum("tek,tek->te", n, A)[..., None]  # (T,E,K)
    tol = 1e-9  # [m] points this close to a line count as on it (coordinates are ~1 m)
    right = np.all(s <= tol, axis=-1)
    left = np.all(s >= -tol, axis=-1)
    hull = ok & (right ^ left)  # both: all points collinear (degenerate), not an edge
    n_out = np.where(left[..., None], -n, n)  # outward normal: every point on its inner side
    h = np.einsum("tek,tk->te", n_out, q) - np.einsum("tek,tek->te", n_out, A)  # > 0 outside
    inside = np.all(np.where(hull, h <= 0.0, True), axis=-1)
    depth = np.min(np.where(hull, -h, np.inf), axis=-1)
    # Outside: distance to the nearest hull edge segment.
    u = np.clip(np.einsum("tek,tek->te", q[:, None, :] - A, d) / safe**2, 0.0, 1.0)
    seg = np.linalg.norm(A + u[..., None] * d - q[:, None, :], axis=-1)
    dist = np.min(np.where(hull, seg, np.inf), axis=-1)
    return np.where(inside, depth, -dist)


def support_polygon_points(log, size=SOLE_SIZE) -> np.ndarray:
    """Return (T, 8, 2) world-xy points whose hull is the support polygon [m] (NaN: no support)."""
    L = check_log(log)
    right = sole_corners(L["foot_right"], L.get("foot_yaw_right"), size)
    left = sole_corners(L["foot_left"], L.get("foot_yaw_left"), size)
    code = _contact_codes(L)
    s = code[:, None, None]
    first = np.where(s == LEFT, left, right)
    second = np.where(s == RIGHT, right, left)
    pts = np.concatenate([first, second], axis=1)
    pts[code == NONE] = np.nan
    return pts


def _contact_codes(L) -> np.ndarray:
    """Return the feet in contact per sample: log['contact'] if logged (the raw contact the
    plant applied; 'support' may be debounced into gait phases), else log['support']."""
    c = L.get("contact")
    if c is None:
        return L["support"]
    c = np.asarray(c).astype(int)
    if c.shape != L["support"].shape or not np.all(np.isin(c, (DOUBLE, RIGHT, LEFT, NONE))):
        raise ValueError("log['contact'] must be like log['support'] (codes 0-3)")
    return c


def zmp_margins(log, size=SOLE_SIZE) -> np.ndarray:
    """Return the ZMP's signed distance [m] to the support polygon boundary (T,), + inside.

    The support polygon is the convex hull of the soles in contact (log['contact'] if logged,
    else log['support']; rectangles of `size` centered at the foot centers, yawed by
    foot_yaw_* when logged); NaN where no foot is in contact.
    """
    L = check_log(log)
    pts = support_polygon_points(L, size)
    out = np.full(L["t"].shape[0], np.nan)
    has = _contact_codes(L) != NONE
    if np.any(has):
        out[has] = polygon_margin(pts[has], L["zmp"][has, :2])
    return out


# --- gait events ------------------------------------------------------------------------------


def touchdowns(support) -> tuple[np.ndarray, np.ndarray]:
    """Return (sample indices, foot codes 1 = right / 2 = left) where a foot enters support."""
    s = np.asarray(support, dtype=int)
    right = (s == DOUBLE) | (s == RIGHT)
    left = (s == DOUBLE) | (s == LEFT)
    r = np.flatnonzero(right[1:] & ~right[:-1]) + 1
    lt = np.flatnonzero(left[1:] & ~left[:-1]) + 1
    idx = np.concatenate([r, lt])
    foot = np.concatenate([np.full(r.size, RIGHT), np.full(lt.size, LEFT)])
    order = np.lexsort((foot, idx))
    return idx[order], foot[order]


def _runs(mask) -> list[tuple[int, int]]:
    """Return [start, stop) index pairs of the True runs of a 1-D boolean mask."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(m[1:] != m[:-1])
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True))


def _stats(a) -> dict:
    """Return mean/std/min/max of a 1-D array (None for an empty one)."""
    a = np.asarray(a, dtype=float)
    if a.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None}
    return {"mean": a.mean(), "std": a.std(), "min": a.min(), "max": a.max()}


def tilt_deg(x) -> np.ndarray:
    """Return the angle [deg] between the base z axis (A_B column 3) and the world z axis."""
    A22 = np.asarray(x, dtype=float)[..., 3 + 8]  # A_B row-major at x[3:12]; element (2, 2)
    return np.degrees(np.arccos(np.clip(A22, -1.0, 1.0)))


def fall_mask(tilt, com_height, clearance, nominal_height) -> np.ndarray:
    """Return True where the robot has fallen (DESIGN "How a run ends"), elementwise.

    tilt [deg] of the base z axis from the world z axis; com_height [m] of the COM above the
    ground below it; clearance [m] of the lowest non-foot link above the ground (inf: not
    known); nominal_height [m] the walk's nominal COM height. Fallen: tilt over
    FALL_TILT_DEG, COM below FALL_HEIGHT_RATIO of nominal, or a non-foot link touching.
    """
    tilt, com_height, clearance = (
        np.asarray(a, dtype=float) for a in (tilt, com_height, clearance)
    )
    return (
        (tilt > FALL_TILT_DEG)
        | (com_height < FALL_HEIGHT_RATIO * float(nominal_height))
        | (clearance <= FALL_CLEARANCE)
    )


def fall_reason(tilt, com_height, clearance, nominal_height, link: str = "") -> str | None:
    """Return why the robot has fallen at one sample (one line), or None if it has not."""
    if tilt > FALL_TILT_DEG:
        return f"body tilt {tilt:.1f} deg > {FALL_TILT_DEG:g} deg"
    if com_height < FALL_HEIGHT_RATIO * nominal_height:
        return (
            f"COM height {com_height:.3f} m < {FALL_HEIGHT_RATIO:.0%} of nominal "
            f"{nominal_height:.3f} m"
        )
    if clearance <= FALL_CLEARANCE:
        what = f"link {link!r}" if link else "a link other than a foot"
        return f"{what} touches the ground"
    return None


def fall_signals(L) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Return (tilt [deg], COM height [m], non-foot clearance [m], nominal COM height [m]).

    From the log's FallMonitor keys (tilt, com_height, body_clearance, com_height_nominal)
    where present; otherwise tilt from x, the COM height above z = 0, clearance unknown (inf)
    and the initial COM height as nominal.
    """
    T = L["t"].shape[0]
    tilt = L["tilt"] if "tilt" in L else tilt_deg(L["x"])
    height = L["com_height"] if "com_height" in L else L["com"][:, 2]
    clearance = L["body_clearance"] if "body_clearance" in L else np.full(T, np.inf)
    nominal = L.get("com_height_nominal")
    nominal = float(nominal) if nominal is not None else float(L["com"][0, 2])
    return np.asarray(tilt, float), np.asarray(height, float), np.asarray(clearance, float), nominal


def compute_metrics(log, wall_time: float | None = None, *, window: float = 5.0, size=SOLE_SIZE):
    """Return a dict of the run's metrics (SI units; see the module and key names).

    Window: the last `window` s of the log, or its last half if the log is shorter than
    2 * window. Keys:
      duration [s] (t[-1] - t[0]); window [s];
      distance [m]: COM x at the end minus at the start;
      mean_speed [m/s]: COM x displacement over the window / its length;
      steps: number of touchdowns (a foot entering support: support 1/2 -> 0, or 3 -> 1/2)
        after the first lift-off (first sample with support 1 or 2), so the initial landing
        and the standing phase are not steps; touchdown_times [s], touchdown_feet;
      step_period_{mean,std,min,max} [s]: intervals between consecutive touchdowns;
      double_support_mean [s]: mean length of the double-support phases that start after
        the first lift-off and end inside the log; double_support_phases: their number;
      zmp_margin_min [m]: min over samples with support != 3 of the ZMP's signed distance to
        the support polygon boundary (+ inside); zmp_outside_fraction of those samples;
      com_rms_error [m]: RMS over the window of the horizontal (x, y) COM error |com - com_ref|;
        com_rms_error_x, com_rms_error_y [m] per axis;
      lateral_drift [m]: mean COM y over the window minus the initial COM y (signed, + left);
      fell: `fall_mask` at some sample (tilt > 30 deg, COM below 70 % of nominal, a non-foot
        link touching the ground); fall_time [s] (first such sample, None if not fell);
        max_tilt_deg; min_com_height [m] (above the ground; `fall_signals`);
      dynamics_error_H, dynamics_error_b (only when the log has "dynamics_error", the
        walking diagram's DynamicsVerifier output): the worst relative errors of the
        Newton-Euler H and b against MultibodyPlant at the simulated states;
      wall_time [s] (given) and real_time_factor = duration / wall_time (> 1: faster than real).
    """
    L = check_log(log)
    t, com, ref, s = L["t"], L["com"], L["com_ref"], L["support"]
    duration = float(t[-1] - t[0])
    w = min(float(window), 0.5 * duration)
    i0 = int(np.searchsorted(t, t[-1] - w - 1e-9 * max(1.0, abs(t[-1]))))  # 1e-9: float slack
    win = slice(i0, None)
    m: dict = {"duration": duration, "window": float(t[-1] - t[i0])}
    m["distance"] = float(com[-1, 0] - com[0, 0])
    span = float(t[-1] - t[i0])
    m["mean_speed"] = float((com[-1, 0] - com[i0, 0]) / span) if span > 0.0 else None

    # Gait events count from the first lift-off (support 1 or 2): the initial landing on
    # the ground and the standing double support before walking are not steps.
    single = np.flatnonzero((s == RIGHT) | (s == LEFT))
    start = int(single[0]) if single.size else t.size
    idx, foot = touchdowns(s)
    keep = idx > start
    idx, foot = idx[keep], foot[keep]
    td = t[idx]
    m["steps"] = int(idx.size)
    m["touchdown_times"] = td.tolist()
    m["touchdown_feet"] = ["right" if f == RIGHT else "left" for f in foot]
    for k, v in _stats(np.diff(td)).items():
        m[f"step_period_{k}"] = v
    ds = [t[b] - t[a] for a, b in _runs(s == DOUBLE) if a > start and b < t.size]
    m["double_support_mean"] = float(np.mean(ds)) if ds else None
    m["double_support_phases"] = len(ds)

    margins = zmp_margins(L, size)
    has = ~np.isnan(margins)
    m["zmp_margin_min"] = float(margins[has].min()) if np.any(has) else None
    m["zmp_outside_fraction"] = float(np.mean(margins[has] < 0.0)) if np.any(has) else None

    e = (com - ref)[win, :2]
    m["com_rms_error"] = float(np.sqrt(np.mean(np.sum(e**2, axis=1))))
    m["com_rms_error_x"] = float(np.sqrt(np.mean(e[:, 0] ** 2)))
    m["com_rms_error_y"] = float(np.sqrt(np.mean(e[:, 1] ** 2)))
    m["lateral_drift"] = float(np.mean(com[win, 1]) - com[0, 1])

    tilt, height, clearance, nominal = fall_signals(L)
    fallen = fall_mask(tilt, height, clearance, nominal)
    m["fell"] = bool(np.any(fallen))
    m["fall_time"] = float(t[np.argmax(fallen)]) if m["fell"] else None
    m["max_tilt_deg"] = float(tilt.max())
    m["min_com_height"] = float(height.min())
    m["nominal_com_height"] = nominal
    dyn = L.get("dynamics_error")
    if dyn is not None and dyn.ndim == 2 and dyn.shape[1] == 4:
        # the DynamicsVerifier's worst relative errors of H and b vs MultibodyPlant
        m["dynamics_error_H"] = float(dyn[:, 2].max())
        m["dynamics_error_b"] = float(dyn[:, 3].max())

    if wall_time is not None:
        wall = float(wall_time)
        if not (math.isfinite(wall) and wall > 0.0):
            raise ValueError(f"wall_time must be a positive number of seconds, got {wall_time!r}")
        m["wall_time"] = wall
        m["real_time_factor"] = duration / wall
    else:
        m["wall_time"] = None
        m["real_time_factor"] = None
    return {k: _plain(v) for k, v in m.items()}


def _plain(v):
    """Return v as plain JSON-ready Python (numpy scalars -> float/int, NaN/inf -> None)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


# --- summary table ------------------------------------------------------------------------------


def _fmt(v, spec: str) -> str:
    """Return v formatted with spec, or '-' when it is None."""
    return "-" if v is None else format(v, spec)


def summary_table(metrics: dict, config=None, outcome: dict | None = None) -> str:
    """Return a text table of the main metrics beside the paper's values (and the command).

    outcome: the run's {"outcome", "end_time", "reason"} (`write_results`), shown first.
    """
    m = metrics
    o = outcome or {}
    g = getattr(config, "gait", None)
    sp = m.get("step_period_mean")
    sd = m.get("step_period_std")
    period = "-" if sp is None else f"{sp:.3f} ± {sd:.3f}"
    kind = o.get("outcome") or ("fell" if m.get("fell") else "completed")
    end = o.get("end_time")
    if end is not None and kind != "completed":
        kind = f"{kind} at t = {end:.3f} s"
    rows = [
        ("outcome", kind, "completed", "completed"),
        ("simulated time [s]", _fmt(m.get("duration"), ".2f"), "-", "-"),
        ("distance walked [m]", _fmt(m.get("distance"), ".3f"), "-", "-"),
        (
            f"mean speed, last {_fmt(m.get('window'), '.1f')} s [m/s]",
            _fmt(m.get("mean_speed"), ".3f"),
            _fmt(g.velocity, ".3f") if g else "-",
            f"{PAPER['mean_speed']:.2f}",
        ),
        ("steps (touchdowns)", str(m.get("steps", "-")), "-", "-"),
        (
            "step period [s]",
            period,
            _fmt(g.step_period, ".3f") if g else "-",
            f"{PAPER['step_period_mean']:.2f}",
        ),
        (
            "double support [s]",
            _fmt(m.get("double_support_mean"), ".3f"),
            _fmt(g.double_support, ".3f") if g else "-",
            f"{PAPER['double_support_mean']:.2f}",
        ),
        ("min ZMP margin [m]", _fmt(m.get("zmp_margin_min"), ".4f"), "-", "> 0 (Fig. 8)"),
        ("COM RMS error (x, y) [m]", _fmt(m.get("com_rms_error"), ".4f"), "-", "-> 0 (Fig. 9)"),
        ("lateral drift [m]", _fmt(m.get("lateral_drift"), "+.3f"), "0", "-"),
        ("max body tilt [deg]", _fmt(m.get("max_tilt_deg"), ".1f"), f"< {FALL_TILT_DEG:g}", "-"),
        (
            "min COM height [m]",
            _fmt(m.get("min_com_height"), ".3f"),
            f"> {FALL_HEIGHT_RATIO:g} x {_fmt(m.get('nominal_com_height'), '.3f')}",
            "-",
        ),
        (
            "H, b vs MultibodyPlant (rel.)",
            f"{_fmt(m.get('dynamics_error_H'), '.1e')}, {_fmt(m.get('dynamics_error_b'), '.1e')}",
            "-",
            "-",
        ),
        ("wall time [s]", _fmt(m.get("wall_time"), ".2f"), "-", "-"),
        ("real-time factor", _fmt(m.get("real_time_factor"), ".2f"), "-", "-"),
    ]
    head = ("quantity", "this run", "command", "paper")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(4)]

    def line(r):
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        )

    rule = "-" * len(line(head))
    lines = [line(head), rule, *(line(r) for r in rows)]
    if o.get("reason"):
        lines.append(f"reason: {o['reason']}")
    return "\n".join(lines)


# --- results folder -----------------------------------------------------------------------------


def _config_dict(config):
    """Return a config (dataclass, mapping or None) as a JSON-ready dict (or None)."""
    if config is None:
        return None
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return _plain(dataclasses.asdict(config))
    if hasattr(config, "keys"):
        return _plain(dict(config))
    raise TypeError(f"config must be a dataclass, a mapping or None, got {type(config).__name__}")


RESULT_FILES = (
    "log.npz",
    "summary.json",
    "config.yaml",
    "replay.html",
    "traceback.txt",
    *FIGURES,
    "snapshots.png",
)  # what a walking run writes into its results folder (and `--overwrite` clears)


def holds_results(out_dir) -> bool:
    """Return True if the folder holds a walking run's results (a summary.json or log.npz)."""
    out = Path(out_dir)
    return (out / "summary.json").exists() or (out / "log.npz").exists()


def clear_results(out_dir) -> list[Path]:
    """Delete a previous run's RESULT_FILES from the folder; return the paths removed."""
    removed = []
    for name in RESULT_FILES:
        path = Path(out_dir) / name
        if path.is_file() or path.is_symlink():
            path.unlink()
            removed.append(path)
    return removed


def write_results(out_dir, log, metrics: dict, config=None, outcome: dict | None = None) -> dict:
    """Write log.npz, summary.json (and config.yaml for a WalkConfig); return {name: Path}.

    outcome: {"outcome": one of OUTCOMES, "end_time": [s], "reason": str or None}, written
    at the top of summary.json (DESIGN "How a run ends"); default: completed or fell from
    the metrics, at the log's last sample.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    L = check_log(log)
    if outcome is None:
        outcome = {
            "outcome": "fell" if metrics.get("fell") else "completed",
            "end_time": float(L["t"][-1]),
            "reason": None,
        }
    if outcome.get("outcome") not in OUTCOMES:
        raise ValueError(f"outcome must be one of {OUTCOMES}, got {outcome.get('outcome')!r}")
    paths = {"log.npz": out / "log.npz", "summary.json": out / "summary.json"}
    np.savez_compressed(paths["log.npz"], **L)
    summary = {
        "outcome": outcome["outcome"],
        "end_time": _plain(outcome.get("end_time")),
        "reason": outcome.get("reason"),
        "config": _config_dict(config),
        "metrics": _plain(metrics),
    }
    paths["summary.json"].write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    if type(config).__name__ == "WalkConfig":  # echo, re-runnable with --config
        from biped_drake.config import dump_config  # pydrake import only when needed

        paths["config.yaml"] = out / "config.yaml"
        paths["config.yaml"].write_text(dump_config(config))
    return paths


# --- figures --------------------------------------------------------------------------------------


def _figure(*args, **kwargs):
    """Return a matplotlib Figure not registered with pyplot (renders with Agg on savefig)."""
    from matplotlib.figure import Figure

    return Figure(*args, **kwargs)


def _save(fig, path) -> Path:
    """Save fig as PNG to path (parents created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


_COLORS = {RIGHT: "tab:red", LEFT: "tab:blue"}


def plot_zmp(log, path, *, size=SOLE_SIZE) -> Path:
    """Save Fig. 8: the ZMP path over the footprints at touchdown, top view (x, y [m])."""
    from matplotlib.patches import Patch, Polygon

    L = check_log(log)
    s = L["support"]
    fig = _figure(figsize=(10, 4))
    ax = fig.add_subplot()
    prints = [(0, RIGHT), (0, LEFT)] if s[0] != NONE else []
    prints += list(zip(*touchdowns(s), strict=True))
    for i, foot in prints:
        key = "right" if foot == RIGHT else "left"
        yaw = L.get(f"foot_yaw_{key}")
        corners = sole_corners(L[f"foot_{key}"][i], None if yaw is None else yaw[i], size)
        ax.add_patch(
            Polygon(corners, closed=True, fill=True, alpha=0.15, color=_COLORS[foot], lw=1.0)
        )
    zmp = np.where((s == NONE)[:, None], np.nan, L["zmp"][:, :2])
    ax.plot(L["com"][:, 0], L["com"][:, 1], color="0.5", ls="--", lw=1.0, label="COM")
    ax.plot(zmp[:, 0], zmp[:, 1], color="k", lw=1.0, label="ZMP")
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Patch(color=_COLORS[RIGHT], alpha=0.3, label="right footprint"),
        Patch(color=_COLORS[LEFT], alpha=0.3, label="left footprint"),
    ]
    ax.legend(handles=handles, loc="upper left", fontsize="small", ncol=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Trajectory of the zero moment point (cf. paper Fig. 8)")
    ax.grid(True, alpha=0.3)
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


def plot_com(log, path, *, inset: tuple[float, float] | None = None) -> Path:
    """Save Fig. 9: COM x, y [m] vs time [s] with the reference (a-b), magnified (c-d)."""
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
    """Save the normal force f_z [N] of each foot vs time [s], support phases shaded."""
    from matplotlib.patches import Patch

    L = check_log(log)
    t, s = L["t"], L["support"]
    fig = _figure(figsize=(10, 4))
    ax = fig.add_subplot()
    shade = {DOUBLE: ("0.6", "double support"), RIGHT: ("tab:red", "right support")}
    shade[LEFT] = ("tab:blue", "left support")
    for code, (color, _) in shade.items():
        for a, b in _runs(s == code):
            ax.axvspan(t[a], t[min(b, t.size - 1)], color=color, alpha=0.12, lw=0)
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


def write_figures(log, out_dir, robot=None) -> list[Path]:
    """Write zmp.png, com.png, forces.png (and snapshots.png given the robot); return paths."""
    out = Path(out_dir)
    L = check_log(log)
    paths = [
        plot_zmp(L, out / "zmp.png"),
        plot_com(L, out / "com.png"),
        plot_forces(L, out / "forces.png"),
    ]
    if robot is not None:
        from biped_drake.figures_extra import plot_snapshots

        paths.append(plot_snapshots(L, out / "snapshots.png", robot))
    return paths
