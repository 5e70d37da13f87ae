"""The walking diagram: plant, footstep planner, posture controller, leg controller, loggers.

    ImpulsePlant --state--> FootstepPlanner --plan--> PostureController --foot_wrench_ref-->
         ^                          |                        |                       |
         |                          +--------plan----------> LegController <---------+
         +----------------------------- joint_torque -------------+

`build_walking_diagram(config)` wires it; `run_walk(config)` simulates it with Drake's
Simulator at the plant's fixed step and returns the log of DESIGN's results folder.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from biped_drake import dynamics, pendulum
from biped_drake.config import ConfigError, WalkConfig
from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT, GaitSchedule
from biped_drake.legs import Leg, find_legs, solve_leg_ik
from biped_drake.posture import FootWrenchQP, PostureGains
from biped_drake.robot import RobotModel
from biped_drake.systems import (
    PLAN_COM0,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_STEP,
    FootstepPlanner,
    LegController,
    PostureController,
    WalkingReference,
)
from biped_drake.verify import DynamicsVerifier
from biped_drake.visualize import add_visualization, make_meshcat

_log = logging.getLogger(__name__)

KNEE_BEND = 1.1  # [rad] knee angle of the standing pose (bent: no singular support leg)


def standing_pose(
    robot: RobotModel, legs: dict[int, Leg], p_right, p_left, com_xy=(0.0, 0.0), iters: int = 4
) -> np.ndarray:
    """Return x: flat soles at p_right/p_left [m], upright body, COM over com_xy, knees bent."""
    theta = np.zeros(robot.num_joints)
    for leg in legs.values():
        hip, knee, ankle = leg.joints[2], leg.joints[3], leg.joints[4]
        theta[[hip, knee, ankle]] = [-KNEE_BEND / 2, KNEE_BEND, -KNEE_BEND / 2]
    x = robot.neutral_configuration(theta=theta)
    kin = robot.kinematics(x)
    sole_z = min(robot.foot_pose(kin, leg.foot)[1][2] for leg in legs.values())
    x[2] -= sole_z
    targets = {RIGHT: np.asarray(p_right, float), LEFT: np.asarray(p_left, float)}
    for _ in range(iters):
        for side, leg in legs.items():
            x, _, err = solve_leg_ik(
                robot, x, leg, np.eye(3), targets[side], tol=1e-12, max_iter=100
            )
            if err > 1e-9:
                raise ValueError(f"standing pose: leg IK did not converge (error {err:.2e})")
        com = robot.com(x)
        x[0:2] += np.asarray(com_xy, float) - com[:2]
    for side, leg in legs.items():
        x, _, err = solve_leg_ik(robot, x, leg, np.eye(3), targets[side], tol=1e-12, max_iter=100)
        if err > 1e-9:
            raise ValueError(f"standing pose: leg IK did not converge (error {err:.2e})")
    return x


@dataclass
class WalkingSetup:
    """Everything the walking diagram is built from (pure data, no Drake systems)."""

    config: WalkConfig
    robot: RobotModel
    legs: dict
    schedule: GaitSchedule
    gait: pendulum.PeriodicGait
    planner: pendulum.FootPlacementPlanner
    reference: WalkingReference
    x0: np.ndarray
    z_c: float
    inertia: np.ndarray
    initial_plan: np.ndarray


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
    omega = pendulum.lipm_omega(z_c)

    def make_gait(x_mid):
        return pendulum.RampedGait(
            omega=omega, T=T, velocity=g.velocity, step_width=w, first_support=g.first_support,
            x0=x_mid, y_center=0.0, t0=schedule.start_time, ramp_steps=g.ramp_steps,
        )  # fmt: skip

    # Initial stance = the gait's double-support stance at t0: the stance foot of step 0 at
    # its command p_g(0), the other foot at p_g(-1) (step -1's pivot, half a ramped step back).
    gait0 = make_gait(0.0)
    ahead = float(gait0.sagittal(0)[2])
    behind = float(gait0._sagittal_any(-1)[2])
    p_R = np.array([ahead if first == RIGHT else behind, -0.5 * w, 0.0])
    p_L = np.array([ahead if first == LEFT else behind, 0.5 * w, 0.0])
    gait = make_gait(0.0)
    probe = WalkingReference(gait, schedule, np.zeros(3), z_c)
    rear, front = min(p_R[0], p_L[0]), max(p_R[0], p_L[0])
    # Start a little behind the joining point (less counter-movement), within reach of both
    # feet: at most 0.03 m behind the rear foot and 0.16 m behind the front one.
    x_start = max(probe.x1[0] - 0.2 * probe.v1[0] * probe.t_join, rear - 0.03, front - 0.16)
    x0 = standing_pose(robot, legs, p_R, p_L, com_xy=(x_start, 0.0))
    kin = robot.kinematics(x0)
    com0 = dynamics.center_of_mass(robot.tree, kin)
    planner = pendulum.FootPlacementPlanner(
        gait, poles=tuple(g.poles), max_step_length=g.max_step_length,
        lateral_width=(0.5 * w, 3.0 * w),
    )  # fmt: skip
    reference = WalkingReference(gait, schedule, com0, z_c)
    # Centroidal inertia at the standing pose: H's rotational block shifted to the COM.
    H = robot.mass_matrix(x0)
    r = com0 - x0[0:3]
    S = dynamics.skew(r)
    I_c = H[3:6, 3:6] + robot.total_mass * S @ S
    plan = np.zeros(PLAN_SIZE)
    plan[PLAN_STEP] = -1
    plan[PLAN_STANCE] = first
    plan[PLAN_P_STANCE] = p_R if first == RIGHT else p_L
    plan[PLAN_P_SWING0] = p_L if first == RIGHT else p_R
    plan[PLAN_P_LAND] = plan[PLAN_P_SWING0]
    plan[PLAN_COM0] = np.r_[com0, 0.0, 0.0, 0.0]
    return WalkingSetup(
        config, robot, legs, schedule, gait, planner, reference, x0, z_c, np.diag(I_c).copy(),
        plan,
    )  # fmt: skip


@dataclass
class WalkingDiagram:
    """The built diagram and handles to its parts."""

    diagram: Diagram
    setup: WalkingSetup
    plant: object
    planner: FootstepPlanner
    posture: PostureController
    legs: LegController
    loggers: dict
    meshcat: object = None
    visualization: object = None  # biped_drake.visualize.Visualization when meshcat is given
    verifier: DynamicsVerifier | None = None  # None when config.verify_every == 0


def make_plant(config: WalkConfig, robot: RobotModel):
    """Return the plant of config.plant: "impulse" (the paper's, default) or "drake" (SAP).

    Both have the same ports (input "joint_torque"; outputs "state", "foot_wrenches",
    "contact_impulses", "contact_active") and set_state(context, x, v).
    """
    from biped_drake.terrain import Flat

    c = config.contact
    if config.plant == "impulse":
        from biped_drake.plant import ImpulsePlant

        return ImpulsePlant(
            robot, time_step=config.time_step, terrain=Flat(), friction=c.friction,
            restitution=c.restitution, interior_point=c.interior_point,
        )  # fmt: skip
    if config.plant == "drake":
        from biped_drake.drake_plant import DrakePlant

        return DrakePlant(
            robot, time_step=config.time_step, friction=c.friction, restitution=c.restitution
        )
    raise ConfigError("plant", f"must be 'impulse' or 'drake', got {config.plant!r}")


def build_walking_diagram(
    config: WalkConfig, robot: RobotModel | None = None, meshcat=None
) -> WalkingDiagram:
    """Return the walking diagram built from config (and the robot, if already loaded)."""
    setup = make_setup(config, robot)
    robot = setup.robot
    p = config.posture
    builder = DiagramBuilder()
    plant = builder.AddSystem(make_plant(config, robot))
    plant.set_name("plant")
    planner = builder.AddSystem(
        FootstepPlanner(
            robot,
            setup.legs,
            setup.schedule,
            setup.planner,
            setup.initial_plan,
            disturbance_gain=config.gait.disturbance_gain,
        )  # fmt: skip
    )
    planner.set_name("footstep_planner")
    foot = robot.feet[0]
    qp = FootWrenchQP(
        mu=config.contact.friction * 0.9,  # a margin on the model's friction
        mu_yaw=p.yaw_friction,
        d_x=foot.half_length - p.zmp_margin,
        d_y=foot.half_width - p.zmp_margin,
        weights=p.weights,
        eps=p.eps,
    )
    gains = PostureGains(p.kp_com, p.kd_com, p.kp_att, p.kd_att)
    posture = builder.AddSystem(
        PostureController(
            robot,
            setup.legs,
            setup.schedule,
            setup.reference,
            qp,
            gains,
            setup.inertia,
            control_ticks=config.control_ticks,
        )  # fmt: skip
    )
    posture.set_name("posture_controller")
    theta_rest = setup.x0[12:].copy()
    legs = builder.AddSystem(
        LegController(
            robot,
            setup.legs,
            setup.schedule,
            theta_rest,
            config.gait.swing_height,
            control_ticks=config.control_ticks,
        )  # fmt: skip
    )
    legs.set_name("leg_controller")
    state = plant.GetOutputPort("state")
    builder.Connect(state, planner.GetInputPort("state"))
    builder.Connect(state, posture.GetInputPort("state"))
    builder.Connect(planner.GetOutputPort("plan"), posture.GetInputPort("plan"))
    builder.Connect(state, legs.GetInputPort("state"))
    builder.Connect(planner.GetOutputPort("plan"), legs.GetInputPort("plan"))
    builder.Connect(posture.GetOutputPort("foot_wrench_ref"), legs.GetInputPort("foot_wrench_ref"))
    builder.Connect(legs.GetOutputPort("joint_torque"), plant.get_input_port())
    period = config.time_step * config.control_ticks
    loggers = {
        "state": LogVectorOutput(state, builder, period),
        "foot_wrenches": LogVectorOutput(plant.GetOutputPort("foot_wrenches"), builder, period),
        "com_target": LogVectorOutput(posture.GetOutputPort("com_target"), builder, period),
        "wrench_ref": LogVectorOutput(posture.GetOutputPort("foot_wrench_ref"), builder, period),
        "plan": LogVectorOutput(planner.GetOutputPort("plan"), builder, period),
    }
    verifier = None
    if config.verify_every:
        # The MultibodyPlant check of the Newton-Euler H and b at the simulated states
        # (DESIGN: "a MultibodyPlant ... to verify the custom dynamics"), logged with the rest.
        verifier = builder.AddSystem(
            DynamicsVerifier(robot, config.time_step, every=config.verify_every)
        )
        verifier.set_name("dynamics_verifier")
        builder.Connect(state, verifier.GetInputPort("state"))
        loggers["dynamics_error"] = LogVectorOutput(
            verifier.GetOutputPort("relative_error"), builder, period
        )
    for name, lg in loggers.items():
        lg.set_name(f"log_{name}")
    viz = None
    if meshcat is not None:
        viz = add_visualization(
            builder, robot, state, meshcat,
            foot_wrench_port=plant.GetOutputPort("foot_wrenches"),
            com_ref_port=posture.GetOutputPort("com_target"),
            plan_port=planner.GetOutputPort("plan"),
        )  # fmt: skip
    diagram = builder.Build()
    diagram.set_name("biped_walking")
    return WalkingDiagram(
        diagram, setup, plant, planner, posture, legs, loggers, meshcat, viz, verifier
    )


DEBOUNCE_SAMPLES = 4  # contact blips shorter than this many samples are not phases


def debounce(codes: np.ndarray, min_run: int) -> np.ndarray:
    """Return codes with runs shorter than min_run samples replaced by the preceding code.

    The swing foot touches the ground ~2 ticks before its scheduled landing, then leaves it
    for a tick or two (a brief impact); such blips are not support phases.
    """
    out = codes.copy()
    start = 0
    for i in range(1, len(out) + 1):
        if i == len(out) or out[i] != out[start]:
            if i - start < min_run and start > 0:
                out[start:i] = out[start - 1]
            start = i
    return out


def fell(robot: RobotModel, x: np.ndarray, z_c: float) -> bool:
    """Return True if the COM dropped below 60 % of z_c or the body tilted over 45 deg."""
    com = robot.com(x)
    tilt = np.degrees(np.arccos(np.clip(x[3:12].reshape(3, 3)[2, 2], -1.0, 1.0)))
    return bool(com[2] < 0.6 * z_c or tilt > 45.0)


def run_walk(config: WalkConfig, out_dir=None, progress=None, wd: WalkingDiagram | None = None):
    """Simulate the walk; return (log dict of DESIGN's results folder, wall time [s])."""
    if wd is None:
        # Every walk with a results folder is recorded for the offline replay; --meshcat also
        # serves the live view on Drake's default port.
        record = config.meshcat or out_dir is not None
        meshcat = make_meshcat(port=None if config.meshcat else 0) if record else None
        wd = build_walking_diagram(config, meshcat=meshcat)
    setup = wd.setup
    robot = setup.robot
    simulator = Simulator(wd.diagram)
    context = simulator.get_mutable_context()
    plant_context = wd.plant.GetMyMutableContextFromRoot(context)
    wd.plant.set_state(plant_context, setup.x0, np.zeros(robot.num_velocities))
    nx = robot.num_positions

    viz = wd.visualization
    if viz is not None:
        viz.start_recording()  # before Initialize: the t = 0 frame is recorded too
    if config.meshcat:
        simulator.set_target_realtime_rate(1.0)
    simulator.Initialize()
    t_end = config.duration
    chunk = 0.1
    start = time.perf_counter()
    t = 0.0
    while t < t_end - 1e-12:
        t = min(t + chunk, t_end)
        simulator.AdvanceTo(t)
        if progress is not None:
            progress(context.get_time(), time.perf_counter() - start)
        s = wd.plant.GetOutputPort("state").Eval(plant_context)
        if fell(robot, s[:nx], setup.z_c):
            _log.warning("stopped at t = %.3f s: the robot fell", context.get_time())
            break
    wall = time.perf_counter() - start
    if viz is not None and out_dir is not None:
        from pathlib import Path

        viz.save_replay(Path(out_dir) / "replay.html")
    log = collect_log(wd, context)
    return log, wall


def collect_log(wd: WalkingDiagram, root_context) -> dict:
    """Return the log of DESIGN's results folder from the diagram's loggers."""
    setup = wd.setup
    robot = setup.robot
    nx, nv = robot.num_positions, robot.num_velocities
    logs = {k: lg.FindLog(root_context) for k, lg in wd.loggers.items()}
    t = logs["state"].sample_times()
    S = logs["state"].data().T
    X, V = S[:, :nx], S[:, nx : nx + nv]
    Wf = logs["foot_wrenches"].data().T
    T = len(t)
    com = np.empty((T, 3))
    com_ref = np.empty((T, 3))
    feet = {RIGHT: np.empty((T, 3)), LEFT: np.empty((T, 3))}
    yaw = {RIGHT: np.empty(T), LEFT: np.empty(T)}  # sole yaw about world z [rad]
    for i in range(T):
        kin = robot.kinematics(X[i])
        com[i] = dynamics.center_of_mass(robot.tree, kin)
        com_ref[i] = setup.reference.command(t[i])[0]
        for side, leg in setup.legs.items():
            R_WS, feet[side][i] = robot.foot_pose(kin, leg.foot)
            yaw[side][i] = np.arctan2(R_WS[1, 0], R_WS[0, 0])
    order = [f.name for f in robot.feet]
    iR = order.index(setup.legs[RIGHT].foot.name)
    iL = order.index(setup.legs[LEFT].foot.name)
    wR, wL = Wf[:, 6 * iR : 6 * iR + 6], Wf[:, 6 * iL : 6 * iL + 6]
    # ZMP on the ground plane z = 0 from the wrenches the plant applied (Fig. 8).
    f = wR[:, :3] + wL[:, :3]
    n_O = np.cross(feet[RIGHT], wR[:, :3]) + wR[:, 3:] + np.cross(feet[LEFT], wL[:, :3]) + wL[:, 3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        zmp = np.stack([-n_O[:, 1] / f[:, 2], n_O[:, 0] / f[:, 2], np.zeros(T)], axis=1)
    zmp[f[:, 2] < 1.0] = np.nan
    # Support from the contact the plant applied: a foot supports when it carries more than
    # 2 % of the weight (lighter touches, e.g. a toe leaving the ground, are not steps).
    threshold = 0.02 * robot.total_mass * 9.81
    loaded_R, loaded_L = wR[:, 2] > threshold, wL[:, 2] > threshold
    contact = np.select(
        [loaded_R & loaded_L, loaded_R, loaded_L], [DOUBLE, RIGHT, LEFT], default=NONE
    )
    support = debounce(contact, DEBOUNCE_SAMPLES)
    extra = {}
    if "dynamics_error" in logs:
        # [H, b relative error of the latest check, worst H, worst b so far] per sample
        extra["dynamics_error"] = logs["dynamics_error"].data().T
    return {
        "t": t,
        "x": X,
        "v": V,
        "com": com,
        "com_ref": com_ref,
        "com_target": logs["com_target"].data().T[:, :3],
        "zmp": zmp,
        "wrench_right": wR,
        "wrench_left": wL,
        "wrench_ref": logs["wrench_ref"].data().T,
        "foot_right": feet[RIGHT],
        "foot_left": feet[LEFT],
        "foot_yaw_right": yaw[RIGHT],
        "foot_yaw_left": yaw[LEFT],
        "support": support,
        "contact": contact,
        "plan": logs["plan"].data().T,
        **extra,
    }


__all__ = [
    "DOUBLE",
    "LEFT",
    "RIGHT",
    "WalkingDiagram",
    "WalkingSetup",
    "build_walking_diagram",
    "make_setup",
    "run_walk",
    "standing_pose",
]
