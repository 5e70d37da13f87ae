#!/usr/bin/env python3
"""Load a robot model and print what it is, and how well our dynamics match MultibodyPlant.

    python diagrams/robot_info.py [--model FILE] [--states N] [--seed S]

Prints the model's total mass; its revolute joints in theta order, with position limits,
effort limits and viscous damping (Eq 62); its links with their masses; its feet (the sole
of each collision box); the number of contact points; and the largest relative difference
of our Newton-Euler H and b = C v + g against MultibodyPlant's (CalcMassMatrix,
CalcMassMatrixViaInverseDynamics; CalcBiasTerm - CalcGravityGeneralizedForces), over N
seeded random states (base anywhere, any attitude, joints in +-1.5 rad, random velocities).

--model is a path, or the name of a shipped model (biped20.urdf, biped14.urdf, box.urdf);
the default is the paper's 20-axis humanoid, biped20.urdf.

Exit status: 0 the model loaded and H, b match to 1e-10 relative; 1 they do not; 2 bad flags
or values, or a missing or unloadable model file (one line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

PROG = "robot_info.py"
RTOL = 1e-10  # both sides are exact recursions in double precision (~1e-15 observed)


class UsageError(Exception):
    """Bad command line, values or model file: one line on stderr, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors raise UsageError instead of printing usage and exiting."""

    def error(self, message):
        raise UsageError(message)


def _positive_int(text: str) -> int:
    """Return text as an int >= 1, or raise argparse.ArgumentTypeError."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _int(text: str) -> int:
    """Return text as an int, or raise argparse.ArgumentTypeError."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser (its errors raise UsageError)."""
    p = _Parser(
        prog=PROG,
        description="Print a robot model's mass, joints, links, feet and contact points, and "
        "the largest relative difference of our H and b against MultibodyPlant's.",
        epilog="Exit status: 0 ok, 1 H or b differ by more than 1e-10 relative, 2 bad arguments.",
    )
    p.add_argument(
        "--model", metavar="FILE", help="model file, or a shipped name (default biped20.urdf)"
    )
    p.add_argument("--states", type=_positive_int, default=5, metavar="N", help="random states (5)")
    p.add_argument("--seed", type=_int, default=0, metavar="S", help="seed of the states (0)")
    return p


def resolve_model(arg: str | None) -> Path:
    """Return the model file of --model: a path, or a shipped model's name; raise UsageError."""
    from biped_drake import model_path, models_dir

    try:
        if arg is None:
            return model_path("biped20.urdf")
        path = Path(arg)
        if path.is_file():
            return path
        if path.name == arg and (models_dir() / arg).is_file():
            return models_dir() / arg
    except FileNotFoundError as e:  # no shipped models folder
        raise UsageError(f"argument --model: {e}") from None
    raise UsageError(f"argument --model: model file not found: {arg}")


def random_states(robot, num: int, seed: int):
    """Return [(x, v)]: seeded random paper states (any attitude, joints within +-1.5 rad)."""
    rng = np.random.default_rng(seed)
    return [robot.random_state(rng) for _ in range(num)]


def compare_with_plant(robot, states) -> dict:
    """Return the max relative differences {name: value} of H and b against MultibodyPlant."""
    plant, ctx = robot.plant, robot.plant_context
    perm = robot.velocity_permutation()
    nv = robot.num_velocities

    def paper(M):  # M_drake = M_paper[perm][:, perm]
        out = np.empty_like(M)
        if M.ndim == 1:
            out[perm] = M
        else:
            out[np.ix_(perm, perm)] = M
        return out

    def rel(a, b):
        return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))

    err = {"H_mm": 0.0, "H_id": 0.0, "b": 0.0}
    for x, v in states:
        q_d, v_d = robot.to_drake(x, v)
        plant.SetPositions(ctx, q_d)
        plant.SetVelocities(ctx, v_d)
        H = np.array(robot.mass_matrix(x))
        b = np.array(robot.bias(x, v))
        assert H.shape == (nv, nv)
        err["H_mm"] = max(err["H_mm"], rel(H, paper(plant.CalcMassMatrix(ctx))))
        err["H_id"] = max(err["H_id"], rel(H, paper(plant.CalcMassMatrixViaInverseDynamics(ctx))))
        b_ref = plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)
        err["b"] = max(err["b"], rel(b, paper(b_ref)))
    return err


def report(robot, path: Path, err: dict, num_states: int, seed: int) -> str:
    """Return the printed description of the robot and of the comparison."""
    lines = [f"model: {path}", f"total mass: {robot.total_mass:.6g} kg"]
    N = robot.num_joints
    lines.append(f"joints: {N} revolute (theta order)")
    if N:
        w = max(len(s) for s in robot.joint_names)
        lines.append(
            f"  {'#':>2}  {'name':{w}s}  {'lower [rad]':>11}  {'upper [rad]':>11}  "
            f"{'effort [N m]':>12}  {'damping [N m s/rad]':>19}"
        )
        for k, name in enumerate(robot.joint_names):
            lines.append(
                f"  {k:2d}  {name:{w}s}  {robot.joint_lower[k]:11.4g}  "
                f"{robot.joint_upper[k]:11.4g}  {robot.joint_effort[k]:12.4g}  "
                f"{robot.damping[k]:19.4g}"
            )
    lines.append(f"links: {robot.tree.num_links}")
    w = max(len(s) for s in robot.link_names)
    for name, m in zip(robot.link_names, robot.tree.mass, strict=True):
        lines.append(f"  {name:{w}s}  {m:8.4g} kg")
    lines.append(f"feet: {len(robot.feet)}")
    for foot in robot.feet:
        lines.append(
            f"  {foot.name}: sole {2 * foot.half_length:.4g} x {2 * foot.half_width:.4g} m "
            f"(length x width)"
        )
    lines.append(f"contact points: {len(robot.contact_links)}")
    lines.append(
        f"our dynamics vs MultibodyPlant, max relative difference over {num_states} random "
        f"states (seed {seed}):"
    )
    rows = [
        ("H vs CalcMassMatrix", err["H_mm"]),
        ("H vs CalcMassMatrixViaInverseDynamics", err["H_id"]),
        ("b vs CalcBiasTerm - CalcGravityGeneralizedForces", err["b"]),
    ]
    w = max(len(label) for label, _ in rows)
    lines += [f"  {label + ':':{w + 1}s} {value:.2e}" for label, value in rows]
    return "\n".join(lines)


def main(argv=None) -> int:
    """Run the command; return the exit status (0 ok, 1 mismatch, 2 bad arguments)."""
    try:
        args = build_parser().parse_args(argv)
        path = resolve_model(args.model)
        from biped_drake.model.robot import RobotModel

        robot = RobotModel.from_file(path)
    except UsageError as e:
        return _fail(str(e))
    except (FileNotFoundError, ValueError) as e:  # missing or unloadable model file
        return _fail(f"argument --model: {e}")
    err = compare_with_plant(robot, random_states(robot, args.states, args.seed))
    try:
        print(report(robot, path, err, args.states, args.seed), flush=True)
    except BrokenPipeError:  # e.g. piped into head: not an error of ours
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (keep Python's exit flush quiet)
    worst = max(err.values())
    if not worst <= RTOL:
        print(
            f"{PROG}: H or b differ from MultibodyPlant's by {worst:.2e} > {RTOL:g}",
            file=sys.stderr,
        )
        return 1
    return 0


def _fail(message: str) -> int:
    """Print one error line on stderr; return the exit status 2."""
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
