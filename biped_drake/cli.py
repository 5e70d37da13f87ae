"""Command line of the walking run (``diagrams/walk.py`` and the ``biped-walk`` entry point).

    python diagrams/walk.py [--duration S] [--velocity M_PER_S] [--step-period S]
                            [--double-support S] [--model FILE] [--config FILE] [--out DIR]
                            [--meshcat] [--plant {impulse,drake}] [--no-figures]

Builds a WalkConfig (defaults = the paper's values; ``--config`` YAML first, then the flags
override it), runs ``biped_drake.diagram.run_walk(config, out_dir, progress=...)`` with a
one-line progress indicator on stderr, writes the results folder (log.npz, summary.json,
config.yaml, figures) and prints the summary table on stdout.

Results folder: ``--out DIR``, or by default ``results/<YYYYmmdd-HHMMSS>`` under the current
directory, with ``results/latest`` a symlink to the newest one.

Exit status: 0 walked without falling; 1 the robot fell (or the walk could not run);
2 bad flags or values (one line on stderr, no traceback); 130 interrupted (Ctrl-C).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["Progress", "build_parser", "config_from_args", "default_out_dir", "main", "walk_main"]

# Config fields set by a flag: a ConfigError on one of them is reported as that flag's error.
FLAG_OF_FIELD = {
    "duration": "--duration",
    "gait.velocity": "--velocity",
    "gait.step_period": "--step-period",
    "gait.double_support": "--double-support",
    "model": "--model",
    "plant": "--plant",
}
_DEST_OF_FLAG = {
    "--duration": "duration",
    "--velocity": "velocity",
    "--step-period": "step_period",
    "--double-support": "double_support",
    "--model": "model",
    "--plant": "plant",
}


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
        description=(
            "Walk the Fujimoto & Kawamura (1998) biped in a Drake diagram; write the results "
            "folder (log.npz, summary.json, config.yaml, zmp.png, com.png, forces.png) and "
            "print a summary. Defaults are the paper's values."
        ),
        epilog=(
            "Exit status: 0 walked, 1 fell, 2 bad arguments. Default --out: "
            "results/<YYYYmmdd-HHMMSS> (and the symlink results/latest) in the current directory."
        ),
    )
    p.add_argument("--duration", type=float, metavar="S", help="simulated time [s] (10)")
    p.add_argument("--velocity", type=float, metavar="M_PER_S", help="walking speed [m/s] (0.25)")
    p.add_argument("--step-period", type=float, metavar="S", help="time per step [s] (0.5)")
    p.add_argument("--double-support", type=float, metavar="S", help="double support [s] (0.05)")
    p.add_argument("--model", metavar="FILE", help="model: shipped name or path (biped20.urdf)")
    p.add_argument("--config", metavar="FILE", type=Path, help="YAML config; flags override it")
    p.add_argument("--out", metavar="DIR", type=Path, help="results folder (see below)")
    p.add_argument(
        "--meshcat", action="store_const", const=True, default=None, help="view in Meshcat"
    )
    p.add_argument("--plant", choices=("impulse", "drake"), help="contact plant (impulse)")
    p.add_argument("--no-figures", action="store_true", help="do not write the PNG figures")
    return p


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
        config.validate()
    except ConfigError as err:
        flag = FLAG_OF_FIELD.get(err.field)
        if flag in given:
            raise UsageError(f"argument {flag}: {err}") from None
        raise UsageError(str(err)) from None
    except FileNotFoundError as err:  # a missing --config file
        raise UsageError(f"argument --config: {err}") from None
    try:
        path = config.model_file()
    except FileNotFoundError as err:
        where = "argument --model: " if "--model" in given else ""
        raise UsageError(f"{where}{err}") from None
    if Path(config.model).name != config.model:  # a path, not a shipped name: make it absolute
        config.model = str(path)
    return config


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


def _load_run_walk():
    """Return biped_drake.diagram.run_walk; raise RuntimeError if that module is absent."""
    try:
        from biped_drake.diagram import run_walk
    except ModuleNotFoundError as err:
        if err.name != "biped_drake.diagram":
            raise
        raise RuntimeError("biped_drake.diagram is not available (the walking diagram)") from None
    return run_walk


def walk_main(argv=None, *, run_walk=None, prog: str = "walk") -> int:
    """Run the walk command with argv (default sys.argv[1:]); return the exit status."""
    parser = build_parser(prog)
    try:
        args = parser.parse_args(argv)
        config = config_from_args(args)
    except UsageError as err:
        print(f"{prog}: error: {err} (see --help)", file=sys.stderr)
        return 2

    from biped_drake import report

    if run_walk is None:
        try:
            run_walk = _load_run_walk()
        except RuntimeError as err:
            print(f"{prog}: error: {err}", file=sys.stderr)
            return 1
    out = Path(args.out) if args.out is not None else default_out_dir()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        print(f"{prog}: error: argument --out: cannot create {out}: {err}", file=sys.stderr)
        return 2
    if args.out is None:
        _link_latest(out)

    from biped_drake.config import ConfigError

    progress = Progress(config.duration)
    try:
        log, wall_time = run_walk(config, out, progress=progress)
    except KeyboardInterrupt:
        progress.close()
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except ConfigError as err:  # a value the diagram cannot run (e.g. an unavailable plant)
        progress.close()
        flag = FLAG_OF_FIELD.get(err.field)
        where = (
            f"argument {flag}: " if flag and getattr(args, _DEST_OF_FLAG[flag]) is not None else ""
        )
        print(f"{prog}: error: {where}{err}", file=sys.stderr)
        return 2
    progress.close()

    metrics = report.compute_metrics(log, wall_time)
    report.write_results(out, log, metrics, config)
    if not args.no_figures:
        from biped_drake.robot import RobotModel

        report.write_figures(log, out, robot=RobotModel.from_file(config.model_file()))
    print(report.summary_table(metrics, config))
    print(f"results: {out}")
    if metrics["fell"]:
        print(f"{prog}: the robot fell at t = {metrics['fall_time']:.2f} s", file=sys.stderr)
        return 1
    return 0


def main() -> None:
    """Console entry point ``biped-walk``: exit with walk_main's status."""
    sys.exit(walk_main(prog=Path(sys.argv[0]).name or "walk"))
