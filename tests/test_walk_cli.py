"""Tests of the walk command line (biped_drake.cli, diagrams/walk.py): arguments, exit codes,
results folder, progress. The simulation itself is replaced by a stand-in run_walk here."""

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from biped_drake import cli, report
from biped_drake.config import ConfigError, WalkConfig

ROOT = Path(__file__).resolve().parents[1]
WALK = ROOT / "diagrams" / "walk.py"


def fake_log(duration=2.0, fall_at=None):
    """Return a small log of DESIGN's keys: steps every 0.5 s, COM at 0.25 m/s, z 0.5 m."""
    dt = 2.0**-7  # [s]
    t = np.arange(round(duration / dt) + 1) * dt
    phase = np.floor(t / 0.5)
    support = np.where(phase % 2 == 0, 1, 2)
    support[(t % 0.5) >= 0.4375] = 0
    com = np.column_stack([0.25 * t, np.zeros_like(t), np.full_like(t, 0.5)])
    if fall_at is not None:
        com[t >= fall_at, 2] = 0.1
    x = np.zeros((t.size, 12 + 20))  # biped20's paper configuration (snapshots draw it)
    x[:, 2] = 0.45
    x[:, 3:12] = np.eye(3).ravel()
    feet = np.zeros((t.size, 3))
    wrench = np.zeros((t.size, 6))
    wrench[:, 2] = 140.0
    return {
        "t": t,
        "x": x,
        "v": np.zeros((t.size, 6 + 20)),
        "com": com,
        "com_ref": com.copy(),
        "zmp": feet.copy(),
        "wrench_right": wrench,
        "wrench_left": wrench.copy(),
        "foot_right": feet + [0.0, -0.06, 0.0],
        "foot_left": feet + [0.0, 0.06, 0.0],
        "support": support,
    }


class FakeRun:
    """Stand-in for biped_drake.run_walk recording its call; returns a WalkResult.

    It writes the results folder as run_walk does (`walking.run.write_run`, no replay).
    """

    def __init__(self, fall_at=None, error=None):
        self.fall_at = fall_at
        self.error = error
        self.calls = []

    def __call__(self, config, out_dir, progress=None, robot=None, figures=True, overwrite=False):
        from biped_drake.walking import run as diagram

        self.calls.append((config, Path(out_dir)))
        if self.error is not None:
            raise self.error
        for k in range(1, 11):
            progress(0.1 * k * config.duration, 0.05 * k)
        log = fake_log(config.duration, self.fall_at)
        metrics = report.compute_metrics(log, 0.5)
        if metrics["fell"]:
            outcome, end, reason = "fell", metrics["fall_time"], "COM height 0.100 m < 70 %"
        else:
            outcome, end, reason = "completed", float(log["t"][-1]), None
        result = diagram.WalkResult(outcome, end, reason, log, 0.5, metrics, Path(out_dir))
        diagram.write_run(result, config, robot=robot, figures=figures, overwrite=overwrite)
        return result


def never_run(config, out_dir, progress=None):
    """A run_walk that must not be called (argument errors stop before the run)."""
    raise AssertionError("run_walk called despite bad arguments")


# --- bad arguments: exit 2, one line, no traceback -----------------------------------------------


def _bad_yaml(tmp_path, text):
    """Return the path (str) of a YAML file in tmp_path holding text."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    return str(path)


BAD = [  # (argv builder, text the one-line error must contain)
    (lambda d: ["--velocity", "abc"], "--velocity"),
    (lambda d: ["--velocity", "-1"], "--velocity: gait.velocity"),
    (lambda d: ["--velocity", "0.7"], "--velocity: gait.velocity"),
    (lambda d: ["--duration", "0"], "--duration: duration"),
    (lambda d: ["--duration", "nan"], "--duration: duration"),
    (lambda d: ["--duration"], "--duration"),
    (lambda d: ["--step-period", "2"], "--step-period: gait.step_period"),
    (lambda d: ["--double-support", "0.3"], "--double-support: gait.double_support"),
    (lambda d: ["--plant", "foo"], "--plant"),
    (lambda d: ["--bogus"], "unrecognized arguments: --bogus"),
    (lambda d: ["--config", str(d / "missing.yaml")], "--config: config file not found"),
    (lambda d: ["--config", _bad_yaml(d, "gait: {speed: 1}\n")], "gait.speed: unknown field"),
    (lambda d: ["--config", _bad_yaml(d, "gait: {velocity: x}\n")], "gait.velocity"),
    (lambda d: ["--config", _bad_yaml(d, "a: [\n")], "not valid YAML"),
    (lambda d: ["--model", str(d / "missing.urdf")], "--model: model:"),
    (lambda d: ["--model", "nope.urdf"], "--model: model: 'nope.urdf'"),
]


@pytest.mark.parametrize(("argv", "text"), BAD, ids=[t for _, t in BAD])
def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, argv, text):
    """Bad flags or values: exit status 2, one line on stderr naming the problem, no run."""
    status = cli.walk_main(argv(tmp_path), run_walk=never_run)
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("walk: error: ")
    assert text in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["--velocity", "abc"], "--velocity"),
        (["--velocity", "-1"], "--velocity"),
        (["--duration", "0"], "--duration"),
        (["--config", "/nonexistent/walk.yaml"], "--config"),
        (["--model", "/nonexistent/robot.urdf"], "--model"),
    ],
)
def test_script_bad_arguments_exit_2_without_traceback(args, text):
    """diagrams/walk.py as a process: status 2, a single stderr line, no traceback."""
    proc = subprocess.run(
        [sys.executable, str(WALK), *args], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("walk.py: error: ") and proc.stderr.count("\n") == 1
    assert text in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stdout == ""


def test_script_help_lists_every_flag():
    """--help exits 0 and documents every flag and the default results folder."""
    proc = subprocess.run(
        [sys.executable, str(WALK), "--help"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0
    flags = ["--duration", "--velocity", "--step-period", "--double-support", "--model"]
    flags += ["--config", "--out", "--meshcat", "--plant", "--no-figures"]
    for flag in flags:
        assert flag in proc.stdout
    assert "results/latest" in proc.stdout.replace("\n", " ")


# --- config from flags ---------------------------------------------------------------------------


def parse(argv):
    """Return the WalkConfig the command builds from argv."""
    return cli.config_from_args(cli.build_parser().parse_args(argv))


def test_no_flags_give_the_default_config():
    """Without flags the command runs the paper's default config."""
    assert parse([]) == WalkConfig()


def test_flags_set_their_fields():
    """Each flag sets its config field."""
    c = parse(
        ["--duration", "3", "--velocity", "0.3", "--step-period", "0.6"]
        + ["--double-support", "0.1", "--model", "biped14.urdf", "--meshcat", "--plant", "drake"]
    )
    assert (c.duration, c.gait.velocity, c.gait.step_period) == (3.0, 0.3, 0.6)
    assert (c.gait.double_support, c.model, c.meshcat, c.plant) == (
        0.1,
        "biped14.urdf",
        True,
        "drake",
    )


def test_flags_override_the_config_file(tmp_path):
    """Values in --config are used unless a flag overrides them."""
    path = tmp_path / "c.yaml"
    path.write_text(
        "duration: 5\ngait: {velocity: 0.3, step_period: 0.6}\ncontact: {friction: 0.6}\n"
    )
    c = parse(["--config", str(path), "--duration", "2"])
    assert c.duration == 2.0  # flag
    assert (c.gait.velocity, c.gait.step_period, c.contact.friction) == (0.3, 0.6, 0.6)  # file


def test_cross_field_error_from_file_names_the_field_not_a_flag(tmp_path):
    """An error in a field no flag set is reported with its field name and file."""
    path = tmp_path / "c.yaml"
    path.write_text("gait: {double_support: 0.2}\n")
    with pytest.raises(cli.UsageError) as e:
        parse(["--config", str(path), "--step-period", "0.35"])
    # double_support 0.2 >= 0.35 / 2: reported on the field, also the flag's doing.
    assert "gait.double_support" in str(e.value)


def test_relative_model_path_becomes_absolute(tmp_path, monkeypatch):
    """--model with a relative path is stored as an absolute path (cwd-independent config)."""
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "r.urdf").write_text("<robot name='r'/>")
    monkeypatch.chdir(tmp_path)
    c = parse(["--model", "m/r.urdf"])
    assert c.model == str((tmp_path / "m" / "r.urdf").resolve())


# --- a run (with the stand-in simulation) --------------------------------------------------------


def test_successful_run_writes_results_and_prints_table(tmp_path, capsys):
    """Exit 0; run_walk gets the config and folder; results, figures and table are written."""
    run = FakeRun()
    out = tmp_path / "run1"
    status = cli.walk_main(
        ["--out", str(out), "--duration", "2", "--velocity", "0.2"], run_walk=run
    )
    captured = capsys.readouterr()
    assert status == 0, captured.err
    config, out_dir = run.calls[0]
    assert out_dir == out and config.duration == 2.0 and config.gait.velocity == 0.2
    names = {p.name for p in out.iterdir()}
    assert {"log.npz", "summary.json", "config.yaml", *report.FIGURES} <= names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["gait"]["velocity"] == 0.2
    assert summary["metrics"]["wall_time"] == 0.5 and summary["metrics"]["fell"] is False
    assert summary["outcome"] == "completed" and summary["end_time"] == 2.0
    assert summary["metrics"]["real_time_factor"] == pytest.approx(4.0)  # 2 s / 0.5 s
    assert "mean speed" in captured.out and f"results: {out}" in captured.out
    assert "[walk] t =" in captured.err and "real-time factor" in captured.err


def test_no_figures_flag(tmp_path, capsys):
    """--no-figures writes the log and summary but no PNG."""
    out = tmp_path / "r"
    assert cli.walk_main(["--out", str(out), "--no-figures"], run_walk=FakeRun()) == 0
    assert (out / "summary.json").is_file() and not list(out.glob("*.png"))


def test_fall_exits_1_with_one_line(tmp_path, capsys):
    """If the robot fell: exit status 1 and one stderr line saying when."""
    status = cli.walk_main(
        ["--out", str(tmp_path / "r"), "--duration", "2"], run_walk=FakeRun(1.25)
    )
    err = capsys.readouterr().err
    assert status == 1
    fell = [line for line in err.splitlines() if "fell" in line]
    assert fell == ["walk: the robot fell at t = 1.250 s: COM height 0.100 m < 70 %"]
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())  # still written
    assert summary["outcome"] == "fell" and summary["end_time"] == 1.25


def test_config_error_from_the_run_exits_2(tmp_path, capsys):
    """A ConfigError raised by run_walk (a value it cannot run) is a one-line exit 2."""
    run = FakeRun(error=ConfigError("plant", "'drake' is not available yet"))
    status = cli.walk_main(["--out", str(tmp_path / "r"), "--plant", "drake"], run_walk=run)
    err = capsys.readouterr().err
    assert status == 2
    assert err.strip().splitlines()[-1] == (
        "walk: error: argument --plant: cannot set up the walk: plant: 'drake' is not available yet"
    )


def test_interrupt_during_start_up_exits_130(tmp_path, capsys):
    """Ctrl-C before the simulation starts exits 130 with one line, and writes no folder."""
    out = tmp_path / "r"
    status = cli.walk_main(["--out", str(out)], run_walk=FakeRun(error=KeyboardInterrupt()))
    err = capsys.readouterr().err
    assert status == 130 and "interrupted during start-up" in err and "Traceback" not in err
    assert not out.exists()


def test_default_out_dir_and_latest_link(tmp_path, capsys, monkeypatch):
    """Without --out: results/<YYYYmmdd-HHMMSS> in the cwd, results/latest pointing at it."""
    monkeypatch.chdir(tmp_path)
    assert cli.walk_main([], run_walk=FakeRun()) == 0
    runs = [p for p in (tmp_path / "results").iterdir() if p.name != "latest"]
    assert len(runs) == 1 and len(runs[0].name) == len("20250101-120000")
    latest = tmp_path / "results" / "latest"
    assert latest.is_symlink() and latest.resolve() == runs[0].resolve()
    assert (latest / "summary.json").is_file()


def test_default_out_dir_never_reuses_a_folder(tmp_path):
    """default_out_dir adds -2, -3 ... when the timestamped folder exists."""
    first = cli.default_out_dir(tmp_path, now=0.0)
    first.mkdir()
    second = cli.default_out_dir(tmp_path, now=0.0)
    assert second.name == first.name + "-2"


def test_script_main_is_the_cli():
    """diagrams/walk.py exposes main = biped_drake.cli.walk_main."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("walk_script", WALK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main is cli.walk_main


# --- progress indicator --------------------------------------------------------------------------


def test_progress_pipe_prints_one_line_per_tenth():
    """On a pipe, progress prints a line at each 10 % of the run (11 lines for 0..100 %)."""
    buf = io.StringIO()
    p = cli.Progress(10.0, stream=buf)
    for k in range(101):
        p(0.1 * k, 0.05 * k)
    p.close()
    lines = buf.getvalue().splitlines()
    assert len(lines) == 11
    assert lines[-1].startswith("[walk] t =  10.00 / 10.00 s (100%)")
    assert "real-time factor  2.00x" in lines[-1]  # 10 s simulated in 5 s of wall time


class FakeTty(io.StringIO):
    """A text stream that claims to be a terminal."""

    def isatty(self):
        return True


def test_progress_tty_redraws_in_place():
    """On a terminal, progress redraws one line with carriage returns, throttled in wall time."""
    buf = FakeTty()
    p = cli.Progress(2.0, stream=buf, min_interval=0.5)
    for k in range(21):
        p(0.1 * k, 0.1 * k)  # 2 s of wall time: redrawn every 0.5 s -> 5 draws
    p.close()
    text = buf.getvalue()
    assert text.count("\r") == 5 + 1 and text.count("\n") == 1 and text.endswith("\n")
    assert "t =   2.00 / 2.00 s (100%)" in text.splitlines()[-1]


SWEEP = Path(__file__).resolve().parents[1] / "diagrams" / "command_sweep.py"


def _sweep(*args):
    return subprocess.run(
        [sys.executable, str(SWEEP), *args], capture_output=True, text=True, timeout=300
    )


def test_command_sweep_reports_each_walk_and_its_verdict():
    """diagrams/command_sweep.py: one row per walk; exit 0 when all pass, 1 when one fails.

    A 3 s walk at 0.25 m/s has walked for 2 s: over its last 1.5 s window the speed is on
    command (passes); a 1.2 s walk at 0.4 m/s ends in the speed ramp (fails "speed").
    """
    ok = _sweep("--plants", "impulse", "--velocities", "0.25", "--periods", "0.5",
                "--duration", "3")  # fmt: skip
    assert ok.returncode == 0, ok.stderr[-2000:]
    rows = [r for r in ok.stdout.splitlines() if r.startswith("impulse ")]
    assert len(rows) == 1 and rows[0].endswith("pass"), ok.stdout
    assert "1 of 1 walks pass" in ok.stdout
    bad = _sweep("--plants", "impulse", "--velocities", "0.4", "--periods", "0.5",
                 "--duration", "1.2")  # fmt: skip
    assert bad.returncode == 1, bad.stdout + bad.stderr[-2000:]
    assert "speed" in bad.stdout and "0 of 1 walks pass" in bad.stdout


@pytest.mark.parametrize(
    "args", [["--velocities", "-1"], ["--periods", "2"], ["--plants", "mujoco"], ["--bogus"]]
)
def test_command_sweep_rejects_bad_arguments_in_one_line(args):
    """A bad grid value or flag: exit status 2, one line naming the script, no traceback."""
    proc = _sweep(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("command_sweep.py: error: "), lines
