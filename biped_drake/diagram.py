"""The walking diagram: plant, footstep planner, posture controller, leg controller, loggers.

    ImpulsePlant --state--> FootstepPlanner --plan--> PostureController --foot_wrench_ref-->
         ^                          |                        |                       |
         |                          +--------plan----------> LegController <---------+
         +----------------------------- joint_torque -------------+

`build_walking_diagram(config)` wires it; `run_walk(config)` simulates it with Drake's
Simulator at the plant's fixed step and returns the log of DESIGN's results folder.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from biped_drake import dynamics, pendulum, rotation
from biped_drake.config import ConfigError, WalkConfig
from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT, GaitSchedule
from biped_drake.legs import Leg, find_legs, solve_leg_ik
from biped_drake.monitor import FallMonitor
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
    S = rotation.skew(r)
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
    monitor: FallMonitor | None = None  # ends the simulation at a fall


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
    # The fall watch (DESIGN "How a run ends"): checked every control period, it ends the
    # simulation at a fall; its signals are logged with the rest.
    monitor = builder.AddSystem(FallMonitor(robot, setup.z_c, period))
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
            plan_port=planner.GetOutputPort("plan"),
        )  # fmt: skip
    diagram = builder.Build()
    diagram.set_name("biped_walking")
    return WalkingDiagram(
        diagram, setup, plant, planner, posture, legs, loggers, meshcat, viz, verifier, monitor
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


EXIT_STATUS = {"completed": 0, "fell": 1, "stopped": 1, "interrupted": 130}


@dataclass
class WalkResult:
    """How a walking run ended (DESIGN "How a run ends") and what it recorded.

    outcome: "completed", "fell", "stopped" (a numerical or solver failure) or "interrupted";
    end_time [s]: the simulated time the log ends at; reason: one line (None if completed);
    log: DESIGN's log dict up to end_time; wall_time [s] of the simulation loop; metrics:
    `report.compute_metrics` of the log; files: the results folder's files written.
    """

    outcome: str
    end_time: float
    reason: str | None
    log: dict
    wall_time: float
    metrics: dict
    out_dir: Path | None = None
    files: dict = field(default_factory=dict)
    traceback: str | None = None  # the failure's traceback of a "stopped" run

    @property
    def exit_status(self) -> int:
        """Return the command's exit status: 0 completed, 1 fell or stopped, 130 interrupted."""
        return EXIT_STATUS[self.outcome]

    def summary(self) -> dict:
        """Return {"outcome", "end_time", "reason"} as written at the top of summary.json."""
        return {"outcome": self.outcome, "end_time": self.end_time, "reason": self.reason}


class _Interrupts:
    """Counts SIGINTs (Ctrl-C) received while a run is inside `_sigint_flag`."""

    def __init__(self):
        self.count = 0

    def is_set(self) -> bool:
        """Return True once a SIGINT was received."""
        return self.count > 0


@contextlib.contextmanager
def _sigint_flag():
    """Yield an `_Interrupts` counter of SIGINTs (Ctrl-C) while inside (main thread only).

    In the main thread SIGINT then no longer raises KeyboardInterrupt in the middle of a
    plant step: the run stops at the next chunk boundary with a consistent state and saves
    what it simulated. Elsewhere (a worker thread) the handler cannot be installed and a
    KeyboardInterrupt, if any, is caught by the run.
    """
    flag = _Interrupts()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        flag.count += 1

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


def _one_line(err: BaseException) -> str:
    """Return 'ExceptionType: first line of the message'."""
    text = str(err).strip()
    first = text.splitlines()[0] if text else ""
    return f"{type(err).__name__}: {first}" if first else type(err).__name__


def _simulate(simulator, t_end: float, period: float, progress, interrupted, start: float):
    """Advance to t_end in chunks; return (outcome, reason, traceback text or None).

    The chunks (~0.1 s of simulated time, between progress reports and interrupt checks)
    are whole multiples of the logging period, so an interrupted log ends where it stopped.
    """
    context = simulator.get_context()
    chunk = period * max(1, round(0.1 / period))
    n = 0
    t = 0.0
    while t < t_end - 1e-12:
        n += 1
        t = min(n * chunk, t_end)
        try:
            status = simulator.AdvanceTo(t)
        except KeyboardInterrupt:  # outside the main thread, or during the first step
            return "interrupted", None, None
        except Exception as err:  # a solver, linear-algebra or divergence failure
            return "stopped", _one_line(err), traceback.format_exc()
        if progress is not None:
            progress(context.get_time(), time.perf_counter() - start)
        if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
            message = status.message()
            return "fell", message.removeprefix("fell: "), None
        if interrupted.is_set():
            return "interrupted", None, None
    return "completed", None, None


def run_walk(
    config: WalkConfig,
    out_dir=None,
    progress=None,
    wd: WalkingDiagram | None = None,
    *,
    robot: RobotModel | None = None,
    figures: bool = True,
    overwrite: bool = False,
) -> WalkResult:
    """Simulate the walk; return its WalkResult (a fall or a failure is a result, not an error).

    out_dir: write the results folder there (log.npz, summary.json, config.yaml, replay.html
    and, with figures, the PNG figures) whatever the outcome; a folder that holds another
    run's results raises FileExistsError unless overwrite (its files are removed first).
    progress(t_sim, wall_elapsed) is called every 0.1 s of simulated time. Ctrl-C (SIGINT)
    ends the simulation: outcome "interrupted", and what was simulated is saved.
    """
    from biped_drake import report

    out = Path(out_dir) if out_dir is not None else None
    if out is not None and report.holds_results(out) and not overwrite:
        raise FileExistsError(f"{out} holds another run's results (pass overwrite=True)")
    if wd is None:
        # Every walk with a results folder is recorded for the offline replay; --meshcat also
        # serves the live view on Drake's default port.
        record = config.meshcat or out is not None
        meshcat = None
        if record:
            meshcat = make_meshcat(port=None if config.meshcat else 0, quiet=not config.meshcat)
        wd = build_walking_diagram(config, robot=robot, meshcat=meshcat)
    setup = wd.setup
    simulator = Simulator(wd.diagram)
    context = simulator.get_mutable_context()
    plant_context = wd.plant.GetMyMutableContextFromRoot(context)
    wd.plant.set_state(plant_context, setup.x0, np.zeros(setup.robot.num_velocities))

    viz = wd.visualization
    if viz is not None:
        viz.start_recording()  # before Initialize: the t = 0 frame is recorded too
    if config.meshcat:
        simulator.set_target_realtime_rate(1.0)
    with _sigint_flag() as interrupted:
        start = time.perf_counter()
        try:
            simulator.Initialize()
            outcome, reason, tb = _simulate(
                simulator, config.duration, config.control_period, progress, interrupted, start
            )
        except Exception as err:  # an initialization event failed
            outcome, reason, tb = "stopped", _one_line(err), traceback.format_exc()
        wall = max(time.perf_counter() - start, 1e-9)
        log = collect_log(wd, context)
        end = float(log["t"][-1])
        if outcome == "stopped":
            reason = f"{reason} (log ends at t = {end:.3f} s)"
        elif outcome == "interrupted":
            reason = f"interrupted at t = {end:.3f} s"
        metrics = report.compute_metrics(log, wall)
        result = WalkResult(outcome, end, reason, log, wall, metrics, out, traceback=tb)
        if out is not None:
            write_run(
                result, config, robot=setup.robot, visualization=wd.visualization,
                figures=figures, overwrite=overwrite, interrupts=interrupted,
            )  # fmt: skip
    if outcome != "completed":
        _log.info("walk %s at t = %.3f s: %s", outcome, end, reason)
    return result


def write_run(
    result: WalkResult,
    config,
    *,
    robot: RobotModel | None = None,
    visualization=None,
    figures: bool = True,
    overwrite: bool = False,
    interrupts: _Interrupts | None = None,
) -> dict:
    """Write result's results folder (result.out_dir); return {file name: Path}.

    Always log.npz, summary.json (outcome, end time, reason, config, metrics) and
    config.yaml (for a WalkConfig); traceback.txt for a failure; replay.html when given the
    run's visualization; the figures (snapshots.png given the robot) when asked. overwrite:
    first remove a previous run's files from the folder. A SIGINT counted by interrupts
    while writing stops after the summary, which then says "interrupted".
    """
    from biped_drake import report

    out = result.out_dir
    if out is None:
        raise ValueError("result.out_dir is None: no results folder to write")
    stop = interrupts if interrupts is not None else _Interrupts()
    before = stop.count  # SIGINTs that ended the simulation; a new one stops the writing
    out.mkdir(parents=True, exist_ok=True)
    if overwrite:
        report.clear_results(out)
    files = report.write_results(out, result.log, result.metrics, config, result.summary())
    if result.traceback:
        files["traceback.txt"] = out / "traceback.txt"
        files["traceback.txt"].write_text(result.traceback)
    steps = []
    if visualization is not None:
        steps.append(lambda: visualization.save_replay(out / "replay.html"))
    if figures:
        steps.append(lambda: report.write_figures(result.log, out, robot))
    for write in steps:
        if stop.count > before:
            break
        written = write()
        for path in written if isinstance(written, list) else [written]:
            files[Path(path).name] = Path(path)
    if stop.count > before:
        # Ctrl-C while writing: the figures (or the replay) are missing; say so.
        ended = f"{result.outcome} at t = {result.end_time:.3f} s"
        if result.outcome == "interrupted":
            ended = f"was {result.reason}"
        result.reason = f"interrupted while writing the results (the simulation {ended})"
        result.outcome = "interrupted"
        files.update(
            report.write_results(out, result.log, result.metrics, config, result.summary())
        )
    result.files = files
    return files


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
    if "fall_signals" in logs:  # the FallMonitor's [tilt deg, COM height m, clearance m]
        F = logs["fall_signals"].data().T
        extra.update(tilt=F[:, 0], com_height=F[:, 1], body_clearance=F[:, 2])
        extra["com_height_nominal"] = np.array(setup.z_c)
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
    "EXIT_STATUS",
    "LEFT",
    "RIGHT",
    "WalkResult",
    "WalkingDiagram",
    "WalkingSetup",
    "build_walking_diagram",
    "make_setup",
    "run_walk",
    "standing_pose",
    "write_run",
]
