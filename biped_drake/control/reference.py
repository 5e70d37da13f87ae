"""The COM references of the walk: the commanded gait p^cmd and the posture target.

`WalkingReference.command(t)`: the commanded COM (Eq 39's p^cmd): a quintic from rest into
the commanded periodic gait (the paper's initial movement, t in [0, 1] s), then the gait's
LIPM orbit. `posture_target(t, plan)`: the posture controller's target within a step, the
LIPM (Eq 37's continuous form, `dipm.lipm_closed_form`) about the stance foot from the COM
state at the step's touchdown: the COM "behaves like an inverted pendulum with the posture
controller" while the DIPM planner steers it to p^cmd. Frames: W [m, m/s, m/s^2].

Imports: numpy, biped_drake.control (dipm, plan), biped_drake.gait.
"""

from __future__ import annotations

import numpy as np

from biped_drake.control import dipm, steering
from biped_drake.control.plan import (
    PLAN_COM0,
    PLAN_COP,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_START,
    PLAN_STEP,
)
from biped_drake.gait import GaitSchedule, quintic, smoothstep
from biped_drake.rotation import yaw_matrix

__all__ = ["WalkingReference"]


class WalkingReference:
    """COM references: the commanded gait (p^cmd) and the posture target within each step."""

    def __init__(
        self,
        gait: dipm.PeriodicGait | steering.SteeredGait,
        schedule: GaitSchedule,
        p_WCm0,
        z_c: float,
        follow_ground: bool = False,
        lowest_foot: bool = False,
    ):
        self.gait = gait
        self._steered = isinstance(gait, steering.SteeredGait)
        self._upright, self._still = np.eye(3), np.zeros(3)
        self.schedule = schedule
        self.z_c = float(z_c)
        # With touchdown by contact: the COM height z_c above the ground the feet stand on,
        # blended over each step from the previous stance sole's height to the new one.
        self.follow_ground = bool(follow_ground)
        # Known terrain: z_c above the lower of the two soles that support the step's ends,
        # blended from min(previous stance, stance) to min(stance, landing) over each step:
        # the COM goes down before a step down (the leg reaches the lower tread) and up once
        # both feet stand on the higher one.
        self.lowest_foot = bool(lowest_foot)
        self.p0 = np.asarray(p_WCm0, dtype=float)[:2].copy()
        self.t0 = schedule.start_time
        # The initial movement joins the gait orbit in the middle of step -1 (the COM then
        # swings over the first stance foot's predecessor as in steady walking), so that
        # the COM starts from rest without a large counter-movement.
        self.t_join = max(self.t0 - 0.5 * schedule.step_period, 0.5 * self.t0)
        p, v, a = gait.reference(self.t_join)
        self.x1, self.v1, self.a1 = (np.asarray(z, dtype=float).reshape(2) for z in (p, v, a))
        # The command at every tick up to the start (the posture target before walking), in
        # one vectorized evaluation: rows of [p, v, a] (T, 3, 3) by tick index.
        t = np.arange(schedule.start_ticks + 1) * schedule.time_step
        self._command_ticks = np.stack(self.commands(t), axis=1)

    def attitude(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Return the body attitude target (R_WB_ref (3, 3), w_WB_ref (3,) [rad/s], W) at t:
        upright and facing the commanded heading (a steered gait; world x for the paper's)."""
        if not self._steered:
            return self._upright, self._still
        psi, rate = self.gait.heading(t)
        return yaw_matrix(float(psi)), np.array([0.0, 0.0, float(rate)])

    def headings(self, t) -> np.ndarray | None:
        """Return the commanded heading psi [rad] (T,) at the times t (T,) [s] (a steered
        gait), or None for the paper's straight walk along world x."""
        if not self._steered:
            return None
        return np.asarray(self.gait.heading(np.asarray(t, dtype=float))[0], dtype=float)

    def initial(self, t: float):
        """Return (p, v, a) (2,) of the initial COM movement (quintic) at t < t_join."""
        return quintic(self.p0, 0.0, 0.0, self.x1, self.v1, self.a1, self.t_join, t)

    def command(self, t: float):
        """Return the commanded COM (p, v, a) (3,) each at t: quintic, then the gait orbit."""
        if t < self.t_join:
            p, v, a = self.initial(t)
        else:
            p, v, a = (np.asarray(z, dtype=float).reshape(2) for z in self.gait.reference(t))
        return (
            np.array([p[0], p[1], self.z_c]),
            np.array([v[0], v[1], 0.0]),
            np.array([a[0], a[1], 0.0]),
        )

    def commands(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the commanded COM (p, v, a) (T, 3) each at the times t (T,) [s] (vectorized
        `command`, equal to it to rounding)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        pva = np.zeros((3, t.size, 3))
        pva[0, :, 2] = self.z_c
        early = t < self.t_join
        for rows, fn in (
            (early, lambda ts: self.initial(ts[:, None])),
            (~early, self.gait.reference),
        ):
            if rows.any():
                for j, z in enumerate(fn(t[rows])):
                    pva[j, rows, :2] = np.asarray(z, dtype=float).reshape(-1, 2)
        return pva[0], pva[1], pva[2]

    def posture_target(self, t: float, plan: np.ndarray):
        """Return the posture controller's COM target (p, v, a) (3,) each at t [s].

        Before walking: the commanded initial movement and orbit. Walking: the LIPM about the
        stance foot (moved by the plan's CoP offset) from the COM state at the step's
        touchdown (the COM "behaves like an inverted pendulum with the posture controller";
        the DIPM planner steers it to p^cmd).
        """
        k = int(plan[PLAN_STEP])
        if k < 0 or t < self.t0:
            h = self.schedule.time_step
            n = int(round(t / h))
            if 0 <= n < self._command_ticks.shape[0] and n * h == t:
                p, v, a = self._command_ticks[n].copy()
                return p, v, a
            return self.command(t)
        tau = t - plan[PLAN_START] * self.schedule.time_step  # since the step's touchdown
        # The LIPM from the touchdown COM state about the stance foot (Eq 37, continuous),
        # its pivot moved by the plan's CoP offset (the ankle strategy; zero without it).
        xy, vxy, axy = dipm.lipm_closed_form(
            plan[PLAN_COM0][:2], plan[PLAN_COM0][3:5], plan[PLAN_P_STANCE][:2] + plan[PLAN_COP],
            self.gait.omega, tau,
        )  # fmt: skip
        p, v, a = np.zeros(3), np.zeros(3), np.zeros(3)
        p[:2], v[:2], a[:2] = xy, vxy, axy
        p[2] = self.z_c
        if self.follow_ground:
            z0, z1 = plan[PLAN_P_SWING0][2], plan[PLAN_P_STANCE][2]
            if self.lowest_foot:
                z0, z1 = min(z0, z1), min(z1, plan[PLAN_P_LAND][2])
            T = self.schedule.step_period
            s, ds, dds = smoothstep(tau / T)
            p[2] += z0 + (z1 - z0) * s
            v[2] = (z1 - z0) * ds / T
            a[2] = (z1 - z0) * dds / T**2
        return p, v, a
