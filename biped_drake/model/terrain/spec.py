"""Terrain specs: the ``--terrain SPEC`` grammar and its parser.

  flat                                  `Flat`
  slope:DEG[,START_X]                   `Ramp`: a plane rising at DEG along +x (< 0: down)
  side-slope:DEG[,START_X]              `SideSlope`: z = tan(DEG) y (DEG > 0: left higher)
  step:HEIGHT[,START_X]                 `Step`: one riser (HEIGHT < 0: down)
  stairs:RISE,RUN[,COUNT[,START_X]]     `Steps`: COUNT (default 5) risers RUN apart
  hole:DEPTH,LENGTH[,START_X]           `Trench`: DEPTH deep from START_X to START_X + LENGTH
  tiles:AMPLITUDE,SIZE,SEED[,START_X]   `Tiles`: square tiles, heights uniform in +-AMPLITUDE

Units m and deg, x forward, y left, z up; the robot starts near x = 0 walking +x and every
feature starts at START_X (default 0.8 m) with flat ground z = 0 before it.

Imports: biped_drake.model.terrain (base, profile, patches).
"""

from __future__ import annotations

import math

from biped_drake.model.terrain.base import (
    MIN_TILE,
    START_X,
    Flat,
    Terrain,
)
from biped_drake.model.terrain.patches import SideSlope, Tiles
from biped_drake.model.terrain.profile import Ramp, Step, Steps, Trench

TERRAIN_SPEC_HELP = (
    "the ground (m, deg; x forward, y left; flat z = 0 before START_X, default 0.8 m): "
    "flat | slope:DEG[,START_X] (then a plane rising at DEG along +x, < 0 down) | "
    "side-slope:DEG[,START_X] (then z = tan(DEG) y, DEG > 0 left side higher, joined by a "
    "vertical riser at START_X) | step:HEIGHT[,START_X] (one riser, < 0 down) | "
    "stairs:RISE,RUN[,COUNT[,START_X]] (COUNT risers RUN apart, default 5) | "
    "hole:DEPTH,LENGTH[,START_X] (a trench across the path) | "
    "tiles:AMPLITUDE,SIZE,SEED[,START_X] (square tiles of side SIZE >= 0.05, heights uniform "
    "in +-AMPLITUDE from numpy's default_rng(SEED), over 6 m from START_X and |y| < 0.6 m)"
)


def _spec_error(spec: str, message: str) -> ValueError:
    return ValueError(f"terrain spec {spec!r}: {message}")


def _field(spec: str, name: str, text: str, kind: str = "number") -> float | int:
    """Return a spec field as a finite float (kind "number") or an int (kind "integer")."""
    try:
        value = int(text) if kind == "integer" else float(text)
    except ValueError:
        raise _spec_error(spec, f"{name} must be {'an' if kind == 'integer' else 'a'} {kind}, "
                          f"got {text!r}") from None  # fmt: skip
    if not math.isfinite(value):
        raise _spec_error(spec, f"{name} must be finite, got {text!r}")
    return value


# kind: (required fields, optional fields with their defaults, integer fields)
_GRAMMAR = {
    "flat": ((), (), ()),
    "slope": (("DEG",), (("START_X", START_X),), ()),
    "side-slope": (("DEG",), (("START_X", START_X),), ()),
    "step": (("HEIGHT",), (("START_X", START_X),), ()),
    "stairs": (("RISE", "RUN"), (("COUNT", 5), ("START_X", START_X)), ("COUNT",)),
    "hole": (("DEPTH", "LENGTH"), (("START_X", START_X),), ()),
    "tiles": (("AMPLITUDE", "SIZE", "SEED"), (("START_X", START_X),), ("SEED",)),
}
_CHECKS = {  # name: (condition, what it must be)
    "DEG": (lambda v: abs(v) < 45.0, "in (-45, 45) [deg]"),
    "RUN": (lambda v: v > 0.0, "> 0 [m]"),
    "COUNT": (lambda v: v >= 1, ">= 1"),
    "DEPTH": (lambda v: v > 0.0, "> 0 [m]"),
    "LENGTH": (lambda v: v > 0.0, "> 0 [m]"),
    "AMPLITUDE": (lambda v: v >= 0.0, ">= 0 [m]"),
    "SIZE": (lambda v: v >= MIN_TILE, f">= {MIN_TILE} [m]"),
    "SEED": (lambda v: v >= 0, ">= 0"),
}


def terrain_from_spec(spec: str) -> Terrain:
    """Return the Terrain (W) a spec string describes (grammar: module docstring, units m, deg).

    Raises ValueError with a one-line message naming the problem: an unknown kind, a wrong
    number of fields, a field that is not a (finite) number or an integer where one is
    needed, or a value out of range.
    """
    if not isinstance(spec, str):
        raise TypeError(f"terrain spec must be a string, got {type(spec).__name__}")
    text = spec.strip()
    kind, colon, rest = text.partition(":")
    kind = kind.strip().lower()
    if kind not in _GRAMMAR:
        raise _spec_error(spec, f"unknown kind {kind!r} (one of {', '.join(_GRAMMAR)})")
    required, optional, integers = _GRAMMAR[kind]
    fields = [f.strip() for f in rest.split(",")] if colon else []
    names = [*required, *(name for name, _ in optional)]
    if not required and not optional and fields:
        raise _spec_error(spec, f"{kind} takes no fields, got {len(fields)}")
    if not len(required) <= len(fields) <= len(names):
        usage = kind + ":" + ",".join(required) + "".join(f"[,{n}" for n, _ in optional)
        usage += "]" * len(optional)
        raise _spec_error(spec, f"expected {usage} ({len(required)} to {len(names)} fields), "
                          f"got {len(fields)}")  # fmt: skip
    values = dict(optional)
    for name, field in zip(names, fields, strict=False):
        values[name] = _field(spec, name, field, "integer" if name in integers else "number")
    for name, value in values.items():
        if name in _CHECKS and not _CHECKS[name][0](value):
            raise _spec_error(spec, f"{name} must be {_CHECKS[name][1]}, got {value:g}")
    v, x0 = values, values.get("START_X")
    if kind == "flat":
        return Flat()
    if kind == "slope":
        return Ramp(math.radians(v["DEG"]), x0)
    if kind == "side-slope":
        return SideSlope(math.radians(v["DEG"]), x0)
    if kind == "step":
        return Step(v["HEIGHT"], x0)
    if kind == "stairs":
        return Steps(v["RISE"], v["RUN"], start=x0, count=v["COUNT"])
    if kind == "hole":
        return Trench(v["DEPTH"], v["LENGTH"], x0)
    return Tiles(v["AMPLITUDE"], v["SIZE"], v["SEED"], x0)
