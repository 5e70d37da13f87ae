"""Numba compilation of the simulator's inner loops (one decorator for the whole package).

The hot paths (Newton-Euler recursion, contact shortcuts, controller kernels) are small
loops over links and points: in numpy their cost is the number of calls (~1 us each), not
the flops, so they are written as plain loops over numpy arrays and compiled by numba.

- ``cache=True``: the machine code is stored next to the module (``__pycache__``) and
  reused by later processes, so only the first run after an install pays the compile time.
- ``fastmath=False``: IEEE arithmetic, results equal the loop's own float semantics (the
  tests compare with MultibodyPlant to ~1e-14 relative).
- ``error_model="numpy"``: division by zero gives inf/nan as numpy does (no Python
  exception checks in the loops); callers validate their inputs.

Set ``NUMBA_DISABLE_JIT=1`` to run the same functions as plain Python (for debugging).
"""

from __future__ import annotations

from numba import njit

__all__ = ["kernel"]


def kernel(fn):
    """Return fn compiled by numba (cached, IEEE math, numpy error model)."""
    return njit(cache=True, fastmath=False, nogil=True, error_model="numpy")(fn)
