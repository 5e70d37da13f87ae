"""Meshcat drawing of the terrain: planar ground as a checkered slab, other terrains from the
boxes of their collision geometry (`Terrain.boxes`), so the view matches what the plants touch;
and the planned footholds on it (`draw_footholds`).

Imports: numpy, pydrake.geometry, pydrake.math, biped_drake.model.terrain.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.geometry import Box, Meshcat, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from biped_drake.model.terrain import Flat, Slope, Terrain

__all__ = ["FOOTHOLDS", "GROUND_EXTENT", "TERRAIN", "draw_footholds", "draw_terrain"]

TERRAIN = "terrain"  # Meshcat path (under /drake) of the ground
FOOTHOLDS = "biped_footholds"  # Meshcat path (under /drake) of the planned footholds
GROUND_EXTENT = ((-1.0, 5.0), (-1.5, 1.5))  # default ground area (x, y) [m]
_GROUND_RGBA = Rgba(0.50, 0.54, 0.48, 1.0)
_TILE_LIGHT = np.array([0.78, 0.80, 0.76])
_TILE_DARK = np.array([0.62, 0.65, 0.60])


def _slab(meshcat, path, X_WG, lx, ly, thick, sink, tile) -> None:
    """Draw a ground slab whose top face is the plane z_G = 0 of X_WG, checkered by tile [m]."""
    meshcat.SetTransform(path, X_WG)
    box = RigidTransform([0.0, 0.0, -sink - 0.5 * thick])
    meshcat.SetTransform(f"{path}/slab", box)
    meshcat.SetObject(f"{path}/slab/geom", Box(lx, ly, thick), _GROUND_RGBA)
    nx, ny = max(int(round(lx / tile)), 1), max(int(round(ly / tile)), 1)
    i, j = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"))
    x0, y0, dx, dy = -0.5 * lx, -0.5 * ly, lx / nx, ly / ny
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    V = np.empty((i.size, 4, 3))
    V[..., 0] = x0 + (i[:, None] + corners[:, 0]) * dx
    V[..., 1] = y0 + (j[:, None] + corners[:, 1]) * dy
    V[..., 2] = -0.5 * sink  # above the slab, below the true surface
    base = 4 * np.arange(i.size)
    F = np.concatenate([base + [[0], [1], [2]], base + [[0], [2], [3]]], axis=1)
    light = ((i + j) % 2 == 0)[:, None]
    C = np.where(light, _TILE_LIGHT, _TILE_DARK)
    C = np.repeat(C, 4, axis=0)
    meshcat.SetTriangleColorMesh(
        f"{path}/tiles", V.reshape(-1, 3).T, F.astype(np.int32), C.T.astype(float)
    )


_BOX_FACES = np.array(  # corner indices (bit 0: +x, bit 1: +y, bit 2: +z) of 5 box faces
    [[4, 5, 7, 6], [1, 3, 7, 5], [0, 4, 6, 2], [2, 6, 7, 3], [0, 1, 5, 4]]  # +z +x -x +y -y
)  # counter-clockwise seen from outside; the bottom (-z) is never seen
_MAX_BOX_OBJECTS = 64  # more terrain boxes than this are drawn as one triangle mesh


def _draw_boxes(meshcat, path, boxes, sink) -> None:
    """Draw terrain boxes ((R_WB, p_WB), size) [m] lowered by sink [m]: few as Meshcat boxes
    path/tread_<k> (k: the index in boxes), many as one colored mesh path/ground whose tops
    are shaded by height (light: high) and sides darker."""  # noqa: D205
    lower = np.array([0.0, 0.0, sink])
    if len(boxes) <= _MAX_BOX_OBJECTS:
        for k, ((R, p), size) in enumerate(boxes):
            rgba = _TILE_LIGHT if k % 2 == 0 else _TILE_DARK
            meshcat.SetTransform(f"{path}/tread_{k}", RigidTransform(RotationMatrix(R), p - lower))
            meshcat.SetObject(f"{path}/tread_{k}/geom", Box(*size), Rgba(*rgba, 1.0))
        return
    R = np.array([b.pose[0] for b in boxes])  # (nb, 3, 3)
    p = np.array([b.pose[1] for b in boxes]) - lower
    half = 0.5 * np.array([b.size for b in boxes])
    bits = (np.arange(8)[:, None] >> np.arange(3)) & 1  # (8, 3)
    corners = p[:, None, :] + np.einsum("bij,bkj->bki", R, (2 * bits - 1) * half[:, None, :])
    V = corners[:, _BOX_FACES.ravel(), :]  # (nb, 20, 3): 4 own vertices per face
    base = 20 * np.arange(len(boxes))[:, None] + 4 * np.arange(5)[None, :]  # (nb, 5)
    F = np.concatenate([np.stack([base, base + 1, base + 2]), np.stack([base, base + 2, base + 3])],
                       axis=2).reshape(3, -1)  # fmt: skip
    top = corners[:, 4:, 2].max(axis=1)
    span = max(float(np.ptp(top)), 1e-9)
    low, high = 0.7 * _TILE_DARK, np.minimum(1.15 * _TILE_LIGHT, 1.0)  # a wider range
    shade = low + np.outer((top - top.min()) / span, high - low)
    C = np.repeat(shade[:, None, :], 20, axis=1)
    C[:, 4:, :] *= 0.8  # the sides
    meshcat.SetTriangleColorMesh(
        f"{path}/ground", V.reshape(-1, 3).T, F.astype(np.int32), C.reshape(-1, 3).T
    )


def draw_terrain(
    meshcat: Meshcat,
    terrain: Terrain | None = None,
    extent=GROUND_EXTENT,
    path: str = TERRAIN,
    tile: float = 0.25,
) -> None:
    """Draw the terrain in Meshcat: planes as checkered slabs, others from their boxes().

    Flat and Slope: a slab whose top is the plane, checkered by tile [m] (a scale for the
    eye). Other terrains: their `Terrain.boxes(extent)` (the collision geometry of
    DrakePlant: flat tops, vertical risers and tile sides), at most 64 as Meshcat boxes
    path/tread_<k>, more (tiles) as one mesh shaded by height; a terrain without boxes() as a
    height mesh. extent: ((x_min, x_max), (y_min, y_max)) [m] of the drawn area in W. The
    surface is drawn 1 mm below the true one so the soles resting on it do not flicker.
    """
    terrain = Flat() if terrain is None else terrain
    if not isinstance(terrain, Terrain):
        raise TypeError(f"terrain must be a biped_drake.model.terrain.Terrain, got {terrain!r}")
    (x0, x1), (y0, y1) = np.asarray(extent, dtype=float).reshape(2, 2)
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"extent must be ((x_min, x_max), (y_min, y_max)), got {extent!r}")
    meshcat.Delete(path)
    sink, thick = 1e-3, 0.05  # [m] offset below the surface, slab thickness
    cx, cy, lx, ly = 0.5 * (x0 + x1), 0.5 * (y0 + y1), x1 - x0, y1 - y0
    c_xy = np.array([cx, cy])
    if isinstance(terrain, Flat):
        X_WG = RigidTransform([cx, cy, terrain.height0])
        _slab(meshcat, f"{path}/ground", X_WG, lx, ly, thick, sink, tile)
        return
    if isinstance(terrain, Slope):
        size = math.hypot(lx, ly)  # covers the extent at any direction
        d = np.r_[terrain.direction, 0.0]
        n = terrain.normal(c_xy)
        x_ax = d - n * (d @ n)  # uphill, in the plane
        x_ax /= np.linalg.norm(x_ax)
        R = RotationMatrix(np.column_stack([x_ax, np.cross(n, x_ax), n]))
        X_WG = RigidTransform(R, np.r_[c_xy, float(terrain.height(c_xy))])
        _slab(meshcat, f"{path}/ground", X_WG, size, size, thick, sink, tile)
        return
    try:
        boxes = terrain.boxes(((x0, x1), (y0, y1)))
    except NotImplementedError:
        boxes = None
    if boxes is not None:
        _draw_boxes(meshcat, path, boxes, sink)
        return
    # Any other terrain: a height-field triangle mesh on a 5 cm grid.
    nx, ny = max(int(lx / 0.05), 2) + 1, max(int(ly / 0.05), 2) + 1
    X, Y = np.meshgrid(np.linspace(x0, x1, nx), np.linspace(y0, y1, ny), indexing="ij")
    Z = terrain.height(np.stack([X, Y], axis=-1)) - sink
    V = np.stack([X.ravel(), Y.ravel(), Z.ravel()])
    i = np.arange(nx - 1)[:, None] * ny + np.arange(ny - 1)[None, :]
    i = i.ravel()
    F = np.concatenate([np.stack([i, i + ny, i + ny + 1]), np.stack([i, i + ny + 1, i + 1])], 1)
    meshcat.SetTriangleMesh(f"{path}/ground", V, F.astype(np.int32), _GROUND_RGBA)


def draw_footholds(meshcat: Meshcat, robot, positions, rotations, extent=GROUND_EXTENT):
    """Draw the planned footholds (sole centres (K, 3) [m] and orientations R_WS (K, 3, 3),
    W) as thin grey soles under `{MARKERS}_footholds`; return extent ((x_min, x_max),
    (y_min, y_max)) [m] grown to hold them with 1 m to spare."""
    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    R = np.asarray(rotations, dtype=float)
    if R.shape != (P.shape[0], 3, 3) or not (np.all(np.isfinite(P)) and np.all(np.isfinite(R))):
        raise ValueError(
            f"footholds must be finite (K, 3) positions and (K, 3, 3) rotations, got {P.shape}"
            f" and {R.shape}"
        )
    path = FOOTHOLDS
    meshcat.Delete(path)
    foot = robot.feet[0]
    box = Box(2 * foot.half_length, 2 * foot.half_width, 0.002)
    for k in range(P.shape[0]):
        meshcat.SetObject(f"{path}/{k}", box, Rgba(0.15, 0.15, 0.15, 0.25))
        X = RigidTransform(RotationMatrix(R[k]), P[k] + 0.001 * R[k][:, 2])
        meshcat.SetTransform(f"{path}/{k}", X)
    (x0, x1), (y0, y1) = np.asarray(extent, dtype=float).reshape(2, 2)
    if P.shape[0]:
        x0, x1 = min(x0, P[:, 0].min() - 1.0), max(x1, P[:, 0].max() + 1.0)
        y0, y1 = min(y0, P[:, 1].min() - 1.0), max(y1, P[:, 1].max() + 1.0)
    return ((x0, x1), (y0, y1))
