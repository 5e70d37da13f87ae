"""Command line of the walking run (``diagrams/walk.py`` and the ``biped-walk`` entry point).

    python diagrams/walk.py [--duration S] [--velocity M_PER_S] [--lateral-velocity M_PER_S]
                            [--yaw-rate RAD_PER_S] [--step-period S]
                            [--double-support S] [--model FILE] [--config FILE] [--out DIR]
                            [--meshcat] [--plant {impulse,drake}] [--no-figures]

Builds a WalkConfig (defaults = the paper's values; ``--config`` YAML first, then the flags
override it), runs ``biped_drake.run_walk(config, out_dir, progress=...)`` with a
one-line progress indicator on stderr, writes the results folder (log.npz, summary.json,
config.yaml, figures) and prints the summary table on stdout.

Results folder: ``--out DIR``, or by default ``results/<YYYYmmdd-HHMMSS>`` under the current
directory, with ``results/latest`` a symlink to the newest one.

Every run ends with its results (DESIGN "How a run ends"): summary.json holds the outcome
(completed, fell, stopped, interrupted), its end time and reason; the folder the log up to
there, the config, the replay and the figures. Exit status: 0 completed; 1 the robot fell
or the run stopped on a numerical or solver failure; 2 bad flags, values, model or results
folder (one line on stderr, no traceback); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

__all__ = [
    "Progress",
    "ScriptParser",
    "add_set_argument",
    "build_parser",
    "config_from_args",
    "config_setting",
    "controller_label",
    "default_out_dir",
    "load_robot",
    "main",
    "nonnegative",
    "number",
    "positive",
    "positive_int",
    "resolve_out",
    "settings_of",
    "walk_main",
]

# Config fields set by a flag: a ConfigError on one of them is reported as that flag's error.
FLAG_OF_FIELD = {
    "duration": "--duration",
    "gait.velocity": "--velocity",
    "gait.lateral_velocity": "--lateral-velocity",
    "gait.yaw_rate": "--yaw-rate",
    "gait.step_period": "--step-period",
    "gait.double_support": "--double-support",
    "model": "--model",
    "plant": "--plant",
    "terrain": "--terrain",
    "pushes": "--push",
}
_DEST_OF_FLAG = {
    "--duration": "duration",
    "--velocity": "velocity",
    "--lateral-velocity": "lateral_velocity",
    "--yaw-rate": "yaw_rate",
    "--step-period": "step_period",
    "--double-support": "double_support",
    "--model": "model",
    "--plant": "plant",
    "--terrain": "terrain",
    "--push": "push",
}


class ScriptParser(argparse.ArgumentParser):
    """ArgumentParser for the scripts in diagrams/ and benchmarks/: a bad command line is one
    line ``prog: error: <reason>`` on stderr and exit status 2, never a traceback; no
    abbreviated flags."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def number(kind=float, lo: float | None = None, lo_open: bool = False):
    """Return an argparse type: text -> kind (float or int), finite, >= lo (> lo if lo_open)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            what = "an integer" if kind is int else "a number"
            raise argparse.ArgumentTypeError(f"not {what}: {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if lo is not None and (value <= lo if lo_open else value < lo):
            bound = ">" if lo_open else ">="
            raise argparse.ArgumentTypeError(f"must be {bound} {lo:g}, got {text!r}")
        return value

    return parse


def config_setting(text: str) -> tuple[str, object]:
    """Return (dotted config field, value) of 'KEY=VALUE' (argparse type of the sweeps'
    --set): VALUE read as YAML (0.5, true, [1, 2], a string); whether the field exists and
    the value fits is the caller's check (`walking.task.config_from_params`)."""
    import yaml

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(c.isspace() for c in key):
        raise argparse.ArgumentTypeError(
            f"expected KEY=VALUE (e.g. posture.push_yield=0), got {text!r}"
        )
    try:
        return key, yaml.safe_load(value)
    except yaml.YAMLError:
        raise argparse.ArgumentTypeError(f"{key}: the value {value!r} is not YAML") from None


def add_set_argument(parser: argparse.ArgumentParser) -> None:
    """Add the sweeps' repeatable ``--set KEY=VALUE`` (a config field of every walk)."""
    parser.add_argument(
        "--set", type=config_setting, action="append", default=[], metavar="KEY=VALUE",
        help="a config field of every walk, dotted (e.g. posture.push_yield=0); repeatable",
    )  # fmt: skip


def settings_of(parser: argparse.ArgumentParser, args: argparse.Namespace) -> dict:
    """Return {dotted field: value} of args.set, checked against the config together with
    the sweep's controller flags (an unknown field or a bad value is parser.error: one line,
    exit status 2), as is a sweep's --step-timing without its --adaptation."""
    from biped_drake.config import ConfigError
    from biped_drake.walking.task import config_from_params

    if getattr(args, "step_timing", False) and not getattr(args, "adaptation", False):
        parser.error("argument --step-timing: needs --adaptation (the step adjustment)")
    settings = dict(args.set)
    flags = {  # the fields the flags set (a --set of the same field wins, as in the runs)
        "gait.adaptation": getattr(args, "adaptation", False),
        "gait.arm_swing": getattr(args, "arm_swing", False),
        "gait.touchdown": getattr(args, "touchdown", "time") or "time",
        "gait.step_timing": getattr(args, "step_timing", False),
    }
    try:
        config_from_params(flags | settings)
    except ConfigError as err:
        parser.error(f"argument --set: {err}")
    return settings


def controller_label(args: argparse.Namespace) -> str:
    """Return ", step adjustment, ..." naming a sweep's controller options (for a figure's
    title; "" for the paper's controller): the flags given and the --set fields."""
    parts = [
        ("step adjustment", getattr(args, "adaptation", False)),
        ("arm swing", getattr(args, "arm_swing", False)),
        ("touchdown by contact", getattr(args, "touchdown", "time") == "contact"),
        ("step timing", getattr(args, "step_timing", False)),
    ]
    names = [name for name, on in parts if on]
    names += [f"{key}={value}" for key, value in getattr(args, "set", [])]
    return "".join(", " + name for name in names)


positive = number(float, 0.0, lo_open=True)  # a float > 0
nonnegative = number(float, 0.0)  # a float >= 0
positive_int = number(int, 1)  # an int >= 1


class UsageError(Exception):
    """Bad command line or values: reported in one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors raise UsageError instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def build_parser(prog: str = "walk") -> argparse.ArgumentParser:
    """Return the argument parser of the walk command (errors raise UsageError)."""
    p = _Parser(
        prog=prog,
        allow_abbrev=False,
        description=(
            "Walk the Fujimoto & Kawamura (1998) biped in a Drake diagram; write the results "
            "folder (log.npz, summary.json, config.yaml, zmp.png, com.png, forces.png) and "
            "print a summary. Defaults are the paper's values."
        ),
        epilog=(
            "Exit status: 0 completed, 1 fell or stopped (a numerical or solver failure), 2 bad "
            "arguments, model or results folder, 130 interrupted. Default --out: "
            "results/<YYYYmmdd-HHMMSS> (and the symlink results/latest, moved to each finished "
            "run) in the current directory."
        ),
    )
    p.add_argument("--duration", type=float, metavar="S", help="simulated time [s] (10)")
    p.add_argument("--velocity", type=float, metavar="M_PER_S", help="walking speed [m/s] (0.25)")
    p.add_argument(
        "--lateral-velocity", type=float, metavar="M_PER_S",
        help="sideways speed [m/s] to the left of the heading (0)",
    )  # fmt: skip
    p.add_argument(
        "--yaw-rate", type=float, metavar="RAD_PER_S",
        help="turn rate [rad/s], counterclockwise (0); the config's commands: a timeline",
    )  # fmt: skip
    p.add_argument("--step-period", type=float, metavar="S", help="time per step [s] (0.5)")
    p.add_argument("--double-support", type=float, metavar="S", help="double support [s] (0.05)")
    p.add_argument("--model", metavar="FILE", help="model: shipped name or path (biped20.urdf)")
    p.add_argument("--config", metavar="FILE", type=Path, help="YAML config; flags override it")
    p.add_argument("--out", metavar="DIR", help="results folder (see below)")
    p.add_argument(
        "--overwrite", action="store_true", help="replace the results of a run already in --out"
    )
    p.add_argument(
        "--meshcat", action="store_const", const=True, default=None, help="view in Meshcat"
    )
    p.add_argument("--plant", choices=("impulse", "drake"), help="contact plant (impulse)")
    p.add_argument(
        "--terrain",
        metavar="SPEC",
        help="the world of both plants (flat); the controller is told it unless --blind. "
        + _terrain_help(),
    )
    p.add_argument(
        "--blind", action="store_const", const=True, default=None,
        help="the controller assumes flat ground at z = 0 whatever the terrain",
    )  # fmt: skip
    p.add_argument(
        "--push",
        action="append",
        metavar="T,FX,FY,FZ,DURATION[,BODY]",
        help="push the robot: force [N] in W from T [s] for DURATION [s] on BODY (the base); "
        "repeatable; added to the config's pushes",
    )
    p.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    return p


def _terrain_help() -> str:
    """Return the terrain grammar in one line (no pydrake import)."""
    from biped_drake.model.terrain import TERRAIN_SPEC_HELP

    return " ".join(TERRAIN_SPEC_HELP.split())


def config_from_args(args: argparse.Namespace):
    """Return the validated WalkConfig of parsed args; raise UsageError naming the bad input."""
    from biped_drake.config import ConfigError, WalkConfig, load_config

    given = {flag for flag, dest in _DEST_OF_FLAG.items() if getattr(args, dest) is not None}
    try:
        config = load_config(args.config) if args.config is not None else WalkConfig()
        if args.duration is not None:
            config.duration = args.duration
        if args.velocity is not None:
            config.gait.velocity = args.velocity
        if args.lateral_velocity is not None:
            config.gait.lateral_velocity = args.lateral_velocity
        if args.yaw_rate is not None:
            config.gait.yaw_rate = args.yaw_rate
        if args.step_period is not None:
            config.gait.step_period = args.step_period
        if args.double_support is not None:
            config.gait.double_support = args.double_support
        if args.model is not None:
            config.model = args.model
        if args.plant is not None:
            config.plant = args.plant
        if args.meshcat is not None:
            config.meshcat = args.meshcat
        if args.terrain is not None:
            config.terrain = args.terrain
        if args.blind is not None:
            config.blind = args.blind
        for text in args.push or ():
            config.pushes.append(_push_config(text))
        config.validate()
    except ConfigError as err:
        flag = FLAG_OF_FIELD.get(err.field) or FLAG_OF_FIELD.get(err.field.split("[")[0])
        if flag in given:
            raise UsageError(f"argument {flag}: {err}") from None
        raise UsageError(str(err)) from None
    except FileNotFoundError as err:  # a missing --config file
        raise UsageError(f"argument --config: {err}") from None
    try:
        path = config.model_file()
    except (FileNotFoundError, IsADirectoryError) as err:
        where = "argument --model: " if "--model" in given else ""
        raise UsageError(f"{where}{err}") from None
    if Path(config.model).name != config.model:  # a path, not a shipped name: make it absolute
        config.model = str(path)
    return config


def _push_config(text: str):
    """Return the PushConfig of a --push value; raise ConfigError("pushes", ...) if bad."""
    from biped_drake.config import ConfigError, PushConfig
    from biped_drake.sim.disturbances import parse_push

    try:
        push = parse_push(text)
    except ValueError as err:
        raise ConfigError("pushes", str(err)) from None
    return PushConfig(push.time, list(push.force), push.duration, push.body)


def load_robot(config, flag_given: bool = True):
    """Return the RobotModel of config.model, checked to be a walkable biped (two legs).

    Raises UsageError naming the file and the cause for every model problem (missing,
    a folder, empty, malformed, zero masses, not two feet).
    """
    from biped_drake.model.legs import find_legs
    from biped_drake.model.robot import RobotModel

    where = "argument --model: " if flag_given else "model: "
    path = config.model_file()
    try:
        robot = RobotModel.from_file(path)
        find_legs(robot)
    except (OSError, ValueError) as err:
        reason = str(err)
        if str(path) not in reason and path.name not in reason:
            reason = f"{path}: {reason}"
        raise UsageError(f"{where}{reason}") from None
    return robot


def _check_push_bodies(config, robot, where: str) -> None:
    """Raise UsageError if a push names a body the robot does not have."""
    for i, push in enumerate(config.pushes):
        if push.body and push.body not in robot.link_names:
            raise UsageError(
                f"argument {where}: pushes[{i}].body: no link named {push.body!r} in "
                f"{Path(config.model).name} (links: {', '.join(robot.link_names)})"
            )


def resolve_out(text: str | None, overwrite: bool) -> tuple[Path, bool]:
    """Return (results folder, is_default) for --out; raise UsageError for a bad one.

    Refused: an empty path, an existing file, a folder that cannot be created, and a folder
    that holds another run's results unless overwrite (the run then replaces them).
    """
    from biped_drake import report

    if text is None:
        return default_out_dir(), True
    if not text.strip():
        raise UsageError("argument --out: must be a folder path, got ''")
    out = Path(text).expanduser()
    if out.exists() and not out.is_dir():
        raise UsageError(f"argument --out: {out} exists and is not a folder")
    if out.is_dir() and report.holds_results(out) and not overwrite:
        raise UsageError(
            f"argument --out: {out} holds another run's results (summary.json or log.npz); "
            "pass --overwrite to replace them"
        )
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"argument --out: cannot create or write {out} ({parent} is read-only)")
    return out, False


def default_out_dir(root="results", now: float | None = None) -> Path:
    """Return a new folder path root/<YYYYmmdd-HHMMSS>[-n] (not created) for this run."""
    root = Path(root)
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    path, n = root / stamp, 1
    while path.exists():
        n += 1
        path = root / f"{stamp}-{n}"
    return path


def _link_latest(out: Path) -> None:
    """Point out.parent/latest at out (a relative symlink); silently skip where unsupported."""
    latest = out.parent / "latest"
    try:
        if latest.is_symlink() or latest.exists():
            if not latest.is_symlink():
                return  # a real file or folder named latest: leave it alone
            latest.unlink()
        latest.symlink_to(out.name, target_is_directory=True)
    except OSError:
        pass


class Progress:
    """Callable progress(t_sim, wall_elapsed) printing a one-line status to a stream."""

    def __init__(self, duration: float, stream=None, min_interval: float = 0.2):
        self.duration = float(duration)
        self.stream = sys.stderr if stream is None else stream
        self.min_interval = float(min_interval)  # [s] of wall time between tty redraws
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_wall = -float("inf")
        self._last_tenth = -1
        self._line = ""

    def text(self, t_sim: float, wall_elapsed: float) -> str:
        """Return the status line for sim time t_sim [s] after wall_elapsed [s] of wall time."""
        frac = t_sim / self.duration if self.duration > 0 else 1.0
        rtf = f"{t_sim / wall_elapsed:5.2f}x" if wall_elapsed > 0 else "  -  "
        return (
            f"[walk] t = {t_sim:6.2f} / {self.duration:.2f} s ({100 * frac:3.0f}%), "
            f"real-time factor {rtf}, wall {wall_elapsed:6.1f} s"
        )

    def __call__(self, t_sim: float, wall_elapsed: float) -> None:
        """Print the status: redrawn in place on a tty, else one line per 10 % of the run."""
        self._line = self.text(t_sim, wall_elapsed)
        if self.tty:
            if wall_elapsed - self._last_wall >= self.min_interval:
                self._last_wall = wall_elapsed
                self.stream.write("\r" + self._line)
                self.stream.flush()
            return
        tenth = int(10 * t_sim / self.duration) if self.duration > 0 else 10
        if tenth > self._last_tenth:
            self._last_tenth = tenth
            self.stream.write(self._line + "\n")
            self.stream.flush()

    def close(self) -> None:
        """End the progress line (tty: redraw the last status and a newline)."""
        if self.tty and self._line:
            self.stream.write("\r" + self._line + "\n")
            self.stream.flush()


_ENDED = {
    "fell": "the robot fell at t = {t:.3f} s: {reason}",
    "stopped": "the run stopped at t = {t:.3f} s: {reason}",
    "interrupted": "{reason}",
}


def walk_main(argv=None, *, run_walk=None, prog: str = "walk") -> int:
    """Run the walk command with argv (default sys.argv[1:]); return the exit status."""
    parser = build_parser(prog)
    try:
        args = parser.parse_args(argv)
        config = config_from_args(args)
        robot = load_robot(config, flag_given=args.model is not None)
        _check_push_bodies(config, robot, "--push" if args.push else "pushes")
        out, default = resolve_out(args.out, args.overwrite)
    except UsageError as err:
        print(f"{prog}: error: {err} (see --help)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted during start-up (nothing simulated)", file=sys.stderr)
        return 130

    from biped_drake import report
    from biped_drake.config import ConfigError

    progress = Progress(config.duration)
    try:
        if run_walk is None:
            from biped_drake.walking.run import run_walk
        result = run_walk(
            config,
            out,
            progress=progress,
            robot=robot,
            figures=not args.no_figures,
            overwrite=args.overwrite,
        )
    except KeyboardInterrupt:
        progress.close()
        print(f"{prog}: interrupted during start-up (nothing simulated)", file=sys.stderr)
        return 130
    except (ConfigError, ValueError) as err:  # a value or model the diagram cannot set up
        progress.close()
        field_name = getattr(err, "field", None)
        flag = FLAG_OF_FIELD.get(field_name)
        where = (
            f"argument {flag}: " if flag and getattr(args, _DEST_OF_FLAG[flag]) is not None else ""
        )
        print(f"{prog}: error: {where}cannot set up the walk: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        progress.close()
        print(f"{prog}: error: {err}", file=sys.stderr)
        return 1
    progress.close()
    print(report.summary_table(result.metrics, config, result.summary()))
    print(f"results: {out}")
    if default:
        _link_latest(out)  # only now: the folder holds a finished run
    if result.outcome in _ENDED:
        line = _ENDED[result.outcome].format(t=result.end_time, reason=result.reason)
        print(f"{prog}: {line}", file=sys.stderr)
    return result.exit_status


def main() -> None:
    """Console entry point ``biped-walk``: exit with walk_main's status."""
    sys.exit(walk_main(prog=Path(sys.argv[0]).name or "walk"))
