"""Run functions for testing the sweep engine, importable by Dask worker processes (which
unpickle them by reference): ``square``, ``fail_if``, ``die_if``, ``slow``, ``shift`` and
``random_walk``, each taking a parameter dict and returning an outcome and metrics. Imports
numpy and the standard library."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np

__all__ = ["die_if", "fail_if", "random_walk", "shift", "slow", "square"]


def _mark(params: dict) -> None:
    """Leave a file ``<marks>/<id>.<pid>`` when params has "marks" (a folder), to count calls."""
    marks = params.get("marks")
    if marks:
        name = f"{params.get('x', 'run')}.{os.getpid()}.{time.monotonic_ns()}"
        (Path(marks) / name).touch()


def square(params: dict) -> dict:
    """Return ``{"y": x**2}`` after sleeping ``params["sleep"]`` [s] (default 0)."""
    _mark(params)
    time.sleep(float(params.get("sleep", 0.0)))
    x = params["x"]
    return {"outcome": "completed", "y": x * x}


def fail_if(params: dict) -> dict:
    """Return ``{"y": x**2}``, outcome "fell" when x < 0; raise RuntimeError when x == fail."""
    _mark(params)
    x = params["x"]
    if x == params.get("fail"):
        raise RuntimeError(f"x = {x} is the failing value\n(second line)")
    return {"outcome": "fell" if x < 0 else "completed", "y": x * x}


def die_if(params: dict) -> dict:
    """Return ``{"y": x**2}`` after sleeping ``params["sleep"]`` [s]; kill the process running
    it (SIGKILL) instead when x == die."""
    _mark(params)
    time.sleep(float(params.get("sleep", 0.0)))
    if params["x"] == params.get("die"):
        os.kill(os.getpid(), signal.SIGKILL)
    return {"y": params["x"] ** 2}


def slow(params: dict) -> dict:
    """Return ``{"pid": os.getpid(), "x": ...}`` after sleeping ``params["sleep"]`` [s]."""
    _mark(params)
    time.sleep(float(params.get("sleep", 0.5)))
    return {"pid": os.getpid(), "x2": params.get("x", 0)}


def shift(params: dict) -> dict:
    """Return metrics named like the parameter ``x`` (x + 1), nested and numpy-valued, or a
    non-dict (the number 3) when ``params["bad"]`` is true."""
    if params.get("bad"):
        return 3  # type: ignore[return-value] - a malformed result, on purpose
    x = params["pose"]["x"]
    return {"x": x + 1, "pose": {"x": np.float64(x) / 2}, "n": np.int64(x), "v": np.arange(2)}


def random_walk(params: dict) -> dict:
    """Return the end, max and RMS of a seeded 10 000-step Gaussian random walk (numpy)."""
    rng = np.random.default_rng(params["seed"])
    path = np.cumsum(rng.standard_normal(10_000) * float(params.get("scale", 1.0)))
    return {
        "end": float(path[-1]),
        "max": float(path.max()),
        "rms": float(np.sqrt(np.mean(path**2))),
    }
