"""The results folder of a walking run and its summary table (DESIGN "How a run ends").

`write_results` writes log.npz and summary.json (outcome, end time, reason, config,
metrics) and config.yaml; `summary_table` is the console table beside the command and the
paper's values; `RESULT_FILES`, `holds_results`, `clear_results`: the folder's own files
(``--overwrite`` clears exactly those).

Imports: numpy, json, biped_drake.report.metrics, biped_drake.config (for config.yaml).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from biped_drake.report.metrics import FALL_HEIGHT_RATIO, FALL_TILT_DEG, check_log, plain

__all__ = [
    "FIGURES",
    "OUTCOMES",
    "PAPER",
    "RESULT_FILES",
    "clear_results",
    "holds_results",
    "summary_table",
    "write_results",
]

OUTCOMES = ("completed", "fell", "stopped", "interrupted")
PAPER = {"mean_speed": 0.25, "step_period_mean": 0.5, "double_support_mean": 0.05}  # Sim. res.
FIGURES = ("zmp.png", "com.png", "forces.png")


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
        ("min CoP margin, one sole [m]", _fmt(m.get("cop_margin_min"), ".4f"), "> 0", "-"),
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
    if "heading_change_deg" in m:  # a steered walk: the heading and the sideways speed
        rows[4:4] = [
            (
                "lateral speed [m/s]",
                _fmt(m.get("lateral_speed"), "+.3f"),
                _fmt(g.lateral_velocity, "+.3f") if g and not config.commands else "-",
                "-",
            ),
            (
                "heading change [deg]",
                _fmt(m.get("heading_change_deg"), "+.1f"),
                _fmt(m.get("heading_ref_change_deg"), "+.1f"),
                "-",
            ),
        ]
    if config is not None and hasattr(config, "terrain"):
        world = str(config.terrain)
        if world != "flat":
            blind = getattr(config, "blind", True)
            world += " (controller blind: assumes z = 0)" if blind else " (known)"
        rows.insert(1, ("terrain", world, "-", "flat"))
        pushes = getattr(config, "pushes", [])
        if pushes:
            J = sum(float(np.linalg.norm(p.force)) * p.duration for p in pushes)
            rows.insert(2, ("pushes", f"{len(pushes)} ({J:.3g} N s in all)", "-", "-"))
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
        return plain(dataclasses.asdict(config))
    if hasattr(config, "keys"):
        return plain(dict(config))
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
        "end_time": plain(outcome.get("end_time")),
        "reason": outcome.get("reason"),
        "config": _config_dict(config),
        "metrics": plain(metrics),
    }
    paths["summary.json"].write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    if type(config).__name__ == "WalkConfig":  # echo, re-runnable with --config
        from biped_drake.config import dump_config  # pydrake import only when needed

        paths["config.yaml"] = out / "config.yaml"
        paths["config.yaml"].write_text(dump_config(config))
    return paths
