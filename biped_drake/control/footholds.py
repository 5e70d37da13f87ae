"""Known terrain: where a sole can stand, the sole's frame on the surface, and how high the
swing foot must rise to clear the ground between two footholds (extension), numpy only.

A sole of half sizes (d_x, d_y) stands on the terrain at a horizontal centre c and yaw psi
when the surface under it, widened by a margin, is one plane: the heights sampled on a
SAMPLES_X x SAMPLES_Y grid over the rectangle fit a plane z = z0 + a x + b y to PLANE_TOL.
So a sole never lands across a step's edge, a trench's rim or a slope's crease.
`snap_foothold` moves a wanted foothold along the walking direction to the nearest one that
stands (or leaves it where it is when none within reach does), `surface_frame` turns a
surface normal and a yaw into the sole's orientation R_WS (its z along the normal, its x
the heading projected onto the plane), and `clearance_height` is the highest ground under
the sole's path between two footholds. Frames: W [m, rad].

Imports: numpy, biped_drake (control.plan, model.terrain, rotation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_drake.control.plan import PLAN_P_LAND, PLAN_P_SWING0, PLAN_STEP, PLAN_YAW
from biped_drake.model.terrain import Flat, Terrain
from biped_drake.rotation import rotation_log

__all__ = [
    "CLEARANCE_MARGIN",
    "PLANE_TOL",
    "Stand",
    "TerrainSwing",
    "clearance_height",
    "is_flat_ground",
    "snap_foothold",
    "sole_stand",
    "surface_frame",
]

PLANE_TOL = 1e-3  # [m] largest residual of the plane through the heights under a sole
SAMPLES_X, SAMPLES_Y = 9, 5  # height samples along and across the sole
SNAP_REACH = 0.16  # [m] how far a foothold may move along the walking direction
SNAP_STEP = 0.005  # [m] the candidates' spacing


@dataclass(frozen=True)
class Stand:
    """A sole standing on the terrain: centre p (3,) [m] on the surface, unit normal (3,)."""

    p: np.ndarray
    normal: np.ndarray


def is_flat_ground(terrain: Terrain | None) -> bool:
    """Return True for no terrain or the flat ground z = 0 (what a blind controller assumes)."""
    return terrain is None or (isinstance(terrain, Flat) and terrain.height0 == 0.0)


def _grid(center, yaw: float, half_length: float, half_width: float) -> np.ndarray:
    """Return the sample points (SAMPLES_X * SAMPLES_Y, 2) [m], W, over the yawed rectangle."""
    u = np.linspace(-half_length, half_length, SAMPLES_X)
    w = np.linspace(-half_width, half_width, SAMPLES_Y)
    U, V = np.meshgrid(u, w, indexing="ij")
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([center[0] + c * U - s * V, center[1] + s * U + c * V], axis=-1).reshape(-1, 2)


def sole_stand(terrain: Terrain, center, yaw: float, half_length: float, half_width: float,
               margin: float = 0.02) -> Stand | None:  # fmt: skip
    """Return the Stand of a sole centred at center (2,) [m] with yaw [rad] when the ground
    under it, widened by margin [m], is one plane (to PLANE_TOL), else None."""
    c = np.asarray(center, dtype=float)[:2]
    P = _grid(c, yaw, half_length + margin, half_width + margin)
    z = terrain.height(P)
    M = np.column_stack([np.ones(len(P)), P - c])
    coef, *_ = np.linalg.lstsq(M, z, rcond=None)
    if np.max(np.abs(M @ coef - z)) > PLANE_TOL:
        return None
    n = np.array([-coef[1], -coef[2], 1.0])
    return Stand(np.array([c[0], c[1], coef[0]]), n / np.linalg.norm(n))


def snap_foothold(terrain: Terrain, p_xy, yaw: float, half_length: float, half_width: float,
                  margin: float = 0.02, reach: float = SNAP_REACH, toward=None,
                  ahead_of=None) -> Stand:  # fmt: skip
    """Return the Stand nearest p_xy (2,) [m] along the sole's x axis (yaw [rad]) within
    reach [m] where the sole stands (`sole_stand`); if none does, p_xy on the surface there
    (its normal the terrain's). toward (2,) [m]: a foothold known to stand (the planned
    one): the candidates on its side of p_xy, up to it, come first (a landing the DIPM moved
    off its tread goes back toward it, not onto the next). ahead_of (origin (2,), distance
    [m]): only candidates at least that far past origin along the sole's x (a plan must go
    on where nothing stands: over tiles smaller than the sole)."""
    p = np.asarray(p_xy, dtype=float)[:2]
    d = np.array([np.cos(yaw), np.sin(yaw)])
    offsets = np.arange(SNAP_STEP, reach + 0.5 * SNAP_STEP, SNAP_STEP)
    order = np.ravel(np.column_stack([offsets, -offsets]))  # nearest first, both ways
    if toward is not None:  # those toward the planned foothold, up to it, first
        ahead = float((np.asarray(toward, dtype=float)[:2] - p) @ d)
        side = (order * ahead >= 0.0) & (np.abs(order) <= abs(ahead) + 0.5 * SNAP_STEP)
        order = np.concatenate([order[side], order[~side]])
    for off in np.concatenate([[0.0], order]):
        if ahead_of is not None and (p + off * d - ahead_of[0]) @ d < ahead_of[1]:
            continue
        stand = sole_stand(terrain, p + off * d, yaw, half_length, half_width, margin)
        if stand is not None:
            return stand
    return Stand(np.array([p[0], p[1], float(terrain.height(p))]), terrain.normal(p).reshape(3))


def surface_frame(normal, yaw: float) -> np.ndarray:
    """Return R_WS (3, 3) of a sole on a surface: z along the unit normal, x the heading
    (cos yaw, sin yaw, 0) projected onto the surface; R_z(yaw) on level ground."""
    n = np.asarray(normal, dtype=float)
    h = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    x = h - n * (h @ n)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


def clearance_height(terrain: Terrain, p0, p1, half_length: float, n: int = 41) -> float:
    """Return the highest ground z [m] under the segment p0 -> p1 (3,) [m] extended by
    half_length [m] at both ends (the sole's reach along its path)."""
    a, b = np.asarray(p0, dtype=float)[:2], np.asarray(p1, dtype=float)[:2]
    d = b - a
    length = float(np.linalg.norm(d))
    u = d / length if length > 0.0 else np.zeros(2)
    s = np.linspace(-half_length, length + half_length, n)
    return float(np.max(terrain.height(a + s[:, None] * u)))


CLEARANCE_MARGIN = 0.005  # [m] ground this far beyond the soles' ends (at lift-off, landing) counts


def swing_over(ground: float, p0, p1, n0, n1, yaw0: float, yaw1: float, swing_height: float):
    """Return (top [m], R_WS at lift-off, the rotation vector [rad] from it to the landing's
    sole frame, W) of a swing from p0 to p1 (3,) [m] over ground [m] at its highest, the
    soles on surfaces of unit normals n0, n1 (3,) yawed by yaw0, yaw1 [rad]: the input of
    `control.swing.clearance_swing`; top is swing_height [m] above the highest of ground,
    p0 and p1."""
    R0, R1 = surface_frame(n0, yaw0), surface_frame(n1, yaw1)
    return max(ground, p0[2], p1[2]) + swing_height, R0, rotation_log(R1 @ R0.T)


class TerrainSwing:
    """The swing over known terrain of a footstep plan (`control.plan`), cached per step:
    `of(plan)` returns None where Eqs 43-44 do (level ground between the soles), else (top
    [m], R_WS at lift-off, the rotation vector [rad] from it to the landing's sole frame, W)
    for `control.swing.clearance_swing`: the foot rises to the highest ground under its path
    plus swing_height [m]. One for the leg controller (the reference) and one for the
    footstep planner (its touchdown-by-contact test of the same reference)."""

    def __init__(self, terrain: Terrain, swing_height: float, half_length: float):
        self.terrain, self.swing_height = terrain, float(swing_height)
        self.reach = float(half_length) + CLEARANCE_MARGIN
        self._key, self._over = None, None

    def of(self, plan):
        """Return the swing over the terrain of plan (see the class), or None."""
        p0, p1 = plan[PLAN_P_SWING0], plan[PLAN_P_LAND]
        key = (plan[PLAN_STEP], *p1, *p0)
        if key == self._key:
            return self._over
        ground = clearance_height(self.terrain, p0, p1, self.reach)
        n0, n1 = self.terrain.normal(np.stack([p0[:2], p1[:2]]))
        level = abs(p1[2] - p0[2]) < 1e-3 and ground < max(p0[2], p1[2]) + 1e-3
        tilted = n0[2] < 1.0 - 1e-9 or n1[2] < 1.0 - 1e-9
        over = None
        if not level or tilted:
            _, yaw0, yaw1 = plan[PLAN_YAW]
            over = swing_over(ground, p0, p1, n0, n1, yaw0, yaw1, self.swing_height)
        self._key, self._over = key, over
        return over
