"""One walk as a sweep task: a dict of parameters in, a row of outcome and metrics out.

`walk_task(params)` is the run function of the sweeps (`biped_drake.sweep.run_sweep`, one
Dask task per call; it must be importable by the workers, hence here and not in a script).
params is a flat, JSON-ready dict of config fields by dotted name (``"duration"``,
``"gait.velocity"``, ``"plant"``, ``"terrain"``, ...) plus ``"push"``: a push spec
'T,FX,FY,FZ,DURATION[,BODY]' (or a list of them). The row holds the outcome, its end time and
reason (a fall or a failure is a row, never an exception: DESIGN "How a run ends") and the
metrics a sweep table needs. Runs are deterministic: the same params give the same row.

Imports: biped_drake (config, sim.disturbances, walking.run).
"""

from __future__ import annotations

import copy
import dataclasses

from biped_drake.config import ConfigError, PushConfig, WalkConfig
from biped_drake.sim.disturbances import parse_push

__all__ = ["ROW_METRICS", "config_from_params", "walk_task"]

ROW_METRICS = (  # the metrics a sweep row keeps (report.compute_metrics keys)
    "mean_speed",
    "distance",
    "steps",
    "com_rms_error",
    "zmp_margin_min",
    "zmp_outside_fraction",
    "lateral_drift",
    "max_tilt_deg",
    "min_com_height",
    "real_time_factor",
)


def config_from_params(params: dict, base: WalkConfig | None = None) -> WalkConfig:
    """Return the validated WalkConfig of base (default: the paper's) with params applied.

    Raises ConfigError naming an unknown or invalid field.
    """
    config = copy.deepcopy(base) if base is not None else WalkConfig()
    config.verify_every = 0  # sweeps skip the MultibodyPlant verifier unless asked
    for key, value in params.items():
        if key == "push":
            for text in [value] if isinstance(value, str) else list(value):
                p = parse_push(text)
                config.pushes.append(PushConfig(p.time, list(p.force), p.duration, p.body))
            continue
        *path, name = key.split(".")
        obj = config
        for part in path:
            obj = getattr(obj, part, None)
            if obj is None or not dataclasses.is_dataclass(obj):
                raise ConfigError(key, "unknown config section")
        if name not in {f.name for f in dataclasses.fields(obj)}:
            raise ConfigError(key, "unknown config field")
        current = getattr(obj, name)
        if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        setattr(obj, name, value)
    config.validate()
    return config


def walk_task(params: dict) -> dict:
    """Return the sweep row of one walk: outcome, end_time, reason and ROW_METRICS."""
    from biped_drake.walking.run import run_walk

    result = run_walk(config_from_params(params))
    row = {"outcome": result.outcome, "reason": result.reason, "end_time": result.end_time}
    row.update({k: result.metrics.get(k) for k in ROW_METRICS})
    return row
