"""Field checks of the configuration: ``ConfigError`` and the validators the config dataclasses
(`biped_drake.config`) call; each raises ConfigError naming the dotted field.

Imports: math.
"""

import math

__all__ = ["ConfigError", "as_float_list", "choice", "in_range", "number", "vector"]


class ConfigError(ValueError):
    """A configuration value is invalid; ``field`` is its dotted name (e.g. ``gait.velocity``)."""

    def __init__(self, field_name: str, reason: str):
        super().__init__(f"{field_name}: {reason}")
        self.field = field_name
        self.reason = reason


# --- field checks (each raises ConfigError naming the field) --------------------------------


def number(name: str, value) -> float:
    """Return value as a finite float, or raise ConfigError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, f"must be a number, got {value!r} ({type(value).__name__})")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(name, f"must be finite, got {value!r}")
    return value


def in_range(name: str, value, lo=None, hi=None, *, lo_open=False, hi_open=False, unit=""):
    """Check lo <= value <= hi (open ends when asked); return the float value."""
    x = number(name, value)
    lo_ok = lo is None or (x > lo if lo_open else x >= lo)
    hi_ok = hi is None or (x < hi if hi_open else x <= hi)
    if not (lo_ok and hi_ok):
        u = f" {unit}" if unit else ""
        if hi is None:
            want = f"{'>' if lo_open else '>='} {lo:g}{u}"
        elif lo is None:
            want = f"{'<' if hi_open else '<='} {hi:g}{u}"
        else:
            left = "(" if lo_open else "["
            right = ")" if hi_open else "]"
            want = f"in {left}{lo:g}, {hi:g}{right}{u}"
        raise ConfigError(name, f"must be {want}, got {x:g}")
    return x


def vector(name: str, value, size: int, *, lo=None, lo_open=False, unit="") -> list[float]:
    """Check a list of `size` finite numbers, each >= lo (> lo when lo_open); return floats."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ConfigError(name, f"must be a list of {size} numbers, got {value!r}")
    if len(value) != size:
        raise ConfigError(name, f"must have {size} entries, got {len(value)}")
    out = []
    for i, v in enumerate(value):
        out.append(in_range(f"{name}[{i}]", v, lo, None, lo_open=lo_open, unit=unit))
    return out


def choice(name: str, value, choices) -> str:
    """Check value is one of the strings in choices."""
    if not isinstance(value, str) or value not in choices:
        want = ", ".join(repr(c) for c in choices)
        raise ConfigError(name, f"must be one of {want}, got {value!r}")
    return value


def as_float_list(value):
    """Return tuples/arrays as lists of float (for YAML dumping); leave other values alone."""
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        try:
            return [float(v) for v in value]
        except (TypeError, ValueError):
            return value  # validate() reports it
    return value
