"""Box-box interpenetration (separating axis test): the feet's self-collision check.

The plants (like the paper's simulator) collide the feet with the ground only, so a swing
foot passing through the stance foot goes unnoticed by the dynamics; the fall monitor
counts it as a fall ("the soles collide", DESIGN "How a run ends"). For two boxes A, B
(centers c, rotations R whose columns are the box axes, half extents h) the candidate
separating axes are the 3 + 3 face normals and the 9 edge-edge cross products; along a unit
axis n the projections overlap by

    o(n) = sum_i hA_i |A_i . n| + sum_i hB_i |B_i . n| - |(cB - cA) . n|,

the boxes are apart when some o(n) < 0, and otherwise their penetration depth (the least
translation that separates them) is min_n o(n) over the candidate axes.

Frames: world W [m]. Imports: math, numpy, biped_drake._jit.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel

__all__ = ["box_penetration", "box_penetration_kernel", "sole_boxes_penetration"]

_PARALLEL = 1e-9  # |A_i x B_j| below this: parallel edges, their cross axis is degenerate


@kernel
def _axis_overlap(nx, ny, nz, R_A, h_A, R_B, h_B, d) -> float:  # pragma: no cover - compiled
    """Return o(n) of the module docstring for the unit axis (nx, ny, nz)."""
    r = 0.0
    for i in range(3):
        r += h_A[i] * abs(R_A[0, i] * nx + R_A[1, i] * ny + R_A[2, i] * nz)
        r += h_B[i] * abs(R_B[0, i] * nx + R_B[1, i] * ny + R_B[2, i] * nz)
    return r - abs(d[0] * nx + d[1] * ny + d[2] * nz)


@kernel
def box_penetration_kernel(R_A, p_A, h_A, R_B, p_B, h_B) -> float:  # pragma: no cover - compiled
    """Return the penetration depth [m] of boxes A and B, 0.0 when they are apart."""
    d = p_B - p_A
    depth = math.inf
    for R in (R_A, R_B):  # face normals
        for i in range(3):
            o = _axis_overlap(R[0, i], R[1, i], R[2, i], R_A, h_A, R_B, h_B, d)
            if o < 0.0:
                return 0.0
            depth = min(depth, o)
    for i in range(3):  # edge-edge cross products
        for j in range(3):
            cx = R_A[1, i] * R_B[2, j] - R_A[2, i] * R_B[1, j]
            cy = R_A[2, i] * R_B[0, j] - R_A[0, i] * R_B[2, j]
            cz = R_A[0, i] * R_B[1, j] - R_A[1, i] * R_B[0, j]
            n = math.sqrt(cx * cx + cy * cy + cz * cz)
            if n < _PARALLEL:
                continue
            o = _axis_overlap(cx / n, cy / n, cz / n, R_A, h_A, R_B, h_B, d)
            if o < 0.0:
                return 0.0
            depth = min(depth, o)
    return depth


def box_penetration(R_WA, p_WA, half_A, R_WB, p_WB, half_B) -> float:
    """Return the penetration depth [m] >= 0 of two boxes (0.0: apart or touching).

    R_W* (3, 3) the box axes in W (columns), p_W* (3,) [m] their centers in W, half_* (3,)
    [m] their half extents along those axes.
    """
    args = []
    for name, a, shape in (
        ("R_WA", R_WA, (3, 3)), ("p_WA", p_WA, (3,)), ("half_A", half_A, (3,)),
        ("R_WB", R_WB, (3, 3)), ("p_WB", p_WB, (3,)), ("half_B", half_B, (3,)),
    ):  # fmt: skip
        v = np.ascontiguousarray(a, dtype=float)
        if v.shape != shape or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be a finite array of shape {shape}, got {a!r}")
        args.append(v)
    if np.any(args[2] < 0.0) or np.any(args[5] < 0.0):
        raise ValueError("half extents must be >= 0 [m]")
    return float(box_penetration_kernel(*args))


@kernel
def sole_boxes_penetration(R_WL, p_WL, links, R_LS, center_L, half) -> float:  # pragma: no cover
    """Return the penetration depth [m] of two feet's collision boxes from their links' poses
    (R_WL (L, 3, 3), p_WL (L, 3) in W): foot i is on link links[i], its sole frame R_LS[i]
    at center_L[i] in the link, its box of half extents half[i] (sole frame axes) standing on
    the sole (centre half[i, 2] above it). One compiled call for the fall monitor."""
    R = np.empty((2, 3, 3))
    c = np.empty((2, 3))
    for f in range(2):
        L = links[f]
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += R_WL[L, i, k] * R_LS[f, k, j]
                R[f, i, j] = acc
        for i in range(3):
            acc = p_WL[L, i]
            for k in range(3):
                acc += R_WL[L, i, k] * center_L[f, k]
            c[f, i] = acc + half[f, 2] * R[f, i, 2]
    return box_penetration_kernel(R[0], c[0], half[0], R[1], c[1], half[1])
