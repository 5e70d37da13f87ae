"""What the walking diagram is built from: the initial stance, the gait, the planner, the
references, the centroidal inertia and the initial plan (pure data, no Drake systems).

`make_setup(config, robot)` derives them from the config: the standing pose (soles at the
gait's first double-support stance, `model.legs.standing_pose`), the pendulum height z_c of
that pose (the DIPM's omega = sqrt(g / z_c), Eq 37), the ramped command gait and the DIPM
planner (Eqs 37-42), the COM reference, the centroidal inertia of the posture controller
(Eq 16: H's rotational block shifted to the COM) and the plan before the first step.

Imports: numpy, biped_drake (config, control, gait, model, rotation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_drake import rotation
from biped_drake.config import ConfigError, WalkConfig
from biped_drake.control import dipm, steering
from biped_drake.control.plan import (
    PLAN_COM0,
    PLAN_GROUND,
    PLAN_N_SWING0,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_STEP,
)
from biped_drake.control.reference import WalkingReference
from biped_drake.gait import LEFT, RIGHT, GaitSchedule
from biped_drake.model import dynamics
from biped_drake.model.legs import find_legs, standing_pose
from biped_drake.model.robot import RobotModel

__all__ = ["WalkingSetup", "make_setup"]


@dataclass
class WalkingSetup:
    """Everything the walking diagram is built from (pure data, no Drake systems)."""

    config: WalkConfig
    robot: RobotModel
    legs: dict
    schedule: GaitSchedule
    gait: dipm.PeriodicGait | steering.SteeredGait
    planner: dipm.FootPlacementPlanner
    reference: WalkingReference
    x0: np.ndarray
    z_c: float
    inertia: np.ndarray
    initial_plan: np.ndarray
    terrain: object = None  # the Terrain the controller is told (None: flat ground z = 0)


FOOT_CLEARANCE = 0.01  # [m] the least lateral gap between the two soles


def min_step_width(legs, step_width: float) -> float:
    """Return the least lateral distance [m] of the foot centers that keeps the soles apart.

    The soles' half widths plus FOOT_CLEARANCE: the inner bound of the step adjustment's
    reach (`gait.adaptation`), so a landing or a swing path (its y moves monotonically from
    lift-off to landing) never crosses the stance sole; a push toward the stance leg is
    answered in two steps. (The paper's planner keeps its clamp of half a step width: its
    walks are held to the fall definition's feet check instead.) Raises ConfigError when
    the nominal step_width [m] is below it.
    """
    w_min = legs[RIGHT].foot.half_width + legs[LEFT].foot.half_width + FOOT_CLEARANCE
    if step_width < w_min - 1e-12:
        raise ConfigError(
            "gait.step_width",
            f"{step_width:g} m puts the soles less than {FOOT_CLEARANCE:g} m apart (their "
            f"widths: {w_min - FOOT_CLEARANCE:g} m); use at least {w_min:g} m",
        )
    return w_min


def make_setup(config: WalkConfig, robot: RobotModel | None = None) -> WalkingSetup:
    """Return the walking setup: initial stance, gait, planner, references."""
    if robot is None:
        robot = RobotModel.from_file(config.model_file())
    legs = find_legs(robot)
    g = config.gait
    schedule = GaitSchedule.from_seconds(
        config.time_step, g.start_time, g.step_period, g.double_support, g.first_support
    )
    T = schedule.step_period
    w = g.step_width
    first = schedule.first_support
    # A first standing pose (feet side by side) gives the pendulum height and omega.
    x0 = standing_pose(robot, legs, [0.0, -0.5 * w, 0.0], [0.0, 0.5 * w, 0.0])
    z_c = g.com_height if g.com_height > 0 else float(robot.com(x0)[2])
    omega = dipm.lipm_omega(z_c)

    def make_gait(x_mid):
        return dipm.RampedGait(
            omega=omega, T=T, velocity=g.velocity, step_width=w, first_support=g.first_support,
            x0=x_mid, y_center=0.0, t0=schedule.start_time, ramp_steps=g.ramp_steps,
        )  # fmt: skip

    # Initial stance = the gait's double-support stance at t0: the stance foot of step 0 at
    # its command p_g(0), the other foot at p_g(-1) (step -1's pivot, half a ramped step back).
    known = config.known_terrain()  # the terrain the controller is told (None: flat/blind)
    if config.steered or known is not None:  # planned footholds (control.steering)
        n_steps = int(np.ceil(2.0 * config.duration / T)) + 8  # early touchdowns included
        commands = steering.step_commands(
            config.command_timeline(), schedule.start_time, T, n_steps
        )
        foot = legs[RIGHT].foot
        gait = steering.SteeredGait(
            omega, T, schedule.start_time, w, g.first_support, g.ramp_steps, commands,
            terrain=known, sole=(foot.half_length, foot.half_width),
        )  # fmt: skip
        ahead, behind = gait.foothold(0), gait.foothold(-1)
        p_first, p_other = np.r_[ahead, 0.0], np.r_[behind, 0.0]
    else:
        gait = make_gait(0.0)
        ahead = float(gait.sagittal(0)[2])
        behind = float(gait._sagittal_any(-1)[2])
        p_first = np.array([ahead, -0.5 * w if first == RIGHT else 0.5 * w, 0.0])
        p_other = np.array([behind, 0.5 * w if first == RIGHT else -0.5 * w, 0.0])
    p_R, p_L = (p_first, p_other) if first == RIGHT else (p_other, p_first)
    probe = WalkingReference(gait, schedule, np.zeros(3), z_c)
    rear, front = min(p_R[0], p_L[0]), max(p_R[0], p_L[0])
    # Start a little behind the joining point (less counter-movement), within reach of both
    # feet: at most 0.03 m behind the rear foot and 0.16 m behind the front one.
    x_start = max(probe.x1[0] - 0.2 * probe.v1[0] * probe.t_join, rear - 0.03, front - 0.16)
    x0 = standing_pose(robot, legs, p_R, p_L, com_xy=(x_start, 0.5 * (p_R[1] + p_L[1])))
    kin = robot.kinematics(x0)
    com0 = dynamics.center_of_mass(robot.tree, kin)
    planner = dipm.FootPlacementPlanner(
        gait, poles=tuple(g.poles), max_step_length=g.max_step_length,
        lateral_width=(0.5 * w, 3.0 * w),
    )  # fmt: skip
    reference = WalkingReference(
        gait, schedule, com0, z_c,
        follow_ground=config.gait.touchdown == "contact" or known is not None,
        lowest_foot=known is not None,
    )  # fmt: skip
    # Centroidal inertia at the standing pose: H's rotational block shifted to the COM.
    H = robot.mass_matrix(x0)
    r = com0 - x0[0:3]
    S = rotation.skew(r)
    I_c = H[3:6, 3:6] + robot.total_mass * S @ S
    plan = np.zeros(PLAN_SIZE)
    plan[PLAN_STEP] = -1
    plan[PLAN_STANCE] = first
    plan[PLAN_P_STANCE] = p_R if first == RIGHT else p_L
    plan[PLAN_P_SWING0] = p_L if first == RIGHT else p_R
    plan[PLAN_P_LAND] = plan[PLAN_P_SWING0]
    plan[PLAN_COM0] = np.r_[com0, 0.0, 0.0, 0.0]
    plan[PLAN_GROUND] = plan[PLAN_N_SWING0] = (0.0, 0.0, 1.0)
    return WalkingSetup(
        config, robot, legs, schedule, gait, planner, reference, x0, z_c, np.diag(I_c).copy(),
        plan, known,
    )  # fmt: skip
