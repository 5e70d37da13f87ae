"""The ground under a blind walker's next landing, estimated from its stance sole.

Issue "Recover", item 4 ("slopes handled through the measured sole orientation"). Walking
blind with touchdown by contact, a sole that lands on a slope turns flat onto it (the
support leg is force controlled: nothing holds the sole level). Its frame then tells the
ground's inclination where the robot stands. The estimate is the plane through the stance
sole's centre p_S along its normal n = z axis of R_WS:

    z(x, y) = p_S,z - (n_x (x - p_S,x) + n_y (y - p_S,y)) / n_z,

level (n = e_z) while the sole is tilted less than `min_tilt` (flat ground, the sole rocking
on an edge or a tile: no slope is read into it), its tilt clipped to `max_tilt`. The footstep
planner puts the next landing on it and the leg controller turns the swing sole from its
lift-off ground onto it (`GroundSwing`, the known-terrain swing of `control.footholds` over
the estimated plane), so the swing touches down on time and flat instead of early on its toe.

Pure numpy. Imports: biped_drake.control (plan, footholds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped_drake.control.footholds import CLEARANCE_MARGIN, swing_over
from biped_drake.control.plan import (
    PLAN_GROUND,
    PLAN_N_SWING0,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_STEP,
    PLAN_YAW,
)

__all__ = [
    "LEVEL",
    "GroundEstimate",
    "GroundSwing",
    "is_level",
    "link_angular_speed",
    "plane_height",
]

LEVEL = np.array([0.0, 0.0, 1.0])


def is_level(n) -> bool:
    """Return True for an estimated normal (3,) that is LEVEL (exactly: `GroundEstimate`
    returns LEVEL itself below its min_tilt)."""
    return n[2] == 1.0


def link_angular_speed(kin, link: int, v) -> float:
    """Return |omega_WL| [rad/s] of a link from the kinematics' motion subspace S (world,
    angular rows first) over the link's ancestor columns (`model.dynamics.Kinematics`)."""
    w = kin.S[:3] @ (kin.mask[link] * v)
    return math.sqrt(float(w @ w))


def plane_height(p_xy, point, normal) -> float:
    """Return z [m], W, of the plane through point (3,) [m] with unit normal (3,) at p_xy (2,)."""
    n = normal
    return float(point[2] - (n[0] * (p_xy[0] - point[0]) + n[1] * (p_xy[1] - point[1])) / n[2])


@dataclass(frozen=True)
class GroundEstimate:
    """The ground's normal read from a sole frame: level below min_tilt [rad], its tilt
    clipped to max_tilt [rad] (`gait.ground_min_tilt`, `gait.ground_max_tilt`, in deg there);
    under the landing, the stance sole's when the swing sole at lift-off stood on ground
    within `agree` [rad] of it (`landing_normal`; 0: the stance sole's alone). A sole turning
    faster than `settled` [rad/s] is not read (`is_settled`: it is still landing, or it rocks
    on an edge under a push; the planner keeps what it read before)."""

    min_tilt: float
    max_tilt: float
    agree: float = 0.0
    settled: float = math.inf

    def __post_init__(self):
        if not 0.0 <= self.min_tilt < self.max_tilt < 0.5 * math.pi:
            raise ValueError(
                f"need 0 <= min_tilt < max_tilt < pi/2 [rad], got {self.min_tilt}, {self.max_tilt}"
            )
        if not 0.0 <= self.agree < 0.5 * math.pi:
            raise ValueError(f"need 0 <= agree < pi/2 [rad], got {self.agree}")
        if not self.settled > 0.0:
            raise ValueError(f"need settled > 0 [rad/s], got {self.settled}")

    def is_settled(self, angular_speed: float) -> bool:
        """Return True when a sole turning at angular_speed [rad/s] may be read."""
        return angular_speed <= self.settled

    def landing_normal(self, n_stance, n_swing) -> np.ndarray:
        """Return the ground normal (3,), W, expected under the next landing from the two
        soles' (`normal`): the stance sole's, or LEVEL when `agree` > 0 and the two are not
        both tilted within `agree` of each other. A sole across an edge (its heel below,
        its toe on a step or a tile) tilts alone, a slope tilts both: this costs the walk
        onto a slope one step of lag."""
        if self.agree == 0.0 or is_level(n_stance):
            return n_stance
        if is_level(n_swing):
            return LEVEL.copy()
        c = float(np.dot(n_stance, n_swing))
        return n_stance if math.acos(min(c, 1.0)) <= self.agree else LEVEL.copy()

    def normal(self, R_WS) -> np.ndarray:
        """Return the estimated ground normal (3,), W, under a sole of frame R_WS (3, 3)."""
        n = np.asarray(R_WS, dtype=float)[:, 2]
        s = math.hypot(n[0], n[1])  # sin of the tilt (n is a unit vector)
        tilt = math.atan2(s, n[2])
        if not tilt >= self.min_tilt or n[2] <= 0.0:  # level (also: nan, upside down)
            return LEVEL.copy()
        if tilt <= self.max_tilt:
            return n / math.hypot(s, n[2])
        a = self.max_tilt  # the same azimuth, tilted max_tilt
        return np.array([math.sin(a) * n[0] / s, math.sin(a) * n[1] / s, math.cos(a)])


class GroundSwing:
    """The swing over the estimated ground of a plan, as `control.footholds.TerrainSwing`
    over known terrain: `of(plan)` returns None where Eqs 43-44 do (both the lift-off's and
    the landing's ground level), else (top [m], R_WS at lift-off, the rotation vector [rad]
    from it to the landing's sole frame, W) for `control.swing.clearance_swing`. The planes:
    PLAN_N_SWING0 under the swing sole at lift-off, PLAN_GROUND through the stance sole
    (the landing's); the top is swing_height [m] above the highest of the soles' heights and
    the estimated plane at the path's ends (extended by the sole's half length)."""

    def __init__(self, swing_height: float, half_length: float):
        self.swing_height = float(swing_height)
        self.reach = float(half_length) + CLEARANCE_MARGIN
        self._key, self._over = None, None

    def of(self, plan):
        """Return the swing over the estimated ground of plan (see the class), or None."""
        n0, n1 = plan[PLAN_N_SWING0], plan[PLAN_GROUND]
        if is_level(n0) and is_level(n1):
            return None
        p0, p1, p_st = plan[PLAN_P_SWING0], plan[PLAN_P_LAND], plan[PLAN_P_STANCE]
        key = (plan[PLAN_STEP], *p1, *p0, *n0, *n1)
        if key == self._key:
            return self._over
        d = p1[:2] - p0[:2]
        length = math.hypot(d[0], d[1])
        u = d / length if length > 0.0 else np.zeros(2)
        ends = (p0[:2] - self.reach * u, p1[:2] + self.reach * u)
        ground = max(plane_height(e, p_st, n1) for e in ends)
        _, yaw0, yaw1 = plan[PLAN_YAW]
        over = swing_over(ground, p0, p1, n0, n1, yaw0, yaw1, self.swing_height)
        self._key, self._over = key, over
        return over
