"""Metrics of a walking run (one definition each): ZMP and its margin, the fall, slip, steps.

Input is the log dict of DESIGN's results folder, sampled every control period (T samples):

    t (T,) [s]; x (T, 12+N), v (T, 6+N) paper state; com, com_ref (T, 3) [m]; zmp (T, 3) [m];
    wrench_right, wrench_left (T, 6) [f (N), n (N m) about the foot center], world frame;
    foot_right, foot_left (T, 3) foot-center (sole center) positions in world [m];
    support (T,) 0 = double, 1 = right, 2 = left, 3 = none.
    Optional: foot_yaw_right, foot_yaw_left (T,) sole yaw about world z [rad] (default 0);
    contact (T,) the raw contact codes; tilt, com_height, body_clearance, foot_penetration (T,) and
    com_height_nominal (the FallMonitor's signals); dynamics_error (T, 4) (the verifier's);
    heading_ref (T,) the commanded heading of a steered walk [rad] (`heading_metrics`);
    cop_right, cop_left (T, 2) each sole's centre of pressure in its frame [m] (`sole_cop`).

One definition each, used by the run, the report, the benchmarks and the sweeps: `zmp`
(the zero moment point of foot wrenches on a plane, paper Fig. 8), `zmp_margins` (its signed
distance to the support polygon), `fall_mask` / `fall_reason` (DESIGN "How a run ends"),
`foot_slip`, `touchdowns`. numpy only; frames: world W, x forward, y left, z up.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT
from biped_drake.model.dynamics import GRAVITY

__all__ = [
    "FALL_CLEARANCE",
    "FALL_FOOT_PENETRATION",
    "FALL_HEIGHT_RATIO",
    "FALL_TILT_DEG",
    "SOLE_SIZE",
    "SLIP_LOAD",
    "SUPPORT_LOAD",
    "check_log",
    "compute_metrics",
    "cop_margins",
    "fall_mask",
    "fall_reason",
    "fall_signals",
    "heading_metrics",
    "foot_slip",
    "lowest_contact_point",
    "plain",
    "polygon_margin",
    "runs",
    "sole_cop",
    "sole_corners",
    "support_polygon_points",
    "tilt_deg",
    "touchdowns",
    "zmp",
    "zmp_margins",
]

SOLE_SIZE = (0.2, 0.1)  # [m] sole depth (x) x width (y) of the paper's foot, Table 2
# The one definition of a fall (DESIGN "How a run ends"), used by the run's FallMonitor, the
# metrics and the sweeps: any of these four.
FALL_TILT_DEG = 30.0  # base z axis tilted more than this from the world z axis [deg]
FALL_HEIGHT_RATIO = 0.7  # COM height above the ground below this fraction of its nominal
FALL_CLEARANCE = 0.0  # [m] a link other than a foot at or below this height: touches ground
# [m] the feet's collision boxes interpenetrating by more than this: the soles collide (the
# plants do not collide the feet with each other). Below it, a scuff: the position-controlled
# swing foot would be deflected by a few mm (the rigid boxes' square edges and a tilted
# foot make 1-3 mm brushes common when the feet pass 1 cm apart); beyond it, a collision
# the simulated dynamics did not see.
FALL_FOOT_PENETRATION = 0.005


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


def sole_cop(R_WS, wrench) -> np.ndarray:
    """Return the centre of pressure (..., 2) [m] of a sole's wrench [f, n] (..., 6) (W, n
    about the sole centre) in the sole frame S (x forward, y left, from its centre): the
    point of the sole's plane about which the moment is along its normal; NaN where the
    normal force is not positive. R_WS (..., 3, 3)."""
    R = np.asarray(R_WS, dtype=float)
    w = np.asarray(wrench, dtype=float)
    f_S = np.einsum("...ji,...j->...i", R, w[..., :3])
    n_S = np.einsum("...ji,...j->...i", R, w[..., 3:])
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = np.stack([-n_S[..., 1], n_S[..., 0]], axis=-1) / f_S[..., 2:3]  # z x n / f_z
    return np.where(f_S[..., 2:3] > 0.0, cop, np.nan)


def cop_margins(log, size=SOLE_SIZE) -> np.ndarray:
    """Return the signed distance [m] (T,) of the centre of pressure of the one sole in
    contact (log cop_right, cop_left (T, 2), `sole_cop`) to that sole's edges, + inside;
    NaN where both soles or none touch (log['contact'] if logged, else log['support']).
    It is the support check of single support on any ground (a tilted sole included);
    on level ground it equals `zmp_margins` (to the soles' penetration times f_xy / f_z)."""
    L = check_log(log)
    half = 0.5 * np.asarray(size, dtype=float)
    codes = _contact_codes(L)
    out = np.full(L["t"].shape[0], np.nan)
    for code, side in ((RIGHT, "right"), (LEFT, "left")):
        rows = codes == code
        out[rows] = np.min(half - np.abs(L[f"cop_{side}"][rows]), axis=-1)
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


def runs(mask) -> list[tuple[int, int]]:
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


def fall_mask(tilt, com_height, clearance, nominal_height, foot_penetration=0.0) -> np.ndarray:
    """Return True where the robot has fallen (DESIGN "How a run ends"), elementwise.

    tilt [deg] of the base z axis from the world z axis; com_height [m] of the COM above the
    ground below it; clearance [m] of the lowest non-foot link above the ground (inf: not
    known); nominal_height [m] the walk's nominal COM height; foot_penetration [m] of the
    feet's collision boxes (`RobotModel.foot_penetration`; 0: apart or not known). Fallen:
    tilt over FALL_TILT_DEG, COM below FALL_HEIGHT_RATIO of nominal, a non-foot link
    touching, or the feet interpenetrating by more than FALL_FOOT_PENETRATION.
    """
    tilt, com_height, clearance, feet = (
        np.asarray(a, dtype=float) for a in (tilt, com_height, clearance, foot_penetration)
    )
    return (
        (tilt > FALL_TILT_DEG)
        | (com_height < FALL_HEIGHT_RATIO * float(nominal_height))
        | (clearance <= FALL_CLEARANCE)
        | (feet > FALL_FOOT_PENETRATION)
    )


def fall_reason(
    tilt, com_height, clearance, nominal_height, link: str = "", foot_penetration=0.0
) -> str | None:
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
    if foot_penetration > FALL_FOOT_PENETRATION:
        return (
            f"the feet collide ({1e3 * foot_penetration:.1f} mm interpenetration > "
            f"{1e3 * FALL_FOOT_PENETRATION:g} mm)"
        )
    return None


def fall_signals(L) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
    """Return (tilt [deg], COM height [m], non-foot clearance [m], nominal COM height [m],
    feet's penetration [m]).

    From the log's FallMonitor keys (tilt, com_height, body_clearance, com_height_nominal,
    foot_penetration) where present; otherwise tilt from x, the COM height above z = 0,
    clearance unknown (inf), the initial COM height as nominal and no penetration known (0).
    """
    T = L["t"].shape[0]
    tilt = L["tilt"] if "tilt" in L else tilt_deg(L["x"])
    height = L["com_height"] if "com_height" in L else L["com"][:, 2]
    clearance = L["body_clearance"] if "body_clearance" in L else np.full(T, np.inf)
    nominal = L.get("com_height_nominal")
    nominal = float(nominal) if nominal is not None else float(L["com"][0, 2])
    feet = L["foot_penetration"] if "foot_penetration" in L else np.zeros(T)
    return (
        np.asarray(tilt, float), np.asarray(height, float), np.asarray(clearance, float),
        nominal, np.asarray(feet, float),
    )  # fmt: skip


def _gait_metrics(t, s) -> dict:
    """Return the steps, touchdowns, step periods and double supports of a support log.

    Gait events count from the first lift-off (support 1 or 2): the initial landing on the
    ground and the standing double support before walking are not steps.
    """
    m: dict = {}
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
    ds = [t[b] - t[a] for a, b in runs(s == DOUBLE) if a > start and b < t.size]
    m["double_support_mean"] = float(np.mean(ds)) if ds else None
    m["double_support_phases"] = len(ds)
    return m


def _fall_metrics(L) -> dict:
    """Return fell, fall_time, max_tilt_deg, min_com_height, nominal_com_height of a log."""
    tilt, height, clearance, nominal, feet = fall_signals(L)
    fallen = fall_mask(tilt, height, clearance, nominal, feet)
    fell = bool(np.any(fallen))
    return {
        "fell": fell,
        "fall_time": float(L["t"][np.argmax(fallen)]) if fell else None,
        "max_tilt_deg": float(tilt.max()),
        "min_com_height": float(height.min()),
        "nominal_com_height": nominal,
    }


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
      cop_margin_min [m] (logs with cop_right, cop_left): min over single-contact samples of
        the sole's centre of pressure's distance to its edges (`cop_margins`; exact on a
        tilted sole, where the ZMP on a level plane is not the centre of pressure);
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

    m.update(_gait_metrics(t, s))

    if "cop_right" in L and "cop_left" in L:  # the one sole's centre of pressure
        cops = cop_margins(L, size)
        m["cop_margin_min"] = float(np.nanmin(cops)) if np.any(np.isfinite(cops)) else None
    margins = zmp_margins(L, size)
    has = ~np.isnan(margins)
    m["zmp_margin_min"] = float(margins[has].min()) if np.any(has) else None
    m["zmp_outside_fraction"] = float(np.mean(margins[has] < 0.0)) if np.any(has) else None

    e = (com - ref)[win, :2]
    m["com_rms_error"] = float(np.sqrt(np.mean(np.sum(e**2, axis=1))))
    m["com_rms_error_x"] = float(np.sqrt(np.mean(e[:, 0] ** 2)))
    m["com_rms_error_y"] = float(np.sqrt(np.mean(e[:, 1] ** 2)))
    m["lateral_drift"] = float(np.mean(com[win, 1]) - com[0, 1])

    if "heading_ref" in L:  # a steered walk (control.steering)
        m.update(heading_metrics(L, i0))
    m.update(_fall_metrics(L))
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
    return {k: plain(v) for k, v in m.items()}


def heading_metrics(log, i0: int = 0) -> dict:
    """Return the metrics of a steered walk (log with heading_ref (T,) [rad]) over the samples
    from i0 on, in the heading frame H of the command:
      mean_speed, lateral_speed [m/s]: the COM's displacement along H's x and y over the
        window (each sample's step turned by the commanded heading) / its length;
      lateral_drift [m]: mean COM offset from com_ref along H's y over the window (+ left);
      heading_change_deg, heading_ref_change_deg: the body's yaw (the base's, averaged over
        the last step period) and the command's, from the first sample;
      heading_error_deg: their difference at the end (body - command); heading_error_rms_deg
        over the window (of the unaveraged yaw: it holds the steps' yaw sway).
    """
    L = check_log(log)
    t, com, ref, psi = L["t"], L["com"][:, :2], L["com_ref"][:, :2], L["heading_ref"]
    A = L["x"][:, 3:12]
    yaw = np.unwrap(np.arctan2(A[:, 3], A[:, 0]))  # A_B row-major: [1, 0] and [0, 0]
    d = np.diff(com[i0:], axis=0)
    mid = 0.5 * (psi[i0:-1] + psi[i0 + 1 :])
    c, s = np.cos(mid), np.sin(mid)
    span = float(t[-1] - t[i0])
    m: dict = {}
    if span > 0.0:
        m["mean_speed"] = float(np.sum(c * d[:, 0] + s * d[:, 1]) / span)
        m["lateral_speed"] = float(np.sum(-s * d[:, 0] + c * d[:, 1]) / span)
    e = (com - ref)[i0:]
    m["lateral_drift"] = float(np.mean(-np.sin(psi[i0:]) * e[:, 0] + np.cos(psi[i0:]) * e[:, 1]))
    idx, _ = touchdowns(L["support"])
    period = float(np.median(np.diff(t[idx]))) if idx.size > 1 else 0.5
    last = t >= t[-1] - period
    m["heading_change_deg"] = math.degrees(float(np.mean(yaw[last]) - yaw[0]))
    m["heading_ref_change_deg"] = math.degrees(float(np.mean(psi[last]) - psi[0]))
    m["heading_error_deg"] = m["heading_change_deg"] - m["heading_ref_change_deg"]
    m["heading_error_rms_deg"] = math.degrees(float(np.sqrt(np.mean((yaw - psi)[i0:] ** 2))))
    return m


def plain(v):
    """Return v as plain JSON-ready Python (numpy scalars -> float/int, NaN/inf -> None)."""
    if isinstance(v, dict):
        return {str(k): plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return plain(v.tolist())
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def zmp(p_WS, W, height=0.0, min_force: float = 1.0) -> np.ndarray:
    """Return the ZMP [m] (..., 3) on the plane z = height in W of foot wrenches (Fig. 8).

    p_WS (..., nf, 3) [m]: the sole centers; W (..., nf, 6): [f [N], n about the sole center
    [N m]] per foot in W; height [m]: a number or one per leading index. The ZMP is the
    point p of the plane about which the total moment of the contact wrenches has no
    horizontal component; NaN where the total normal force is below min_force [N].
    """
    p = np.asarray(p_WS, dtype=float)
    W = np.asarray(W, dtype=float)
    f = W[..., :3].sum(axis=-2)
    n_O = (np.cross(p, W[..., :3]) + W[..., 3:]).sum(axis=-2)  # total moment about Wo
    h = np.broadcast_to(np.asarray(height, dtype=float), f.shape[:-1])
    loaded = f[..., 2] >= min_force
    fz = np.where(loaded, f[..., 2], 1.0)
    # n_p = n_O - p x f with p = (p_x, p_y, h): its x and y components vanish at the ZMP.
    out = np.stack(
        [(-n_O[..., 1] + h * f[..., 0]) / fz, (n_O[..., 0] + h * f[..., 1]) / fz,
         h], axis=-1,
    )  # fmt: skip
    return np.where(loaded[..., None], out, np.nan)


SUPPORT_LOAD = 0.02  # a foot carrying more than this fraction of the weight is supporting


SLIP_LOAD = 0.05  # a sole's slip is measured while it carries more than this share of weight


def foot_slip(log, total_mass: float, g: float = GRAVITY, load: float = SLIP_LOAD) -> dict:
    """Return the horizontal slip of supporting soles [m]: max and mean over support phases.

    A phase: consecutive samples in which the support has that foot and it carries more than
    ``load`` of the weight; its slip: the largest horizontal displacement of the sole center
    from where it was at the phase's start.
    """
    L = {k: np.asarray(log[k]) for k in ("support", "foot_right", "foot_left")}
    L.update(
        wrench_right=np.asarray(log["wrench_right"]), wrench_left=np.asarray(log["wrench_left"])
    )
    weight = float(total_mass) * g
    support = L["support"]
    slips = []
    sides = ((RIGHT, "foot_right", "wrench_right"), (LEFT, "foot_left", "wrench_left"))
    for code, p_key, w_key in sides:
        p = L[p_key][:, :2]
        loaded = L[w_key][:, 2] > load * weight
        for a, b in runs(((support == DOUBLE) | (support == code)) & loaded):
            slips.append(float(np.linalg.norm(p[a:b] - p[a], axis=1).max()))
    return {
        "foot_slip_max": max(slips) if slips else None,
        "foot_slip_mean": float(np.mean(slips)) if slips else None,
        "support_phases": len(slips),
    }


def lowest_contact_point(log, robot) -> float:
    """Return the lowest height [m] any contact point (box vertex) of robot reached in the log."""
    X = np.asarray(log["x"])
    return float(min(robot.contact_points_W(robot.kinematics(x))[:, 2].min() for x in X))
