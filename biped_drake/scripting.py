"""Helpers shared by the command-line scripts: one-line errors with exit status 2.

Every script in diagrams/ and benchmarks/ reports a bad command line as
``prog: error: <reason>`` on stderr and exits with status 2, never with a traceback.
"""

from __future__ import annotations

import argparse
import math


class ScriptParser(argparse.ArgumentParser):
    """ArgumentParser that reports a bad command line in one line and exits with status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def number(kind=float, lo: float | None = None, lo_open: bool = False):
    """Return an argparse type: text -> kind (float or int), finite, >= lo (> lo if lo_open)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if lo is not None and (value <= lo if lo_open else value < lo):
            bound = ">" if lo_open else ">="
            raise argparse.ArgumentTypeError(f"must be {bound} {lo:g}, got {text!r}")
        return value

    return parse


positive = number(float, 0.0, lo_open=True)  # a float > 0
nonnegative = number(float, 0.0)  # a float >= 0
positive_int = number(int, 1)  # an int >= 1
