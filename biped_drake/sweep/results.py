"""The files a sweep writes in its output folder: ``results.csv`` (``ResultsTable``: one row per
finished run, columns id, parameters, outcome, reason, metrics..., wall_time, worker; read back
on open so a rerun can skip finished runs; each row appended and flushed as it arrives, the file
rewritten only when a row brings a new column) and ``sweep.json`` (``write_sweep_json``, written
atomically; ``package_versions`` for its versions). Imports ``values`` and the standard
library."""

from __future__ import annotations

import csv
import json
import os
import platform
from collections.abc import Iterable, Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

from biped_drake.sweep.values import format_cell, parse_cell

__all__ = ["ResultsTable", "SweepSetupError", "package_versions", "write_sweep_json"]


class SweepSetupError(ValueError):
    """A sweep cannot start with its results folder (the message names the file and why)."""


VERSIONED = ("dask", "distributed", "numpy", "biped_drake", "drake")


def package_versions() -> dict[str, str]:
    """Return the versions of python and of the installed packages among dask, distributed,
    numpy, biped_drake and drake (missing ones left out)."""
    versions = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return versions


def write_sweep_json(path: Path, data: Mapping[str, Any]) -> Path:
    """Return ``path`` after writing ``data`` there as indented JSON (temp file, then rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)
    return path


def _merge(order: list[str], names: Iterable[str]) -> bool:
    """Append to ``order`` the names it lacks; return whether any was added."""
    added = False
    for name in names:
        if name not in order:
            order.append(name)
            added = True
    return added


class ResultsTable:
    """``results.csv`` of a sweep: the rows already there, and new rows appended as they finish.

    Columns: ``id``, the parameter columns, ``outcome``, ``reason``, the metric columns,
    ``wall_time`` [s], ``worker``. Cells are written by ``values.format_cell``.
    """

    def __init__(self, path: Path, param_columns: Iterable[str]):
        self.path = Path(path)
        self.params: list[str] = []
        self.metrics: list[str] = []
        self._raw: dict[str, dict[str, str]] = {}  # id -> column -> cell text, file order
        if self.path.exists():
            self._read()
        added = _merge(self.params, param_columns)
        if not self.path.exists() or added:
            self._rewrite()

    @property
    def columns(self) -> list[str]:
        """Return the column names in file order."""
        return ["id", *self.params, "outcome", "reason", *self.metrics, "wall_time", "worker"]

    def ids(self) -> set[str]:
        """Return the ids of the rows in the file."""
        return set(self._raw)

    def mismatch(self, run_id: str, params: Mapping[str, Any]) -> str | None:
        """Return 'name: stored != new' for the first of the flat params whose cell in the
        stored row of run_id differs from the value's (None when they all agree)."""
        stored = self._raw[run_id]
        for name, value in params.items():
            new = format_cell(value)
            if stored.get(name, "") != new:
                return f"{name}: {stored.get(name, '') or '(none)'} != {new or '(none)'}"
        return None

    def row(self, run_id: str) -> dict[str, Any]:
        """Return the row of ``run_id`` with its cells parsed back to values (empty -> None)."""
        return {name: parse_cell(text) for name, text in self._raw[run_id].items()}

    def add(self, row: Mapping[str, Any], metric_columns: Iterable[str]) -> None:
        """Write ``row`` (a dict over the columns) to the file and flush it."""
        run_id = str(row["id"])
        cells = {name: format_cell(value) for name, value in row.items()}
        self._raw[run_id] = cells
        new_metrics = _merge(self.metrics, metric_columns)
        new_params = _merge(self.params, self._extra(cells))
        if new_metrics or new_params:
            self._rewrite()
            return
        with self.path.open("a", newline="") as stream:
            csv.writer(stream, lineterminator="\n").writerow(
                [cells.get(c, "") for c in self.columns]
            )
            stream.flush()

    def _extra(self, cells: Mapping[str, str]) -> list[str]:
        """Return the names of ``cells`` that are not columns yet (taken as parameters)."""
        known = set(self.columns)
        return [name for name in cells if name not in known]

    def _read(self) -> None:
        """Load the header and rows of an existing file; raise ValueError if it is not one."""
        with self.path.open(newline="") as stream:
            reader = csv.reader(stream)
            header = next(reader, None)
            if header is None:
                return
            fixed = ("id", "outcome", "reason", "wall_time", "worker")
            if any(name not in header for name in fixed) or header[0] != "id":
                raise SweepSetupError(
                    f"{self.path} is not a sweep results file (header {header[:6]}...); "
                    "give another --out folder"
                )
            i_out, i_wall = header.index("outcome"), header.index("wall_time")
            self.params = header[1:i_out]
            self.metrics = header[i_out + 2 : i_wall]
            for values in reader:
                if len(values) != len(header) or not values[i_out]:
                    continue  # a line cut short by a hard kill: that run is not done
                cells = dict(zip(header, values, strict=True))
                self._raw[cells["id"]] = cells

    def _rewrite(self) -> None:
        """Write the whole file (header and every row) to a temp file, then rename it."""
        tmp = self.path.with_name(self.path.name + ".tmp")
        with tmp.open("w", newline="") as stream:
            writer = csv.writer(stream, lineterminator="\n")
            columns = self.columns
            writer.writerow(columns)
            for cells in self._raw.values():
                writer.writerow([cells.get(c, "") for c in columns])
        os.replace(tmp, self.path)
