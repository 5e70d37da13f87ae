"""The console progress of a sweep, on stderr: ``Progress`` prints
``[sweep] 12/50 done (fell 3, stopped 1), 2 workers, 35 s`` - one line per finished run when
the stream is not a terminal, one line rewritten in place (at most once a second while waiting)
when it is. Imports only the standard library."""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from typing import TextIO

__all__ = ["Progress", "progress_line"]


def progress_line(
    done: int, total: int, counts: Mapping[str, int], workers: int, elapsed: float
) -> str:
    """Return ``[sweep] done/total done (outcome n, ...), W workers, T s`` (outcomes other than
    completed, in name order)."""
    others = ", ".join(f"{k} {n}" for k, n in sorted(counts.items()) if k != "completed" and n)
    tail = f" ({others})" if others else ""
    plural = "" if workers == 1 else "s"
    return f"[sweep] {done}/{total} done{tail}, {workers} worker{plural}, {elapsed:.0f} s"


class Progress:
    """Prints the progress of a sweep of ``total`` runs (``enabled=False``: prints nothing)."""

    def __init__(self, total: int, enabled: bool = True, stream: TextIO | None = None):
        self.total = total
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self._last = 0.0

    def note(self, text: str) -> None:
        """Print one message line (ends any in-place line first)."""
        if self.enabled:
            prefix = "\n" if self.tty and self._last else ""
            self.stream.write(f"{prefix}[sweep] {text}\n")
            self.stream.flush()
            self._last = 0.0

    def update(
        self,
        done: int,
        counts: Mapping[str, int],
        workers: int,
        finished: str | None = None,
    ) -> None:
        """Print the progress line; ``finished`` (e.g. ``"<id> fell"``) names the run just done.
        Without ``finished`` it prints only on a terminal, at most once a second."""
        if not self.enabled:
            return
        now = time.monotonic()
        if finished is None and (not self.tty or now - self._last < 1.0):
            return
        line = progress_line(done, self.total, counts, workers, now - self.start)
        if self.tty:
            self.stream.write(f"\r{line}\x1b[K")
        else:
            self.stream.write(f"{line}: {finished}\n")
        self.stream.flush()
        self._last = now

    def close(self) -> None:
        """End the in-place line on a terminal."""
        if self.enabled and self.tty and self._last:
            self.stream.write("\n")
            self.stream.flush()
            self._last = 0.0
