"""The body probes' kernels: each probe's lowest point, and the fall monitor's signals on flat
ground in one call (`RobotModel.body_clearance`, `RobotModel.fall_signals`).

Imports: math, numpy, biped_drake (_jit, model.collide, model.dynamics).
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake._jit import kernel
from biped_drake.model import collide, dynamics

__all__ = ["flat_fall_signals", "lowest_probe_points", "tilt_deg_of"]


@kernel
def tilt_deg_of(x) -> float:  # pragma: no cover - compiled
    """Return the angle [deg] between the base z axis and the world z axis at the state x
    (A_B row-major at x[3:12], its (2, 2) element x[11]); bitwise `report.tilt_deg`'s."""
    return math.degrees(math.acos(min(max(x[11], -1.0), 1.0)))


@kernel
def lowest_probe_points(R_WL, p_WL, links, p_L, axis_L, radius, p_W, r_eff):  # pragma: no cover
    """Fill p_W (m,3) [m] with each probe's lowest point in W and r_eff (m,) with its radius.

    A sphere probe (axis 0): its center p_WL + R_WL p_L and its radius. A disk probe (unit
    axis a_L, radius r): the rim point lowest along z, the center minus r along the in-plane
    "up" u = e_z - a_z a (normalized; a horizontal disk: any rim point, the center), radius 0.
    """
    for j in range(links.shape[0]):
        i = links[j]
        a = np.zeros(3)
        c = np.empty(3)
        for r in range(3):
            c[r] = p_WL[i, r] + R_WL[i, r, 0] * p_L[j, 0] + R_WL[i, r, 1] * p_L[j, 1]
            c[r] += R_WL[i, r, 2] * p_L[j, 2]
            a[r] = R_WL[i, r, 0] * axis_L[j, 0] + R_WL[i, r, 1] * axis_L[j, 1]
            a[r] += R_WL[i, r, 2] * axis_L[j, 2]
        if a[0] == 0.0 and a[1] == 0.0 and a[2] == 0.0:  # a sphere
            r_eff[j] = radius[j]
            for r in range(3):
                p_W[j, r] = c[r]
            continue
        r_eff[j] = 0.0
        u0, u1, u2 = -a[2] * a[0], -a[2] * a[1], 1.0 - a[2] * a[2]
        norm = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
        s = radius[j] / norm if norm > 1e-9 else 0.0
        p_W[j, 0] = c[0] - s * u0
        p_W[j, 1] = c[1] - s * u1
        p_W[j, 2] = c[2] - s * u2


@kernel
def flat_fall_signals(
    x, mass, total_mass, R_WL, p_WL, p_WCm, probe_links, probe_p_L, probe_axis_L,
    probe_radius, p_W, r_eff, pair_links, pair_R_LS, pair_center, pair_half, height,
):  # fmt: skip  # pragma: no cover - compiled
    """Return (tilt [deg], COM height [m], clearance [m], its probe index or -1, the feet's
    penetration [m] or -1 with fewer than two feet) over flat ground of the given height
    [m], in one call: `tilt_deg_of`, `dynamics.center_of_mass`, `RobotModel.body_clearance`
    and `RobotModel.foot_penetration`."""
    tilt = tilt_deg_of(x)
    com = dynamics._com_kernel(mass, total_mass, p_WCm)
    clearance, j = math.inf, -1
    if probe_links.shape[0]:
        lowest_probe_points(
            R_WL, p_WL, probe_links, probe_p_L, probe_axis_L, probe_radius, p_W, r_eff
        )
        for i in range(probe_links.shape[0]):
            gap = (p_W[i, 2] - height) - r_eff[i]
            if gap != gap:  # nan: np.argmin's choice
                clearance, j = gap, i
                break
            if j < 0 or gap < clearance:
                clearance, j = gap, i
    feet = -1.0
    if pair_links.shape[0] == 2:
        feet = collide.sole_boxes_penetration(
            R_WL, p_WL, pair_links, pair_R_LS, pair_center, pair_half
        )
    return tilt, com[2] - height, clearance, j, feet
