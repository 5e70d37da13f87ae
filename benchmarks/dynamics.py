#!/usr/bin/env python3
"""Per-call time of our Newton-Euler H and b against MultibodyPlant's, in one run.

    .venv/bin/python benchmarks/dynamics.py [--models biped14.urdf biped20.urdf]
                                            [--states 10] [--batches 15] [--batch-time 0.05]

For each model, on the same seeded random states (base anywhere, any attitude, joints in
+-1.5 rad, random velocities), it times with time.perf_counter:

  ours   robot.mass_matrix(x)   public call: check_x + kinematics + H, plus the robot's memo
                                bookkeeping (consecutive calls use different states, so the
                                memo never hits)
         robot.bias(x, v)       public call: check_x, check_v + kinematics + rnea (b = Cv + g)
         dynamics.kinematics    link poses, S, spatial inertias
         dynamics.mass_matrix(kin), dynamics.rnea(kin, v, None, g)
                                the hot-path pieces on a precomputed Kinematics (a fresh one
                                per call, made outside the timing, so the link Jacobians that
                                H and b share are computed inside each call)
         step: kinematics + H + b   the three separate calls on one state
         dynamics.dynamics_terms(tree, x, v, g)
                                the fused call: kinematics, H and b in one kernel call
                                (the plant's and controller's hot path)
  Drake  CalcMassMatrix, CalcMassMatrixViaInverseDynamics, CalcBiasTerm (C v, no gravity)
         "warm": the state is set once per state outside the timed loop, so the repeated
           calls reuse Drake's cached kinematics (positions, velocities, composite inertias):
           the counterpart of our pieces on a precomputed Kinematics;
         "cold": SetPositions (AndVelocities) inside the timed loop, so every call recomputes
           Drake's kinematics: the counterpart of our public calls;
         "H + b (cold)": SetPositionsAndVelocities, then the mass matrix (either method) and
           CalcBiasTerm: the counterpart of the fused call.

Each time is the median over --batches batches of the per-call time (a batch's time over its
calls; a batch runs about --batch-time s). The batches go round-robin over all calls of a
model and each ratio is the median of the ratios within a round, so a change of load on a
shared machine hits both sides alike; the spread (25th-75th percentile) is printed too.
Drake's calls go through pybind11 and return numpy arrays, as ours do. Targets (biped20):
robot.mass_matrix(x) within 2x of CalcMassMatrixViaInverseDynamics, and the fused call
dynamics_terms within 20 us.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time

import numpy as np


def _random_states(robot, num: int, seed: int):
    """Return [(x, v, q_drake, v_drake)]: seeded random paper states and their Drake twins."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(num):
        x, v = robot.random_state(rng)
        q_d, v_d = robot.to_drake(x, v)
        out.append((x, v, q_d, v_d))
    return out


def _calibrate(run_batch, batch_time: float) -> int:
    """Return the repetitions that make run_batch(reps) take about batch_time seconds."""
    run_batch(1)  # warm up
    reps = 1
    while True:
        dt = run_batch(reps)
        if dt >= 0.2 * batch_time or reps >= 1 << 20:
            break
        reps *= 4
    return max(1, round(reps * batch_time / max(dt, 1e-9)))


def per_call_times(cases: dict, calls: int, batches: int, batch_time: float) -> dict:
    """Return {label: per-call times [s] of `batches` batches} for the cases {label: run}.

    run(reps) makes reps * calls calls and returns the seconds they took (so that any setup
    it does is left out). The batches go round-robin over the cases, so a change of the
    machine's load hits all of them alike.
    """
    reps = {label: _calibrate(run, batch_time) for label, run in cases.items()}
    out = {label: np.empty(batches) for label in cases}
    for b in range(batches):
        for label, run in cases.items():
            out[label][b] = run(reps[label]) / (reps[label] * calls)
    return out


def bench_model(name: str, num_states: int, batches: int, batch_time: float, seed: int) -> dict:
    """Return {label: per-call times [s]} for one model, ours and Drake's."""
    from biped_drake import model_path
    from biped_drake.model import dynamics
    from biped_drake.model.robot import RobotModel

    robot = RobotModel.from_file(model_path(name))
    tree, plant, ctx = robot.tree, robot.plant, robot.plant_context
    states = _random_states(robot, num_states, seed)
    xs = [s[0] for s in states]
    vs = [s[1] for s in states]
    qs = [s[2] for s in states]
    qvs = [np.concatenate([s[2], s[3]]) for s in states]
    kins = [dynamics.kinematics(tree, x) for x in xs]
    g = dynamics.GRAVITY_W
    n = len(states)

    # Sanity: both sides compute the same H (to 1e-10 relative), separate and fused.
    perm = robot.velocity_permutation()
    for q_d, kin, x, v in zip(qs, kins, xs, vs, strict=True):
        plant.SetPositions(ctx, q_d)
        H_d = np.empty((robot.num_velocities,) * 2)
        H_d[np.ix_(perm, perm)] = plant.CalcMassMatrix(ctx)
        for H in (dynamics.mass_matrix(kin), dynamics.dynamics_terms(tree, x, v, g)[1]):
            err = np.abs(H - H_d).max() / np.abs(H_d).max()
            if err > 1e-10:
                raise RuntimeError(f"{name}: H differs from MultibodyPlant's by {err:.1e}")

    def ours(fn):
        def run(reps):
            t0 = time.perf_counter()
            for _ in range(reps):
                for i in range(n):
                    fn(i)
            return time.perf_counter() - t0

        return run

    def ours_on_kin(fn):
        def run(reps):
            # Fresh Kinematics (the same arrays, no cached link Jacobians), made untimed; each
            # is dropped after its call (pop), so its Jacobians are freed as in a simulation.
            pool = [(dataclasses.replace(k), i) for _ in range(reps) for i, k in enumerate(kins)]
            pool.reverse()
            pop = pool.pop
            t0 = time.perf_counter()
            while pool:
                fn(*pop())
            return time.perf_counter() - t0

        return run

    def drake_warm(fn):
        def run(reps):
            dt = 0.0
            for _, _, q_d, v_d in states:
                plant.SetPositions(ctx, q_d)  # untimed: once per state
                plant.SetVelocities(ctx, v_d)
                t0 = time.perf_counter()
                for _ in range(reps):
                    fn(ctx)
                dt += time.perf_counter() - t0
            return dt

        return run

    def drake_cold(fn, with_velocities):
        def run(reps):
            t0 = time.perf_counter()
            for _ in range(reps):
                for i in range(n):
                    if with_velocities:
                        plant.SetPositionsAndVelocities(ctx, qvs[i])
                    else:
                        plant.SetPositions(ctx, qs[i])
                    fn(ctx)
            return time.perf_counter() - t0

        return run

    def step(i):
        kin = dynamics.kinematics(tree, xs[i])
        dynamics.mass_matrix(kin)
        dynamics.rnea(kin, vs[i], None, g)

    def drake_h_and_b(calc_mass_matrix):
        def run(reps):
            t0 = time.perf_counter()
            for _ in range(reps):
                for i in range(n):
                    plant.SetPositionsAndVelocities(ctx, qvs[i])
                    calc_mass_matrix(ctx)
                    plant.CalcBiasTerm(ctx)
            return time.perf_counter() - t0

        return run

    cases = {
        "robot.mass_matrix(x)": ours(lambda i: robot.mass_matrix(xs[i])),
        "robot.bias(x, v)": ours(lambda i: robot.bias(xs[i], vs[i])),
        "dynamics.kinematics(tree, x)": ours(lambda i: dynamics.kinematics(tree, xs[i])),
        "dynamics.mass_matrix(kin)": ours_on_kin(lambda k, i: dynamics.mass_matrix(k)),
        "dynamics.rnea(kin, v, None, g)": ours_on_kin(
            lambda k, i: dynamics.rnea(k, vs[i], None, g)
        ),
        "step: kinematics + H + b": ours(step),
        "dynamics.dynamics_terms(tree, x, v, g)": ours(
            lambda i: dynamics.dynamics_terms(tree, xs[i], vs[i], g)
        ),
        "CalcMassMatrix (warm)": drake_warm(plant.CalcMassMatrix),
        "CalcMassMatrixViaInverseDynamics (warm)": drake_warm(
            plant.CalcMassMatrixViaInverseDynamics
        ),
        "CalcBiasTerm (warm)": drake_warm(plant.CalcBiasTerm),
        "SetPositions + CalcMassMatrix (cold)": drake_cold(plant.CalcMassMatrix, False),
        "SetPositions + CalcMassMatrixViaInverseDynamics (cold)": drake_cold(
            plant.CalcMassMatrixViaInverseDynamics, False
        ),
        "SetPositionsAndVelocities + CalcBiasTerm (cold)": drake_cold(plant.CalcBiasTerm, True),
        "CalcMassMatrix + CalcBiasTerm: H + b (cold)": drake_h_and_b(plant.CalcMassMatrix),
        "CalcMassMatrixViaInverseDynamics + CalcBiasTerm: H + b (cold)": drake_h_and_b(
            plant.CalcMassMatrixViaInverseDynamics
        ),
    }
    return per_call_times(cases, n, batches, batch_time)


# (ours, Drake) pairs of the ratio table.
RATIOS = [
    ("robot.mass_matrix(x)", "CalcMassMatrixViaInverseDynamics (warm)"),
    ("robot.mass_matrix(x)", "SetPositions + CalcMassMatrixViaInverseDynamics (cold)"),
    ("robot.mass_matrix(x)", "CalcMassMatrix (warm)"),
    ("robot.mass_matrix(x)", "SetPositions + CalcMassMatrix (cold)"),
    ("dynamics.mass_matrix(kin)", "CalcMassMatrixViaInverseDynamics (warm)"),
    ("dynamics.mass_matrix(kin)", "CalcMassMatrix (warm)"),
    ("robot.bias(x, v)", "CalcBiasTerm (warm)"),
    ("robot.bias(x, v)", "SetPositionsAndVelocities + CalcBiasTerm (cold)"),
    ("dynamics.rnea(kin, v, None, g)", "CalcBiasTerm (warm)"),
    ("dynamics.dynamics_terms(tree, x, v, g)", "CalcMassMatrix + CalcBiasTerm: H + b (cold)"),
    (
        "dynamics.dynamics_terms(tree, x, v, g)",
        "CalcMassMatrixViaInverseDynamics + CalcBiasTerm: H + b (cold)",
    ),
]
TARGET = ("biped20.urdf", "robot.mass_matrix(x)", "CalcMassMatrixViaInverseDynamics (warm)")
FUSED_TARGET = ("biped20.urdf", "dynamics.dynamics_terms(tree, x, v, g)", 20e-6)  # [s]


def ratio(times: dict, a: str, b: str) -> float:
    """Return the median over batch rounds of time a / time b (same-round batches)."""
    return float(np.median(times[a] / times[b]))


def format_tables(results: dict) -> str:
    """Return the timing table and the ratio table (ours/Drake) as text."""
    lines = ["per-call time [us]: median over batches (25th-75th percentile)", ""]
    models = list(results)
    labels = list(next(iter(results.values())))
    width = max(len(s) for s in labels)
    lines.append(f"{'call':{width}s}  " + "  ".join(f"{m:>22s}" for m in models))
    for label in labels:
        cells = []
        for m in models:
            t = results[m][label] * 1e6
            q1, med, q3 = np.percentile(t, [25, 50, 75])
            cells.append(f"{med:8.1f} ({q1:6.1f}-{q3:6.1f})")
        lines.append(f"{label:{width}s}  " + "  ".join(f"{c:>22s}" for c in cells))
    lines += ["", "ratios ours / Drake: median over the rounds of batches", ""]
    w1 = max(len(a) for a, _ in RATIOS)
    w2 = max(len(b) for _, b in RATIOS)
    lines.append(f"{'ours':{w1}s}  {'Drake':{w2}s}  " + "  ".join(f"{m:>12s}" for m in models))
    for a, b in RATIOS:
        cells = [ratio(results[m], a, b) for m in models]
        lines.append(f"{a:{w1}s}  {b:{w2}s}  " + "  ".join(f"{c:12.2f}" for c in cells))
    model, a, b = TARGET
    if model in results:
        r = ratio(results[model], a, b)
        verdict = "met" if r <= 2.0 else "NOT met"
        lines += ["", f"target ({model}: {a} <= 2 x {b}): {r:.2f} x, {verdict}"]
    model, a, limit = FUSED_TARGET
    if model in results:
        t = float(np.median(results[model][a]))
        verdict = "met" if t <= limit else "NOT met"
        lines.append(f"target ({model}: {a} <= {limit * 1e6:.0f} us): {t * 1e6:.1f} us, {verdict}")
    return "\n".join(lines)


def main(argv=None) -> int:
    """Run the benchmark, print the tables; return the exit status."""
    p = argparse.ArgumentParser(
        prog="dynamics.py",
        description="Time our Newton-Euler H and b against MultibodyPlant's (see the module "
        "docstring for what each call includes).",
    )
    p.add_argument("--models", nargs="+", default=["biped14.urdf", "biped20.urdf"])
    p.add_argument("--states", type=int, default=10, help="random states per model (10)")
    p.add_argument("--batches", type=int, default=15, help="timed batches per call (15)")
    p.add_argument("--batch-time", type=float, default=0.05, help="seconds per batch (0.05)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random states (0)")
    args = p.parse_args(argv)
    if args.states < 2:
        p.error("--states must be >= 2 (consecutive calls must differ, see the memo)")
    if args.batches < 1 or not args.batch_time > 0:
        p.error("--batches must be >= 1 and --batch-time > 0")

    from importlib.metadata import version

    from biped_drake import model_path
    from biped_drake.model import dynamics

    for m in args.models:
        try:
            model_path(m)
        except FileNotFoundError as e:
            p.error(f"--models: {e}")

    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"drake {version('drake')}, {os.cpu_count()} CPUs, "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; dynamics: {dynamics.__file__}"
    )
    print(
        f"{args.states} states per model, {args.batches} batches of ~{args.batch_time} s, "
        f"seed {args.seed}"
    )
    t0 = time.perf_counter()
    results = {
        m: bench_model(m, args.states, args.batches, args.batch_time, args.seed)
        for m in args.models
    }
    print()
    print(format_tables(results))
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
