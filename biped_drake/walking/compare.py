"""The default walk on both plants, side by side (benchmarks/walk.py, diagrams/compare_plants.py).

`walk_metrics(plant, duration, robot)` walks the default configuration on one plant and adds
two contact metrics to `report.compute_metrics`: the foot slip and the lowest contact point
(`report.metrics`); `metrics_table(results)` prints the plants' metrics side by side.

Imports: biped_drake (config, model, report, walking.run).
"""

from __future__ import annotations

from biped_drake.config import WalkConfig
from biped_drake.model.robot import RobotModel
from biped_drake.report.metrics import foot_slip, lowest_contact_point
from biped_drake.walking.run import run_walk

__all__ = ["PLANTS", "metrics_table", "walk_metrics"]

PLANTS = ("impulse", "drake")


def walk_metrics(plant: str, duration: float, robot: RobotModel) -> tuple[dict, dict]:
    """Walk the default configuration on plant for duration [s]; return (log, metrics with
    foot slip and the lowest contact point)."""
    config = WalkConfig(plant=plant, duration=duration)
    result = run_walk(config, robot=robot)
    log, metrics = result.log, dict(result.metrics)
    metrics.update(foot_slip(log, robot.total_mass))
    metrics["lowest_contact_point"] = lowest_contact_point(log, robot)
    return log, metrics


ROWS = (  # (label, key, scale, format)
    ("wall time [s]", "wall_time", 1.0, ".2f"),
    ("real-time factor [-]", "real_time_factor", 1.0, ".3f"),
    ("simulated [s]", "duration", 1.0, ".3f"),
    ("fell", "fell", None, ""),
    ("steps", "steps", None, ""),
    ("mean speed [m/s]", "mean_speed", 1.0, ".4f"),
    ("COM RMS error [mm]", "com_rms_error", 1e3, ".2f"),
    ("ZMP margin min [mm]", "zmp_margin_min", 1e3, ".2f"),
    ("ZMP outside fraction [-]", "zmp_outside_fraction", 1.0, ".4f"),
    ("foot slip max [mm]", "foot_slip_max", 1e3, ".3f"),
    ("foot slip mean [mm]", "foot_slip_mean", 1e3, ".3f"),
    ("lowest sole corner [mm]", "lowest_contact_point", 1e3, ".3f"),
    ("max tilt [deg]", "max_tilt_deg", 1.0, ".2f"),
)


def _cell(value, scale, spec) -> str:
    if value is None:
        return "-"
    if scale is None or isinstance(value, bool):
        return str(value)
    return format(value * scale, spec)


def metrics_table(results: dict) -> str:
    """Return the metrics of each plant side by side (and drake - impulse when both ran)."""
    names = list(results)
    both = names == list(PLANTS)
    head = f"{'metric':<28}" + "".join(f"{n:>14}" for n in names)
    head += f"{'drake-impulse':>16}" if both else ""
    lines = [head, "-" * len(head)]
    for label, key, scale, spec in ROWS:
        vals = [results[n].get(key) for n in names]
        line = f"{label:<28}" + "".join(f"{_cell(v, scale, spec):>14}" for v in vals)
        if both and scale is not None and None not in vals and not isinstance(vals[0], bool):
            line += f"{_cell(vals[1] - vals[0], scale, spec):>16}"
        lines.append(line)
    return "\n".join(lines)
