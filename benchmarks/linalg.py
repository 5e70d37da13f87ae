#!/usr/bin/env python3
"""Small dense kernels of `biped_drake.linalg` against numba's np.linalg (LAPACK), one run.

    python benchmarks/linalg.py [--size N] [--repeat R]

For a seeded N x N symmetric positive-definite system (N = 12: the posture QP; 26: the
robot's H) it times, inside compiled loops (so only the kernels are measured):
Cholesky + solve (hand-written vs np.linalg.cholesky + two np.linalg.solve), the inverse
(spd_inverse vs np.linalg.inv), and a matrix product (a triple loop vs @). Prints each
time [us] and the ratio hand-written / library, measured in the same run.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from numba import njit

from biped_drake import linalg
from biped_drake.cli import ScriptParser, positive_int


@njit(cache=False)
def _hand_solve(A, b, reps):
    n = A.shape[0]
    L = np.empty((n, n))
    x = np.empty(n)
    for _ in range(reps):
        linalg.cholesky(A, L, 0.0, 0.0)
        linalg.chol_solve(L, b, x)
    return x


@njit(cache=False)
def _lapack_solve(A, b, reps):
    x = np.empty(A.shape[0])
    for _ in range(reps):
        L = np.linalg.cholesky(A)
        x = np.linalg.solve(L.T, np.linalg.solve(L, b))
    return x


@njit(cache=False)
def _hand_inverse(A, reps):
    Ni = A
    for _ in range(reps):
        Ni, _ok = linalg.spd_inverse(A)
    return Ni


@njit(cache=False)
def _lapack_inverse(A, reps):
    Ni = A
    for _ in range(reps):
        Ni = np.linalg.inv(A)
    return Ni


@njit(cache=False)
def _loop_product(A, B, reps):
    n, p = A.shape
    k = B.shape[1]
    C = np.zeros((n, k))
    for _ in range(reps):
        C[:] = 0.0
        for i in range(n):
            for j in range(p):
                a = A[i, j]
                for c in range(k):
                    C[i, c] += a * B[j, c]
    return C


@njit(cache=False)
def _blas_product(A, B, reps):
    C = A
    for _ in range(reps):
        C = A @ B
    return C


def _time(fn, *args, reps: int, repeat: int) -> float:
    fn(*args, 1)  # compile
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn(*args, reps)
        best = min(best, (time.perf_counter() - start) / reps)
    return best * 1e6


def main(argv=None) -> int:
    """Print the kernel timings [us] and ratios; return 0."""
    p = ScriptParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--size", type=positive_int, default=12, help="matrix size N (12)")
    p.add_argument("--repeat", type=positive_int, default=5, help="timing repeats (5)")
    args = p.parse_args(argv)
    rng = np.random.default_rng(0)
    n = args.size
    M = rng.normal(size=(n, n))
    A = M @ M.T + n * np.eye(n)
    b, B = rng.normal(size=n), rng.normal(size=(n, n))
    reps = max(1000, 200_000 // n**2)
    rows = [
        ("Cholesky + solve", _time(_hand_solve, A, b, reps=reps, repeat=args.repeat),
         _time(_lapack_solve, A, b, reps=reps, repeat=args.repeat)),
        ("SPD inverse", _time(_hand_inverse, A, reps=reps, repeat=args.repeat),
         _time(_lapack_inverse, A, reps=reps, repeat=args.repeat)),
        ("matrix product", _time(_loop_product, A, B, reps=reps, repeat=args.repeat),
         _time(_blas_product, A, B, reps=reps, repeat=args.repeat)),
    ]  # fmt: skip
    print(f"N = {n}: best of {args.repeat} x {reps} calls each")
    print(f"{'kernel':18s} {'hand [us]':>10s} {'library [us]':>13s} {'ratio':>7s}")
    for name, hand, lib in rows:
        print(f"{name:18s} {hand:10.2f} {lib:13.2f} {hand / lib:7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
