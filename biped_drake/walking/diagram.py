"""The walking diagram: plant, footstep planner, posture controller, leg controller, loggers.

    plant --state--> FootstepPlanner --plan--> PostureController --foot_wrench_ref-->
      ^                     |                        |                      |
      |                     +--------plan----------> LegController <--------+
      +------------------------------ joint_torque ------------+
    plant --state--> FallMonitor (ends the run at a fall), DynamicsVerifier, loggers, Meshcat

`build_walking_diagram(config)` only wires (the parts come from `walking.setup`);
`make_plant(config, robot)` builds the plant of ``config.plant``.

Imports: pydrake.systems, biped_drake (config, control, model, sim, viz, walking).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from biped_drake.config import ConfigError, WalkConfig
from biped_drake.control.arm_swing import ArmSwing
from biped_drake.control.foot_wrench_qp import FootWrenchQP
from biped_drake.control.footholds import surface_frame
from biped_drake.control.ground_estimate import GroundEstimate
from biped_drake.control.plan import StepClock
from biped_drake.control.posture import PostureGains
from biped_drake.control.steering import SteeredGait
from biped_drake.control.step_adjust import StepLimits
from biped_drake.control.step_mpc import StepPlacement
from biped_drake.control.step_timing import StepTiming
from biped_drake.model.robot import RobotModel
from biped_drake.sim.disturbances import PushSource
from biped_drake.sim.verify import DynamicsVerifier
from biped_drake.viz.meshcat import add_visualization
from biped_drake.walking.controllers import LegController, PostureController
from biped_drake.walking.monitor import FallMonitor
from biped_drake.walking.planner import FootstepPlanner, StepAdjustment, Touchdown
from biped_drake.walking.setup import WalkingSetup, make_setup, min_step_width

__all__ = ["WalkingDiagram", "build_walking_diagram", "make_plant"]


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
    visualization: object = None  # biped_drake.viz.meshcat.Visualization when meshcat is given
    verifier: DynamicsVerifier | None = None  # None when config.verify_every == 0
    monitor: FallMonitor | None = None  # ends the simulation at a fall
    terrain: object = None  # the world's biped_drake.model.terrain.Terrain


def make_plant(config: WalkConfig, robot: RobotModel, terrain=None, initial_configuration=None):
    """Return the plant of config.plant: "impulse" (the paper's, default) or "drake" (SAP).

    Both have the same ports (inputs "joint_torque", "external_force"; outputs "state",
    "foot_wrenches", "contact_impulses", "contact_active") and set_state(context, x, v), on
    the world of config.terrain (or the given Terrain); the external force acts on the
    pushes' body (default the base); its default state is initial_configuration at rest.
    """
    c = config.contact
    terrain = config.terrain_model() if terrain is None else terrain
    body = config.pushes[0].body if config.pushes and config.pushes[0].body else None
    if config.plant == "impulse":
        from biped_drake.sim.impulse_plant import ImpulsePlant

        return ImpulsePlant(
            robot, time_step=config.time_step, terrain=terrain, friction=c.friction,
            restitution=c.restitution, interior_point=c.interior_point, external_body=body,
            initial_configuration=initial_configuration,
        )  # fmt: skip
    if config.plant == "drake":
        from biped_drake.sim.drake_plant import DrakePlant

        return DrakePlant(
            robot, time_step=config.time_step, friction=c.friction, restitution=c.restitution,
            terrain=terrain, external_body=body, initial_configuration=initial_configuration,
        )  # fmt: skip
    raise ConfigError("plant", f"must be 'impulse' or 'drake', got {config.plant!r}")


def _step_adjustment(config: WalkConfig, setup: WalkingSetup) -> StepAdjustment | None:
    """Return the planner's step adjustment of config.gait.adaptation (None: off).

    The swing foot's reach: the DIPM planner's step length, and sideways from the stance
    foot between the soles' width + 1 cm (`walking.setup.min_step_width`: the soles never
    meet) and three step widths; its speed config.gait.max_foot_speed; the lateral landing
    at each step's start from the placement QP over config.gait.lateral_horizon steps
    (`control.step_mpc`; 0: Eq 39, clamped by the reach), with its ankle strategy: each
    step's pivot up to config.gait.cop_offset from the stance sole's centre.
    """
    g = config.gait
    if not g.adaptation:
        return None
    planner = setup.planner
    lateral = (min_step_width(setup.legs, g.step_width), planner.lateral_width[1])
    limits = StepLimits(planner.max_step_length, lateral, g.max_foot_speed)
    placement = None
    if g.lateral_horizon:
        half = min(leg.foot.half_width for leg in setup.legs.values())
        if g.cop_offset >= half:
            raise ConfigError(
                "gait.cop_offset",
                f"{g.cop_offset:g} m puts the pivot outside the sole (half width {half:g} m)",
            )
        placement = StepPlacement(
            planner, g.lateral_horizon, lateral_width=lateral, cop_limit=g.cop_offset
        )
    sagittal = None
    if g.lateral_horizon and g.sagittal_cop_offset > 0.0:
        half = min(leg.foot.half_length for leg in setup.legs.values())
        if g.sagittal_cop_offset >= half:
            raise ConfigError(
                "gait.sagittal_cop_offset",
                f"{g.sagittal_cop_offset:g} m puts the pivot outside the sole (half length "
                f"{half:g} m)",
            )
        sagittal = StepPlacement(
            planner, g.lateral_horizon, cop_limit=g.sagittal_cop_offset, plane=0
        )
    return StepAdjustment(
        setup.reference, limits, config.control_ticks, g.adjust_deadband, placement, sagittal,
        g.adjust_filter, g.known_terrain_freeze,
    )  # fmt: skip


TOUCHDOWN_CONFIRM = 0.004  # [s] an early contact must load the swing sole this long


def _touchdown(config: WalkConfig, setup: WalkingSetup) -> Touchdown | None:
    """Return the planner's touchdown by contact of config.gait.touchdown (None: by time)."""
    g, s = config.gait, setup.schedule
    if g.touchdown != "contact":
        return None
    swing = s.step_ticks - s.ds_ticks
    return Touchdown(
        force=g.touchdown_force,
        earliest_ticks=s.ds_ticks + int(math.ceil(g.earliest_touchdown * swing)),
        max_late_ticks=int(round(g.max_swing_extension / s.time_step)),
        extension_speed=g.extension_speed,
        swing_height=g.swing_height,
        early_height=g.early_touchdown_height,
        confirm_ticks=max(1, int(round(TOUCHDOWN_CONFIRM / s.time_step))),
        touch_force=g.touch_force or math.inf,  # 0: off (the touchdown force)
    )


def _ground_estimate(config: WalkConfig, setup: WalkingSetup) -> GroundEstimate | None:
    """Return the planner's ground estimate of config.gait.ground_estimate (None: off, or
    the terrain is known)."""
    g = config.gait
    if not g.ground_estimate or setup.terrain is not None:
        return None
    return GroundEstimate(
        math.radians(g.ground_min_tilt), math.radians(g.ground_max_tilt),
        math.radians(g.ground_agree), g.ground_settled_rate,
    )  # fmt: skip


# [s] a change of the step timing leaves at least this long to the touchdown
MIN_REMAINING = 0.02


def _step_timing(config: WalkConfig, setup: WalkingSetup) -> StepTiming | None:
    """Return the planner's step timing adaptation of config.gait.step_timing (None: off):
    swings from gait.min_swing to the nominal swing plus gait.max_swing_stretch, their ends
    searched every control period."""
    g, s = config.gait, setup.schedule
    if not g.step_timing:
        return None
    lo, rest, stretch = (
        round(x / s.time_step) for x in (g.min_swing, MIN_REMAINING, g.max_swing_stretch)
    )
    swing = s.step_ticks - s.ds_ticks
    return StepTiming(max(lo, 1), swing + stretch, max(rest, 1), config.control_ticks,
                      g.timing_weight)  # fmt: skip


def _planned_footholds(config: WalkConfig, setup: WalkingSetup):
    """Return (positions (K, 3) [m], orientations (K, 3, 3)) of the commanded footholds
    of a planned walk (steered, or over known terrain) whose steps start within the run
    (None for the paper's walk)."""
    gait = setup.gait
    if not isinstance(gait, SteeredGait):
        return None
    s = setup.schedule
    K = max(int((config.duration - s.start_time) / s.step_period) + 2, 0)
    stands = [gait.stand(k) for k in range(K)]
    P = np.array([p for p, _ in stands]).reshape(-1, 3)
    R = [surface_frame(n, gait.foot_yaw(k)) for k, (_, n) in enumerate(stands)]
    return P, np.array(R).reshape(-1, 3, 3)


def _add_controllers(builder, config: WalkConfig, setup: WalkingSetup):
    """Add the footstep planner, posture controller and leg controller; return them."""
    robot, p = setup.robot, config.posture
    touchdown, timing = _touchdown(config, setup), _step_timing(config, setup)
    ground = _ground_estimate(config, setup)
    by_time = touchdown is None
    clock = StepClock(setup.schedule, by_time) if timing is not None or not by_time else None
    planner = builder.AddSystem(
        FootstepPlanner(
            robot,
            setup.legs,
            setup.schedule,
            setup.planner,
            setup.initial_plan,
            disturbance_gain=config.gait.disturbance_gain,
            adjustment=_step_adjustment(config, setup),
            touchdown=touchdown,
            terrain=setup.terrain,
            cop_limit=config.gait.cop_offset,
            timing=timing,
            ground=ground,
        )  # fmt: skip
    )
    planner.set_name("footstep_planner")
    foot = robot.feet[0]
    box, double_box = p.contact_box(foot.half_length, foot.half_width, setup.terrain is not None)
    qp = FootWrenchQP(
        mu=config.contact.friction * p.friction_margin,
        mu_yaw=p.yaw_friction,
        d_x=box[0],
        d_y=box[1],
        weights=p.weights,
        eps=p.eps,
        double_support_box=double_box,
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
            clock=clock,
            push_yield=p.push_yield,
            hip_weight=p.hip_weight,
        )  # fmt: skip
    )
    posture.set_name("posture_controller")
    legs = builder.AddSystem(
        LegController(
            robot,
            setup.legs,
            setup.schedule,
            setup.x0[12:].copy(),
            config.gait.swing_height,
            control_ticks=config.control_ticks,
            arm_swing=ArmSwing(robot, setup.legs, setup.x0) if config.gait.arm_swing else None,
            clock=clock,
            extension_speed=touchdown.extension_speed if touchdown is not None else 0.0,
            terrain=setup.terrain,
            ground_estimate=ground is not None,
        )  # fmt: skip
    )
    legs.set_name("leg_controller")
    return planner, posture, legs


def _connect_loop(builder, plant, planner, posture, legs) -> None:
    """Wire the control loop: plant state -> planner, posture, legs -> joint torque."""
    state = plant.GetOutputPort("state")
    builder.Connect(state, planner.GetInputPort("state"))
    builder.Connect(state, posture.GetInputPort("state"))
    builder.Connect(planner.GetOutputPort("plan"), posture.GetInputPort("plan"))
    builder.Connect(state, legs.GetInputPort("state"))
    builder.Connect(planner.GetOutputPort("plan"), legs.GetInputPort("plan"))
    builder.Connect(posture.GetOutputPort("foot_wrench_ref"), legs.GetInputPort("foot_wrench_ref"))
    builder.Connect(legs.GetOutputPort("joint_torque"), plant.GetInputPort("joint_torque"))
    if planner.touchdown is not None:  # the soles' force sensors
        builder.Connect(plant.GetOutputPort("foot_wrenches"), planner.GetInputPort("foot_wrenches"))


def build_walking_diagram(
    config: WalkConfig, robot: RobotModel | None = None, meshcat=None
) -> WalkingDiagram:
    """Return the walking diagram built from config (and the robot, if already loaded)."""
    setup = make_setup(config, robot)
    robot = setup.robot
    terrain = config.terrain_model()
    builder = DiagramBuilder()
    plant = builder.AddSystem(make_plant(config, robot, terrain, setup.x0))
    plant.set_name("plant")
    planner, posture, legs = _add_controllers(builder, config, setup)
    _connect_loop(builder, plant, planner, posture, legs)
    state = plant.GetOutputPort("state")
    period = config.control_period
    loggers = {
        "state": LogVectorOutput(state, builder, period),
        "foot_wrenches": LogVectorOutput(plant.GetOutputPort("foot_wrenches"), builder, period),
        "com_target": LogVectorOutput(posture.GetOutputPort("com_target"), builder, period),
        "wrench_ref": LogVectorOutput(posture.GetOutputPort("foot_wrench_ref"), builder, period),
        "plan": LogVectorOutput(planner.GetOutputPort("plan"), builder, period),
    }
    push_port = None
    if config.pushes:  # the disturbances (DESIGN "Disturbances and terrain"), logged
        pushes = builder.AddSystem(PushSource([p.push() for p in config.pushes]))
        pushes.set_name("pushes")
        push_port = pushes.GetOutputPort("external_force")
        builder.Connect(push_port, plant.GetInputPort("external_force"))
        loggers["external_force"] = LogVectorOutput(push_port, builder, period)
    # The fall watch (DESIGN "How a run ends"): checked every control period, it ends the
    # simulation at a fall; its signals are logged with the rest.
    monitor = builder.AddSystem(FallMonitor(robot, setup.z_c, period, terrain))
    monitor.set_name("fall_monitor")
    builder.Connect(state, monitor.GetInputPort("state"))
    loggers["fall_signals"] = LogVectorOutput(
        monitor.GetOutputPort("fall_signals"), builder, period
    )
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
            plan_port=planner.GetOutputPort("plan"), external_force_port=push_port,
            external_link=robot.link_index(plant.external_body), terrain=terrain,
            footholds=_planned_footholds(config, setup),
        )  # fmt: skip
    diagram = builder.Build()
    diagram.set_name("biped_walking")
    return WalkingDiagram(
        diagram,
        setup,
        plant,
        planner,
        posture,
        legs,
        loggers,
        meshcat,
        viz,
        verifier,
        monitor,
        terrain,
    )
