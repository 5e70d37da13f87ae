#!/usr/bin/env python3
"""Contact-model study: drop, slide and walk on ImpulsePlant and on DrakePlant (SAP).

The same robot, time step (2^-10 s), friction and contact points (the collision-box
vertices) on the paper's impulse-contact simulator (`biped_drake.ImpulsePlant`: rigid
contact, velocity-level Coulomb cone, restitution lambda) and on Drake's MultibodyPlant with
SAP (`biped_drake.DrakePlant`: compliant point contact, k = 1e6 N/m per point,
regularized friction, restitution modeled by a relaxation time). Four experiments:

- drop: the box (models/box.urdf) from --box-drop m and the biped (models/biped20.urdf,
  joint PD hold at zero) from --biped-drop m, plastic (lambda = 0), for --drop-time s:
  deepest penetration, first rebound, the rest height relative to the geometric one, the
  settle time (staying within 0.1 mm of the final height) and f_z / m g at the end;
- bounce: the box dropped from --box-drop m with restitution 0, 0.5, 1: the rebound speed
  ratio sqrt(apex / drop) (ImpulsePlant's is lambda; DrakePlant approximates it);
- slide: the box launched along x at each --slide-v0 on friction --slide-mu: the stopping
  distance and time against Coulomb's v0^2 / (2 mu g) and v0 / (mu g), and the largest lift
  of the box off the ground: both plants' friction cones are convex (velocity-level), so a
  sliding contact separates at up to mu |v_t| ("gliding"), a hop bounded by (mu v0)^2 / (2 g);
- walk: the default walk (`WalkConfig` defaults) for --walk-duration s (0 skips it):
  `biped_drake.report.compute_metrics` plus foot slip and the lowest sole corner
  (benchmarks/walk.py).

Writes into --out (default results/compare_plants): table.md (all tables), results.json and
compare_plants.png (a 2 x 2 figure: box drop, biped drop, slide, right-foot f_z in the walk),
and prints the tables. Exit status 0; 2 for bad arguments (a one-line error).

    python diagrams/compare_plants.py                         # walk 4 s, ~1 min
    python diagrams/compare_plants.py --walk-duration 10 --slide-v0 0.5 1 2
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource, VectorLogSink

from biped_drake import model_path
from biped_drake.cli import ScriptParser, nonnegative, positive
from biped_drake.model.robot import RobotModel
from biped_drake.sim.drake_plant import DrakePlant
from biped_drake.sim.impulse_plant import ImpulsePlant
from biped_drake.walking.compare import metrics_table, walk_metrics

H = 2.0**-10  # [s] the plants' time step (WalkConfig's default)
G = 9.81  # [m/s^2]
FRICTION = 0.8  # [-] drops (WalkConfig's default)
PD_KP = 300.0  # [N m/rad] biped joint PD hold; kd per joint: critically damped
SETTLE_TOL = 1e-4  # [m] settled: stays within this of the final height
STOP_SPEED = 1e-4  # [m/s] stopped (SAP's regularized friction creeps below this)
PLANTS = {"impulse": ImpulsePlant, "drake": DrakePlant}


def make_plant(name: str, robot, **kwargs):
    """Return plant `name` ("impulse" or "drake") of robot at step H."""
    return PLANTS[name](robot, time_step=H, **kwargs)


def pd_gains(robot) -> tuple[np.ndarray, np.ndarray]:
    """Return (kp, kd) (N,): kp = PD_KP, kd_j = 2 sqrt(kp I_j) (I_j: effective joint inertia)."""
    Hm = robot.mass_matrix(robot.neutral_configuration())
    inertia = 1.0 / np.diag(np.linalg.inv(Hm))[6:]
    return np.full(robot.num_joints, PD_KP), 2.0 * np.sqrt(PD_KP * inertia)


def simulate(plant, x0, v0, T, pd=False) -> dict:
    """Simulate plant from (x0, v0) for T s (zero torque, or the PD hold at 0); return logs."""
    robot = plant.robot
    N = robot.num_joints
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    if N and pd:
        kp, kd = pd_gains(robot)
        D = np.zeros((N, 18 + 2 * N))
        D[:, 12 : 12 + N] = -np.diag(kp)
        D[:, 18 + N :] = -np.diag(kd)
        ctrl = builder.AddSystem(AffineSystem(D=D, y0=np.zeros(N)))
        builder.Connect(plant.GetOutputPort("state"), ctrl.get_input_port())
        builder.Connect(ctrl.get_output_port(), plant.get_input_port())
    elif N:
        src = builder.AddSystem(ConstantVectorSource(np.zeros(N)))
        builder.Connect(src.get_output_port(), plant.get_input_port())
    sinks = {}
    for name in ("state", "foot_wrenches"):
        port = plant.GetOutputPort(name)
        sinks[name] = builder.AddSystem(VectorLogSink(port.size(), H))
        builder.Connect(port, sinks[name].get_input_port())
    sim = Simulator(builder.Build())
    context = sim.get_mutable_context()
    plant.set_state(plant.GetMyMutableContextFromRoot(context), x0, v0)
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(T)
    wall = time.perf_counter() - start
    S = sinks["state"].FindLog(context).data().T
    nx = robot.num_positions
    return {
        "t": sinks["state"].FindLog(context).sample_times(),
        "x": S[:, :nx],
        "v": S[:, nx:],
        "W": sinks["foot_wrenches"].FindLog(context).data().T,
        "wall": wall,
    }


def lowest(robot, X) -> np.ndarray:
    """Return the lowest contact-point height [m] at each configuration of X (K, 12+N)."""
    return np.array([robot.contact_points_W(robot.kinematics(x))[:, 2].min() for x in X])


def standing(robot, clearance: float) -> np.ndarray:
    """Return the neutral configuration with its lowest contact point at clearance [m]."""
    x = robot.neutral_configuration()
    return robot.neutral_configuration(p_B=(0.0, 0.0, clearance - lowest(robot, [x])[0]))


def first_apex(t, z, t_search: float) -> float:
    """Return the first maximum of z after its first minimum in t < t_search (the bounce)."""
    k0 = int(np.argmin(z[t < t_search]))
    return float(z[k0:].max())


def drop(name: str, robot, height: float, T: float) -> dict:
    """Drop robot from height [m] on plant name; return the drop metrics and the trace."""
    x0 = standing(robot, height)
    plant = make_plant(name, robot, friction=FRICTION)
    res = simulate(plant, x0, np.zeros(robot.num_velocities), T, pd=True)
    t, z = res["t"], lowest(robot, res["x"])
    t_impact = math.sqrt(2.0 * height / G)
    base = res["x"][:, 2] - (x0[2] - height)  # base height over its geometric rest height
    off = np.flatnonzero(np.abs(base - base[-1]) > SETTLE_TOL)
    settle = float(t[off[-1] + 1]) if off.size else 0.0
    fz = res["W"][:, 2::6].sum(axis=1)
    return {
        "penetration_max": float(-z.min()),
        "rebound": first_apex(t, z, t_impact + 0.1),
        "rest_offset": float(base[-1]),
        "settle_time": settle,
        "fz_over_mg": float(fz[-64:].mean() / (robot.total_mass * G)),
        "wall": res["wall"],
        "trace": (t, base),
    }


def bounce(name: str, box, height: float, restitution: float) -> float:
    """Return the box's rebound speed ratio sqrt(apex / height) for a restitution."""
    plant = make_plant(name, box, restitution=restitution, friction=FRICTION)
    t_impact = math.sqrt(2.0 * height / G)
    res = simulate(plant, standing(box, height), np.zeros(6), 2.0 * t_impact + 0.1)
    apex = first_apex(res["t"], lowest(box, res["x"]), t_impact + 0.05)
    return math.sqrt(max(apex, 0.0) / height)


def slide(name: str, box, v0: float, mu: float) -> dict:
    """Launch the box at v0 [m/s] along x on friction mu; return stop distance/time and trace."""
    t_stop = v0 / (mu * G)
    plant = make_plant(name, box, friction=mu)
    x0 = standing(box, 0.0)
    if name == "drake":
        x0[2] -= box.total_mass * G / (4 * plant.point_stiffness)  # at its static deflection
    res = simulate(plant, x0, np.array([v0, 0, 0, 0, 0, 0]), 1.5 * t_stop + 0.1)
    t, x, vx = res["t"], res["x"][:, 0] - x0[0], res["v"][:, 0]
    lift = float((res["x"][:, 2] - x0[2]).max())  # the convex cones' "gliding" hop
    moving = np.flatnonzero(np.abs(vx) >= STOP_SPEED)
    k = int(moving[-1]) + 1 if moving.size else 0
    return {
        "distance": float(x[-1]),
        "distance_ref": v0**2 / (2 * mu * G),
        "time": float(t[min(k, t.size - 1)]),
        "time_ref": t_stop,
        "lift": lift,
        "lift_bound": (mu * v0) ** 2 / (2 * G),
        "trace": (t, x),
    }


# ---------------------------------------------------------------------- output
def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def md_table(head, rows) -> str:
    """Return a GitHub markdown table."""
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def figure(path: Path, drops, slides, walks) -> Path:
    """Save the 2 x 2 comparison figure."""
    from matplotlib.figure import Figure

    colors = {"impulse": "tab:blue", "drake": "tab:orange"}
    fig = Figure(figsize=(12, 8))
    axes = fig.subplots(2, 2)
    for ax, model in ((axes[0, 0], "box"), (axes[0, 1], "biped")):
        for name in PLANTS:
            t, base = drops[model][name]["trace"]
            ax.plot(t, base * 1e3, color=colors[name], lw=1.0, label=name)
        ax.set_ylim(-0.5, 2.0)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("base height over rest [mm]")
        ax.set_title(f"{model} drop (plastic): approach, impact, rest")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    ax = axes[1, 0]
    for v0, per in slides.items():
        for name in PLANTS:
            t, x = per[name]["trace"]
            label = name if v0 == min(slides) else None
            ax.plot(t, x * 1e3, color=colors[name], lw=1.0, label=label)
        ref = per["impulse"]["distance_ref"]
        ax.axhline(ref * 1e3, color="k", ls=":", lw=0.8)
        ax.text(0.0, ref * 1e3, f" v0 = {v0:g} m/s: v0^2 / 2 mu g", fontsize="x-small", va="bottom")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("x [mm]")
    ax.set_title("box slide: position, and Coulomb stopping distance (dotted)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    ax = axes[1, 1]
    if walks:
        for name, log in walks.items():
            t = log["t"]
            window = (t >= t[-1] - 2.0) if t[-1] > 3.0 else np.full(t.shape, True)
            fz = log["wrench_right"][window, 2]
            ax.plot(t[window], fz, color=colors[name], lw=0.8, label=name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("right foot f_z [N]")
        ax.set_title("walk: right-foot normal force (last 2 s)")
        ax.legend(fontsize="small")
    else:
        ax.text(0.5, 0.5, "walk skipped (--walk-duration 0)", ha="center", va="center")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


# ---------------------------------------------------------------------- command line
def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser (errors: one line, exit status 2)."""
    pos, nonneg = positive, nonnegative
    p = ScriptParser(prog="compare_plants.py", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/compare_plants"), help="output folder")
    p.add_argument("--box-drop", type=pos, default=0.1, help="box drop height [m] (0.1)")
    p.add_argument("--biped-drop", type=pos, default=0.02, help="biped drop height [m] (0.02)")
    p.add_argument("--drop-time", type=pos, default=1.5, help="simulated drop time [s] (1.5)")
    p.add_argument("--slide-v0", type=pos, nargs="+", default=[0.5, 1.0], help="[m/s] (0.5 1)")
    p.add_argument("--slide-mu", type=pos, default=0.5, help="slide friction (0.5)")
    p.add_argument("--walk-duration", type=nonneg, default=4.0, help="walk [s], 0 skips (4)")
    return p


def main(argv=None) -> int:
    """Run the study; return the exit status."""
    args = build_parser().parse_args(argv)
    box = RobotModel.from_file(model_path("box.urdf"))
    biped = RobotModel.from_file(model_path("biped20.urdf"))
    started = time.perf_counter()
    tables, results = [], {}

    drops = {
        "box": {n: drop(n, box, args.box_drop, args.drop_time) for n in PLANTS},
        "biped": {n: drop(n, biped, args.biped_drop, args.drop_time) for n in PLANTS},
    }
    rows = []
    for model, per in drops.items():
        height = args.box_drop if model == "box" else args.biped_drop
        for name, m in per.items():
            rows.append([
                model, f"{height:g}", name, f"{m['penetration_max'] * 1e3:.3f}",
                f"{m['rebound'] * 1e3:.3f}", f"{m['rest_offset'] * 1e6:.1f}",
                f"{m['settle_time']:.3f}", f"{m['fz_over_mg']:.6f}", f"{m['wall']:.2f}",
            ])  # fmt: skip
    tables.append(
        "Drop (plastic, friction 0.8; biped under a joint PD hold):\n\n"
        + md_table(
            [
                "model",
                "drop [m]",
                "plant",
                "max penetration [mm]",
                "rebound (<0: stayed down) [mm]",
                "rest offset [um]",
                "settle time [s]",
                "f_z / m g",
                "wall [s]",
            ],
            rows,
        )  # fmt: skip
    )
    results["drop"] = {
        model: {n: {k: v for k, v in m.items() if k != "trace"} for n, m in per.items()}
        for model, per in drops.items()
    }

    ratios = {e: {n: bounce(n, box, args.box_drop, e) for n in PLANTS} for e in (0.0, 0.5, 1.0)}
    tables.append(
        f"Bounce (box from {args.box_drop:g} m): rebound speed ratio sqrt(apex / drop):\n\n"
        + md_table(
            ["restitution", "impulse", "drake"],
            [[f"{e:g}", f"{r['impulse']:.3f}", f"{r['drake']:.3f}"] for e, r in ratios.items()],
        )
    )
    results["bounce"] = {str(e): r for e, r in ratios.items()}

    slides = {v0: {n: slide(n, box, v0, args.slide_mu) for n in PLANTS} for v0 in args.slide_v0}
    rows = []
    for v0, per in slides.items():
        ref = per["impulse"]
        row = [f"{v0:g}", f"{ref['distance_ref'] * 1e3:.2f}"]
        for name in PLANTS:
            d = per[name]["distance"]
            row.append(f"{d * 1e3:.2f} ({100 * (d / ref['distance_ref'] - 1):+.2f} %)")
        row.append(f"{ref['time_ref']:.4f}")
        row += [f"{per[name]['time']:.4f}" for name in PLANTS]
        row.append(f"{ref['lift_bound'] * 1e3:.2f}")
        row += [f"{per[name]['lift'] * 1e3:.2f}" for name in PLANTS]
        rows.append(row)
    tables.append(
        f"Slide (box, mu = {args.slide_mu:g}): stopping distance, time and lift vs Coulomb:\n\n"
        + md_table(
            [
                "v0 [m/s]",
                "v0^2/(2 mu g) [mm]",
                "impulse [mm]",
                "drake [mm]",
                "v0/(mu g) [s]",
                "impulse [s]",
                "drake [s]",
                "(mu v0)^2/(2 g) [mm]",
                "impulse lift [mm]",
                "drake lift [mm]",
            ],
            rows,
        )  # fmt: skip
    )
    results["slide"] = {
        str(v0): {n: {k: v for k, v in m.items() if k != "trace"} for n, m in per.items()}
        for v0, per in slides.items()
    }

    walks = {}
    if args.walk_duration > 0:
        metrics = {}
        for name in PLANTS:
            walks[name], metrics[name] = walk_metrics(name, args.walk_duration, biped)
        ratio = metrics["impulse"]["wall_time"] / metrics["drake"]["wall_time"]
        tables.append(
            f"Walk ({args.walk_duration:g} s, WalkConfig defaults):\n\n"
            + "```\n"
            + metrics_table(metrics)
            + f"\n\nwall-time ratio impulse / drake = {ratio:.3f}\n```"
        )
        results["walk"] = {
            n: {k: v for k, v in m.items() if k != "touchdown_times"} for n, m in metrics.items()
        }

    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    text = "\n\n".join(tables) + "\n"
    (out / "table.md").write_text(text)
    (out / "results.json").write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    fig = figure(out / "compare_plants.png", drops, slides, walks)
    print(text)
    print(f"wrote {out / 'table.md'}, {out / 'results.json'}, {fig}")
    print(f"total wall time {time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
