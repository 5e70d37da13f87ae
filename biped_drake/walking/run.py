"""Running a walk: the simulation loop, how it ends, the log and the results folder.

`run_walk(config, out_dir)` simulates the walking diagram with Drake's Simulator at the
plant's fixed step and returns a `WalkResult` (DESIGN "How a run ends"): "completed", "fell"
(the FallMonitor ended the simulation), "stopped" (a numerical or solver failure raised
inside the simulation, with its reason) or "interrupted" (SIGINT); in every case the log up to
the end and, with an out_dir, the whole results folder (`write_run`). `collect_log` turns the
diagram's loggers into DESIGN's log dict (ZMP from the wrenches the plant applied).

Imports: numpy, pydrake.systems.analysis, biped_drake (config, report, viz, walking).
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

from biped_drake.config import WalkConfig
from biped_drake.gait import DOUBLE, LEFT, NONE, RIGHT
from biped_drake.model import dynamics
from biped_drake.model.dynamics import GRAVITY
from biped_drake.model.robot import RobotModel
from biped_drake.report.figures import FigureWorkers
from biped_drake.report.metrics import SUPPORT_LOAD, sole_cop, zmp
from biped_drake.viz.meshcat import make_meshcat
from biped_drake.walking.diagram import WalkingDiagram, build_walking_diagram

_log = logging.getLogger(__name__)

__all__ = ["EXIT_STATUS", "WalkResult", "collect_log", "debounce", "run_walk", "write_run"]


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
    # The figure workers start now: they import matplotlib on another core during the walk.
    workers = FigureWorkers() if out is not None and figures else None
    try:
        return _run(config, out, progress, wd, robot, figures, overwrite, workers)
    finally:
        if workers is not None:
            workers.close()


def _run(config, out, progress, wd, robot, figures, overwrite, workers) -> WalkResult:
    """run_walk's body (its figure workers started, or None)."""
    from biped_drake import report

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
                figure_workers=workers,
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
    figure_workers=None,
) -> dict:
    """Write result's results folder (result.out_dir); return {file name: Path}.

    Always log.npz, summary.json (outcome, end time, reason, config, metrics) and
    config.yaml (for a WalkConfig); traceback.txt for a failure; replay.html when given the
    run's visualization; the figures (snapshots.png given the robot) when asked. overwrite:
    first remove a previous run's files from the folder. A SIGINT counted by interrupts
    while writing stops after the summary, which then says "interrupted". figure_workers:
    started `report.figures.FigureWorkers` to draw the figures (default: forked here).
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
        known = config.known_terrain() if hasattr(config, "known_terrain") else None
        steps.append(
            lambda: report.write_figures(
                result.log, out, robot, workers=figure_workers, terrain=known
            )
        )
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


def _ground_under_feet(terrain, P, W):
    """Return the ZMP plane height [m] per sample: 0.0 on flat ground (or none given), else
    the normal-force weighted terrain height under the sole centers P (T, nf, 3)."""
    from biped_drake.model.terrain import Flat

    if terrain is None or (isinstance(terrain, Flat) and terrain.height0 == 0.0):
        return 0.0
    z = terrain.height(P[..., :2])  # (T, nf)
    fz = np.maximum(W[..., 2], 0.0)
    total = fz.sum(axis=-1)
    return np.where(total > 0.0, (fz * z).sum(axis=-1) / np.where(total > 0, total, 1.0), 0.0)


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
    com_ref = setup.reference.commands(t)[0]
    feet = {RIGHT: np.empty((T, 3)), LEFT: np.empty((T, 3))}
    yaw = {RIGHT: np.empty(T), LEFT: np.empty(T)}  # sole yaw about world z [rad]
    R_feet = {RIGHT: np.empty((T, 3, 3)), LEFT: np.empty((T, 3, 3))}  # R_WS
    for i in range(T):
        kin = robot.kinematics(X[i])
        com[i] = dynamics.center_of_mass(robot.tree, kin)
        for side, leg in setup.legs.items():
            R_WS, feet[side][i] = robot.foot_pose(kin, leg.foot)
            R_feet[side][i] = R_WS
            yaw[side][i] = np.arctan2(R_WS[1, 0], R_WS[0, 0])
    order = [f.name for f in robot.feet]
    iR = order.index(setup.legs[RIGHT].foot.name)
    iL = order.index(setup.legs[LEFT].foot.name)
    wR, wL = Wf[:, 6 * iR : 6 * iR + 6], Wf[:, 6 * iL : 6 * iL + 6]
    # Support from the contact the plant applied: a foot supports when it carries more than
    # SUPPORT_LOAD (2 %) of the weight (lighter touches, e.g. a toe leaving, are not steps).
    threshold = SUPPORT_LOAD * robot.total_mass * GRAVITY
    loaded_R, loaded_L = wR[:, 2] > threshold, wL[:, 2] > threshold
    # ZMP from the wrenches the plant applied (Fig. 8), on the ground plane under the feet:
    # z = 0 on flat ground, else the normal-force weighted terrain height at the soles.
    P, W = np.stack([feet[RIGHT], feet[LEFT]], axis=1), np.stack([wR, wL], axis=1)
    height = _ground_under_feet(wd.terrain, P, W)
    zmp_W = zmp(P, W, height)
    contact = np.select(
        [loaded_R & loaded_L, loaded_R, loaded_L], [DOUBLE, RIGHT, LEFT], default=NONE
    )
    support = debounce(contact, DEBOUNCE_SAMPLES)
    extra = {"external_force": np.zeros((T, 6))}  # [torque, force] pushes (W), zero: none
    if "external_force" in logs:
        extra["external_force"] = logs["external_force"].data().T
    if "fall_signals" in logs:  # the FallMonitor's [tilt deg, COM height m, clearance m,
        F = logs["fall_signals"].data().T  # feet's penetration m]
        extra.update(tilt=F[:, 0], com_height=F[:, 1], body_clearance=F[:, 2])
        extra["foot_penetration"] = F[:, 3]
        extra["com_height_nominal"] = np.array(setup.z_c)
    heading = setup.reference.headings(t)
    if heading is not None:  # a steered walk: the commanded heading [rad] (control.steering)
        extra["heading_ref"] = heading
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
        "zmp": zmp_W,
        "wrench_right": wR,
        "wrench_left": wL,
        "wrench_ref": logs["wrench_ref"].data().T,
        "foot_right": feet[RIGHT],
        "foot_left": feet[LEFT],
        "foot_yaw_right": yaw[RIGHT],
        "foot_yaw_left": yaw[LEFT],
        "cop_right": sole_cop(R_feet[RIGHT], wR),  # in each sole's frame [m]
        "cop_left": sole_cop(R_feet[LEFT], wL),
        "support": support,
        "contact": contact,
        "plan": logs["plan"].data().T,
        **extra,
    }
