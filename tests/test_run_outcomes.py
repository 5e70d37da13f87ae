"""How a run ends (issue 10, DESIGN "How a run ends"): falls, failures, interrupts, bad input.

Every walk below is real (ImpulsePlant, the paper's controller). The configurations that
make the robot fall were found by users (the issue's list); each must end as a recorded
outcome — exit status 1, summary.json with outcome and end time, a log that ends there,
the figures and replay — never a traceback.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from biped_drake import cli, model_path, report
from biped_drake.config import WalkConfig
from biped_drake.model.legs import standing_pose
from biped_drake.model.robot import RobotModel
from biped_drake.sim.divergence import SimulationDiverged
from biped_drake.sim.impulse_plant import ImpulsePlant
from biped_drake.sim.joint_pd import add_joint_pd
from biped_drake.walking import run as diagram
from biped_drake.walking.diagram import build_walking_diagram
from biped_drake.walking.monitor import FallMonitor
from biped_drake.walking.setup import make_setup

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "diagrams" / "walk.py"


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_file(model_path("biped20.urdf"))


def _yaml(tmp_path, text, name="c.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


# --- falls are results -------------------------------------------------------------------------

FALLS = [  # (id, argv builder, latest fall time [s] seen + margin)
    ("start_time_0", lambda d: ["--config", _yaml(d, "gait: {start_time: 0.0}\n")], 2.0),
    ("friction_0.01", lambda d: ["--config", _yaml(d, "contact: {friction: 0.01}\n")], 2.0),
    # pushes 10-16x the smallest that topples (README's push map): falls within 0.3 s. (A
    # command out of range, e.g. 0.6 m/s, also fails, but chaotically: as a fall at 2.7-3.3
    # s or as joint speeds that diverge, depending on rounding; not a reliable case here.)
    ("push_lateral_20Ns", lambda d: ["--push", "1.0,0,-200,0,0.1"], 2.0),
    ("push_sagittal_15Ns", lambda d: ["--push", "1.0,150,0,0,0.1"], 2.0),
]


@pytest.mark.slow
@pytest.mark.parametrize(("argv", "duration"), [f[1:] for f in FALLS], ids=[f[0] for f in FALLS])
def test_falling_configurations_end_as_a_fall(tmp_path, capsys, argv, duration):
    """A config that makes the robot fall: exit 1, outcome "fell" with its time and reason,
    the log ends there, the results folder is complete, one line says so, no traceback."""
    out = tmp_path / "r"
    status = cli.walk_main([*argv(tmp_path), "--duration", str(duration), "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 1, err
    summary = _summary(out)
    assert summary["outcome"] == "fell" and summary["metrics"]["fell"] is True
    end = summary["end_time"]
    reasons = ("body tilt", "COM height", "the feet collide")
    assert 0.0 < end < duration and summary["reason"].startswith(reasons)
    with np.load(out / "log.npz") as log:
        assert log["t"][-1] == end  # the log ends at the fall
        # the fall is the first sample the one definition flags (checked every control period)
        fallen = report.fall_mask(
            log["tilt"], log["com_height"], log["body_clearance"], log["com_height_nominal"],
            log["foot_penetration"],
        )  # fmt: skip
        assert fallen[-1] and not fallen[:-1].any()
        assert np.all(np.isfinite(log["x"])) and np.all(np.isfinite(log["v"]))
    names = {p.name for p in out.iterdir()}
    assert {"config.yaml", "replay.html", "snapshots.png", *report.FIGURES} <= names
    assert f"walk: the robot fell at t = {end:.3f} s" in err
    assert "Traceback" not in err and "Meshcat listening" not in err


def test_time_step_outside_the_walkable_range_is_refused(tmp_path, capsys):
    """time_step 0.01 s (the walk diverges above 2 ms): exit 2 with one line saying why."""
    argv = ["--config", _yaml(tmp_path, "time_step: 0.01\n"), "--out", str(tmp_path / "r")]
    status = cli.walk_main(argv, run_walk=_never)
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1
    assert "time_step: must be in (0, 0.002] s, got 0.01" in err and "diverges" in err


def _never(*args, **kwargs):
    raise AssertionError("run_walk called despite bad input")


def test_solver_failure_is_a_stopped_result(tmp_path, monkeypatch):
    """A failure raised inside the simulation (here: the plant's contact solve after 0.3 s)
    ends the run as "stopped" with its reason and time, the log up to there and the
    traceback in traceback.txt; exit status 1."""
    config = WalkConfig(duration=1.0, verify_every=0)
    wd = build_walking_diagram(config)
    real = wd.plant._flat_step  # every contact step's solve on flat ground
    calls = {"n": 0}

    def failing(*args):
        calls["n"] += 1
        if calls["n"] > 300:
            raise np.linalg.LinAlgError("Singular matrix (injected)")
        return real(*args)

    monkeypatch.setattr(wd.plant, "_flat_step", failing)
    result = diagram.run_walk(config, tmp_path / "r", wd=wd, figures=False)
    assert result.outcome == "stopped" and result.exit_status == 1
    assert "ImpulsePlant: contact solve failed" in result.reason
    assert "Singular matrix (injected)" in result.reason
    assert 0.2 < result.end_time < 0.4 and result.log["t"][-1] == result.end_time
    summary = _summary(tmp_path / "r")
    assert summary["outcome"] == "stopped" and summary["end_time"] == result.end_time
    assert "LinAlgError" in (tmp_path / "r" / "traceback.txt").read_text()


def test_fall_monitor_ends_a_collapse(robot):
    """A biped without torques collapses: the FallMonitor stops the simulation at the first
    control period where the one definition of a fall holds, and says why."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=2.0**-10))
    setup = make_setup(WalkConfig(), robot)
    period = 4 * 2.0**-10
    monitor = builder.AddSystem(FallMonitor(robot, setup.z_c, period))
    builder.Connect(plant.GetOutputPort("state"), monitor.GetInputPort("state"))
    sim = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.set_state(context, setup.x0, np.zeros(robot.num_velocities))
    status = sim.AdvanceTo(3.0)
    assert status.reason() == status.ReturnReason.kReachedTerminationCondition
    assert status.message().startswith("fell: ")
    t = status.return_time()
    assert 0.1 < t < 3.0 and abs(t / period - round(t / period)) < 1e-9
    x = plant.get_state(context)[0]
    tilt, height, clearance, _, feet = monitor.signals(x)
    assert report.fall_mask(tilt, height, clearance, setup.z_c, feet)


def test_feet_interpenetrating_is_a_fall(robot):
    """The feet's collision boxes (0.2 x 0.1 x 0.05 m) placed 0.05 m apart side by side
    interpenetrate by 0.05 m (the closed form: their widths overlap by half); the monitor's
    signal says so and the one definition of a fall calls it the feet colliding. The
    standing pose's feet (0.12 m apart) are clear of each other."""
    setup = make_setup(WalkConfig(), robot)
    assert robot.foot_penetration(robot.kinematics(setup.x0)) == 0.0
    legs = setup.legs
    x = standing_pose(robot, legs, [0.0, -0.025, 0.0], [0.0, 0.025, 0.0])
    monitor = FallMonitor(robot, setup.z_c, 4 * 2.0**-10)
    tilt, height, clearance, _, feet = monitor.signals(x)
    assert feet == pytest.approx(0.05, abs=1e-9)  # the pose's IK tolerance
    assert report.fall_mask(tilt, height, clearance, setup.z_c, feet)
    reason = report.fall_reason(tilt, height, clearance, setup.z_c, "", feet)
    assert reason.startswith("the feet collide (50.0 mm")
    assert not report.fall_mask(tilt, height, clearance, setup.z_c, 0.005)  # a 5 mm scuff


def test_body_clearance_sees_a_link_on_the_ground(robot):
    """A robot lying on its side has a non-foot link at the ground (clearance <= 0); standing
    on its soles, every non-foot link is clear of it."""
    setup = make_setup(WalkConfig(), robot)
    kin = robot.kinematics(setup.x0)
    clearance, _ = robot.body_clearance(kin)
    assert 0.005 < clearance < 0.1  # the ankle/shin probes, ~1.5 cm above the ground
    x = robot.neutral_configuration(p_B=[0.0, 0.0, 0.05])
    R = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # on its right side
    x[3:12] = R.ravel()
    clearance, link = robot.body_clearance(robot.kinematics(x))
    assert clearance < 0.0 and link


# --- interrupts ----------------------------------------------------------------------------------


def _sigint_after_progress(args, cwd, wait_for="[walk] t =   2.", timeout=240):
    """Start the walk script, send SIGINT once stderr shows wait_for; return (rc, stdout, err)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, str(WALK), *args], cwd=cwd, env=env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    err_lines = []
    deadline = time.monotonic() + timeout
    for line in proc.stderr:
        err_lines.append(line)
        if wait_for in line:
            proc.send_signal(signal.SIGINT)
            break
        assert time.monotonic() < deadline, "".join(err_lines)
    out, rest = proc.communicate(timeout=timeout)
    return proc.returncode, out, "".join(err_lines) + rest


@pytest.mark.slow
def test_sigint_saves_the_run_and_moves_latest(tmp_path):
    """A real SIGINT 2 s into a walk: exit 130, "interrupted at t = ...", the log up to there
    with figures and replay, and results/latest moved to this finished folder."""
    # an earlier finished run that results/latest points at
    first = tmp_path / "results" / "first"
    first.mkdir(parents=True)
    (first / "summary.json").write_text("{}")
    (tmp_path / "results" / "latest").symlink_to("first", target_is_directory=True)
    rc, out, err = _sigint_after_progress(["--duration", "10"], tmp_path)
    assert rc == 130, err
    assert "Traceback" not in err, err
    assert "walk.py: interrupted at t = " in err
    latest = tmp_path / "results" / "latest"
    run = latest.resolve()
    assert run.name != "first" and run.parent == (tmp_path / "results").resolve()
    summary = _summary(run)
    assert summary["outcome"] == "interrupted" and 2.0 <= summary["end_time"] < 10.0
    assert summary["reason"] == f"interrupted at t = {summary['end_time']:.3f} s"
    with np.load(run / "log.npz") as log:
        assert abs(log["t"][-1] - summary["end_time"]) < 0.01
    assert {"replay.html", "zmp.png", "com.png"} <= {p.name for p in run.iterdir()}


def test_sigint_during_start_up_leaves_latest_alone(tmp_path):
    """Ctrl-C before the simulation starts (here, as the model loads): exit 130, one line,
    no results folder, results/latest unchanged."""
    results = tmp_path / "results"
    results.mkdir()
    (results / "latest").symlink_to("old", target_is_directory=True)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        status = cli.walk_main([], run_walk=interrupted)
    finally:
        os.chdir(cwd)
    assert status == 130
    assert os.readlink(results / "latest") == "old"
    assert [p.name for p in results.iterdir()] == ["latest"]


# --- bad models and paths: one line naming the file and the cause, exit 2 -----------------------


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _mkdir(path: Path) -> Path:
    path.mkdir()
    return path


MODELS = [  # (id, writer of the bad model file -> path, text of the error)
    ("missing", lambda d: d / "none.urdf", "neither a shipped model"),
    ("directory", lambda d: _mkdir(d / "dir.urdf"), "is a directory"),
    ("empty", lambda d: _write(d / "e.urdf", ""), "is empty"),
    ("malformed", lambda d: _write(d / "m.urdf", "<robot><link"), "parse"),
    ("one foot", lambda d: model_path("box.urdf"), "needs exactly two feet"),
    (
        "zero masses",
        lambda d: _write(
            d / "z.urdf",
            model_path("biped20.urdf")
            .read_text()
            .replace('<mass value="8"/>', '<mass value="0"/>'),
        ),
        "mass > 0",
    ),
]


@pytest.mark.parametrize(("make", "text"), [m[1:] for m in MODELS], ids=[m[0] for m in MODELS])
def test_bad_model_is_one_line_exit_2(tmp_path, capsys, make, text):
    """Every model problem is one line naming the file and the cause, exit 2, no run."""
    path = make(tmp_path)
    status = cli.walk_main(["--model", str(path), "--out", str(tmp_path / "r")], run_walk=_never)
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1, err
    assert err.startswith("walk: error: argument --model: ") and text in err
    assert path.name in err
    assert not (tmp_path / "r").exists()


def test_bad_model_script_has_no_traceback(tmp_path):
    """diagrams/walk.py with an empty model file: exit 2, one stderr line, no traceback."""
    bad = tmp_path / "empty.urdf"
    bad.write_text("")
    proc = subprocess.run(
        [sys.executable, str(WALK), "--model", str(bad)], cwd=tmp_path,
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "is empty" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "results").exists()


def test_out_must_be_a_folder_path(tmp_path, capsys):
    """--out '' and --out FILE are refused with one line (exit 2)."""
    assert cli.walk_main(["--out", ""], run_walk=_never) == 2
    assert "argument --out: must be a folder path" in capsys.readouterr().err
    f = tmp_path / "file"
    f.write_text("x")
    assert cli.walk_main(["--out", str(f)], run_walk=_never) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_out_holding_another_run_needs_overwrite(tmp_path, capsys):
    """--out to a folder with another run's results is refused; --overwrite clears its files
    first (no stale figure beside the new log) and keeps other files."""
    from test_walk_cli import FakeRun

    out = tmp_path / "r"
    assert cli.walk_main(["--out", str(out), "--duration", "2"], run_walk=FakeRun()) == 0
    assert (out / "zmp.png").is_file()
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert cli.walk_main(["--out", str(out)], run_walk=_never) == 2
    err = capsys.readouterr().err
    assert "holds another run's results" in err and "--overwrite" in err
    argv = ["--out", str(out), "--duration", "1", "--no-figures", "--overwrite"]
    assert cli.walk_main(argv, run_walk=FakeRun()) == 0
    names = {p.name for p in out.iterdir()}
    assert "zmp.png" not in names and {"summary.json", "notes.txt"} <= names
    assert _summary(out)["config"]["duration"] == 1.0


def test_run_walk_refuses_a_folder_with_results(tmp_path):
    """run_walk itself raises FileExistsError for a folder holding results (no overwrite)."""
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(FileExistsError, match="holds another run's results"):
        diagram.run_walk(WalkConfig(duration=0.01), tmp_path)


# --- config files and flags ----------------------------------------------------------------------

CONFIGS = [  # (id, bytes of the file, text of the error)
    ("binary", bytes(range(256)), "binary file"),
    ("latin-1", "duration: 1.0 # caf\xe9\n".encode("latin-1"), "not a UTF-8 text file"),
    ("duplicate key", b"duration: 1\nduration: 2\n", "duplicate key 'duration'"),
    ("duplicate nested", b"gait: {velocity: 0.1, velocity: 0.2}\n", "duplicate key 'velocity'"),
]


@pytest.mark.parametrize(("data", "text"), [c[1:] for c in CONFIGS], ids=[c[0] for c in CONFIGS])
def test_bad_config_files_are_one_line(tmp_path, capsys, data, text):
    """Binary, non-UTF-8 and duplicate-key config files: one line naming the file, exit 2."""
    path = tmp_path / "bad.yaml"
    path.write_bytes(data)
    assert cli.walk_main(["--config", str(path)], run_walk=_never) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and text in err and str(path) in err


def test_exponent_numbers_in_config(tmp_path):
    """YAML numbers written 1e-1 / 2.5E-1 (strings to a YAML 1.1 parser) are numbers."""
    path = _yaml(tmp_path, "duration: 1e-1\ngait: {velocity: 2.5E-1, poles: [3e-1, 0.3, 0.3]}\n")
    config = cli.config_from_args(cli.build_parser().parse_args(["--config", path]))
    assert (config.duration, config.gait.velocity, config.gait.poles[0]) == (0.1, 0.25, 0.3)


def test_abbreviated_flags_are_refused(capsys):
    """argparse abbreviations are off: --dur is not --duration."""
    assert cli.walk_main(["--dur", "1"], run_walk=_never) == 2
    assert "unrecognized arguments: --dur" in capsys.readouterr().err


# --- the plant never returns garbage -------------------------------------------------------------


@pytest.mark.parametrize("h", [1.0, 0.1, 0.01])
def test_coarse_time_step_diverges_loudly(robot, h):
    """ImpulsePlant at h = 1, 0.1, 0.01 s under a joint PD hold diverges (explicit Euler):
    it raises SimulationDiverged naming the time and the time step, never returns garbage."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(ImpulsePlant(robot, time_step=h))
    add_joint_pd(builder, plant, 150.0, 1.0, np.zeros(robot.num_joints))
    sim = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.set_state(context, robot.neutral_configuration(p_B=[0, 0, 0.45]), np.zeros(26))
    with pytest.raises(SimulationDiverged, match=r"diverged at t = .*time step .* too coarse"):
        sim.AdvanceTo(20.0)
    v = plant.get_state(context)[1]
    assert np.all(np.isfinite(v)) and np.abs(v).max() < 2000.0  # the last accepted state


def test_huge_torque_is_named_as_the_cause(robot):
    """A 1e6 N m joint torque: SimulationDiverged naming the torque, not a solver failure."""
    plant = ImpulsePlant(robot, time_step=2.0**-10)
    sim = Simulator(plant)
    context = sim.get_mutable_context()
    plant.set_state(context, robot.neutral_configuration(p_B=[0, 0, 0.45]), np.zeros(26))
    plant.get_input_port().FixValue(context, np.full(robot.num_joints, 1e6))
    with pytest.raises(SimulationDiverged, match="joint torques too large .*1e\\+06 N m"):
        sim.AdvanceTo(0.1)


def test_bad_arguments_to_the_model_and_plant(robot):
    """bias(gravity=nan), to_drake of a non-rotation, ImpulsePlant(None): clear errors."""
    x = robot.neutral_configuration()
    with pytest.raises(ValueError, match="gravity must be finite"):
        robot.bias(x, np.zeros(26), gravity=[0.0, 0.0, np.nan])
    with pytest.raises(ValueError, match="gravity must be finite"):
        robot.inverse_dynamics(x, np.zeros(26), np.zeros(26), gravity=[np.inf, 0.0, 0.0])
    bad = x.copy()
    bad[3:12] = (2.0 * np.eye(3)).ravel()
    with pytest.raises(ValueError, match="A_B is not a rotation matrix"):
        robot.to_drake(bad)
    with pytest.raises(TypeError, match="robot must be a biped_drake.RobotModel"):
        ImpulsePlant(None)
    with pytest.raises(ValueError, match="max_angular_speed must be finite and > 0"):
        ImpulsePlant(robot, max_angular_speed=0.0)


def test_replay_only_meshcat_is_quiet(tmp_path):
    """Without --meshcat the walk still records replay.html but prints no 'listening' line."""
    proc = subprocess.run(
        [sys.executable, str(WALK), "--duration", "0.05", "--out", str(tmp_path / "r"),
         "--no-figures"], capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "listening" not in proc.stderr + proc.stdout
    assert (tmp_path / "r" / "replay.html").stat().st_size > 100_000


def test_a_run_with_figures_leaves_no_worker_processes(tmp_path):
    """run_walk starts its figure workers before the walk and stops them when it returns:
    the figures are written and no child process is left."""
    import multiprocessing

    result = diagram.run_walk(WalkConfig(duration=0.25, verify_every=0), tmp_path / "r")
    assert result.outcome == "completed"
    assert {*report.FIGURES, "snapshots.png"} <= {p.name for p in (tmp_path / "r").iterdir()}
    assert multiprocessing.active_children() == []
