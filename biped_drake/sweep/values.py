"""Cell values of a sweep table: flattening nested parameter and metric dicts into dotted
columns, turning numpy scalars into plain Python values, and writing a value into a CSV cell
and reading it back. Imports only the standard library (numpy values are recognised by their
``item``/``tolist`` methods, not imported)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["flatten", "format_cell", "parse_cell", "to_plain"]


def to_plain(value: Any) -> Any:
    """Return ``value`` as plain JSON-able Python (numpy scalars and arrays converted)."""
    if value is None or type(value) in (bool, int, float, str):
        return value
    for base in (bool, int, float, str):  # subclasses such as numpy.float64 (repr differs)
        if isinstance(value, base):
            return base(value)
    if isinstance(value, Mapping):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # numpy scalar or array
        return to_plain(value.tolist())
    raise TypeError(
        f"value {value!r} of type {type(value).__name__} is not a number, string, "
        "bool, None, list or dict"
    )


def flatten(mapping: Mapping, prefix: str = "") -> dict[str, Any]:
    """Return a flat dict of ``mapping``, nested dicts joined by dots (``{"a": {"b": 1}}`` ->
    ``{"a.b": 1}``), values made plain by ``to_plain``."""
    flat: dict[str, Any] = {}
    for key, value in mapping.items():
        if not isinstance(key, str):
            raise TypeError(f"key {key!r} is not a string")
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            flat.update(flatten(value, prefix=f"{name}."))
        else:
            flat[name] = to_plain(value)
    return flat


def format_cell(value: Any) -> str:
    """Return the CSV text of a plain value: '' for None, true/false, repr for numbers (exact
    round trip), JSON for lists and dicts, the string itself otherwise."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value, sort_keys=True)
    return str(value)


def parse_cell(text: str) -> Any:
    """Return the value of a CSV cell written by ``format_cell`` (a string that looks like a
    number comes back as a number)."""
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        number = float(text)
    except ValueError:
        pass
    else:
        if math.isfinite(number) or text.strip().lower() in ("nan", "inf", "-inf"):
            return number
    if text[:1] in "[{":
        try:
            return json.loads(text)
        except ValueError:
            pass
    return text
