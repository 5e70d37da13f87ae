#!/usr/bin/env python3
"""Benchmark: the default walk on ImpulsePlant and on DrakePlant (MultibodyPlant, SAP), one run.

The same configuration (`biped_drake.config.WalkConfig` defaults: the paper's 0.25 m/s,
0.5 s/step, 10 s) is walked once with `config.plant = "impulse"` (the paper's simulator) and
once with `config.plant = "drake"` (`biped_drake.DrakePlant`: a discrete
MultibodyPlant with SAP, contact at the same sole corners, the same friction and time step),
by `biped_drake.run_walk`, which times the simulation loop only (not the build).
Printed side by side: wall time, real-time factor (simulated / wall time), the wall-time
ratio impulse / drake (the issue's target: <= 1.0, the paper's simulator no slower than
Drake's), and the metrics of `biped_drake.report.compute_metrics` with two contact metrics
(`biped_drake.report.metrics.foot_slip` and `lowest_contact_point`):

- foot slip [mm]: the largest horizontal displacement of a supporting sole's center from
  where it was at the start of its support phase (a phase: consecutive samples in which the
  schedule has that foot in support and it carries more than 5 % of the weight);
- lowest sole corner [mm]: the minimum height over the run of the robot's contact points
  (the collision-box vertices): negative = penetration into the ground.

The floor diagram (issue "Speed"): the walking diagram's systems, ports, event periods and
loggers, each LeafSystem replaced by one that does no work (its updates return at once, its
outputs copy zero state or evaluate an input and return zeros), simulated over the same
time: the cost of Drake's framework and of the Python callbacks alone. The walk's cost per
plant tick is printed as a multiple of the floor's (target <= 2.5). And the whole command
`python diagrams/walk.py --duration D` (start-up, the walk, figures and replay) is timed as
a process (target <= 4 s for 10 s).

Exit status 0; 2 for bad arguments (a one-line error).

    python benchmarks/walk.py [--duration 10] [--repeat 1] [--plants impulse drake]
                              [--no-floor] [--no-process] [--json results/walk_benchmark.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from biped_drake.cli import ScriptParser, positive, positive_int
from biped_drake.config import WalkConfig
from biped_drake.model.robot import RobotModel
from biped_drake.walking.compare import metrics_table, walk_metrics
from biped_drake.walking.diagram import build_walking_diagram

ROOT = Path(__file__).resolve().parents[1]
COMPUTED = {"joint_torque", "fall_signals"}  # outputs computed from inputs (not state copies)


class NullSystem(LeafSystem):
    """A LeafSystem with another's ports that does no work: its periodic events (period
    [s], kind "update" or "publish") return at once; a state output copies zero state; a
    computed output evaluates the first input and returns zeros."""

    def __init__(self, real: LeafSystem, events: list[tuple[float, str]]):
        super().__init__()
        self._inputs = [
            self.DeclareVectorInputPort(real.get_input_port(i).get_name(),
                                        real.get_input_port(i).size())
            for i in range(real.num_input_ports())
        ]  # fmt: skip
        for i in range(real.num_output_ports()):
            port = real.get_output_port(i)
            if port.get_name() in COMPUTED:
                self.DeclareVectorOutputPort(port.get_name(), BasicVector(port.size()),
                                             self._calc_computed)  # fmt: skip
            else:
                state = self.DeclareDiscreteState(port.size())
                self.DeclareStateOutputPort(port.get_name(), state)
        for period, kind in events:
            if kind == "update":
                self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._noop_update)
            else:
                self.DeclarePeriodicPublishEvent(period, 0.0, self._noop_publish)

    def _noop_update(self, context, discrete_state):
        pass

    def _noop_publish(self, context):
        pass

    def _calc_computed(self, context, output):
        if self._inputs:
            self._inputs[0].Eval(context)
        output.SetFromVector(np.zeros(output.size()))


def floor_diagram(config: WalkConfig):
    """Return the floor diagram of the walking diagram of config (see the module docstring)."""
    wd = build_walking_diagram(config)
    h, ticks = config.time_step, config.control_ticks
    events = {  # the walking diagram's LeafSystems' periodic events (period, kind)
        "plant": [(h, "update")],
        "footstep_planner": [(h, "update")],
        "posture_controller": [(h, "update")],
        "leg_controller": [(h, "update")],
        "fall_monitor": [(h * ticks, "publish")],
        "dynamics_verifier": [(h * config.verify_every, "update")],
        "pushes": [],
    }
    builder = DiagramBuilder()
    nulls = {}
    for system in wd.diagram.GetSystems():
        name = system.get_name()
        if name in events:
            nulls[name] = builder.AddSystem(NullSystem(system, events[name]))
            nulls[name].set_name(name)
    for (dst, i), (src, o) in wd.diagram.connection_map().items():
        if src.get_name() not in nulls:
            continue
        port = nulls[src.get_name()].get_output_port(int(o))
        if dst.get_name() in nulls:
            builder.Connect(port, nulls[dst.get_name()].get_input_port(int(i)))
        else:  # a logger: the same period
            LogVectorOutput(port, builder, config.control_period)
    return builder.Build()


def time_floor(config: WalkConfig) -> float:
    """Return the wall time [s] of the floor diagram simulated over config.duration."""
    sim = Simulator(floor_diagram(config))
    sim.Initialize()
    start = time.perf_counter()
    sim.AdvanceTo(config.duration)
    return time.perf_counter() - start


def time_process(duration: float) -> float:
    """Return the wall time [s] of `python diagrams/walk.py --duration D` as a process."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, str(ROOT / "diagrams" / "walk.py"), "--duration", f"{duration:g}",
             "--out", str(Path(tmp) / "run")],
            check=True, capture_output=True,
        )  # fmt: skip
        return time.perf_counter() - start


PLANTS = ("impulse", "drake")


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser (errors: one line, exit status 2)."""
    p = ScriptParser(prog="walk.py", description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=positive, default=10.0, help="simulated s (10)")
    p.add_argument(
        "--repeat", type=positive_int, default=1, help="runs per plant, best wall time kept (1)"
    )
    p.add_argument(
        "--plants", nargs="+", choices=PLANTS, default=list(PLANTS), help="plants to walk (both)"
    )
    p.add_argument("--json", type=Path, default=None, help="also write the metrics to this file")
    p.add_argument("--no-floor", action="store_true", help="skip the floor diagram")
    p.add_argument("--no-process", action="store_true", help="skip timing the whole command")
    return p


def main(argv=None) -> int:
    """Run the benchmark; return the exit status."""
    args = build_parser().parse_args(argv)
    plants = [n for n in PLANTS if n in args.plants]
    robot = RobotModel.from_file(WalkConfig().model_file())
    print(f"walk benchmark: {args.duration:g} s default walk, repeat {args.repeat}")
    results: dict = {}
    for _ in range(args.repeat):
        for name in plants:  # interleaved, so drifts of the machine hit both alike
            _, m = walk_metrics(name, args.duration, robot)
            if name not in results or m["wall_time"] < results[name]["wall_time"]:
                results[name] = m
            print(f"  {name:8s} wall {m['wall_time']:.2f} s", flush=True)
    print()
    print(metrics_table(results))
    if len(results) == 2:
        ratio = results["impulse"]["wall_time"] / results["drake"]["wall_time"]
        verdict = "met" if ratio <= 1.0 else "not met"
        print(f"\nwall-time ratio impulse / drake = {ratio:.3f} (target <= 1.0: {verdict})")
        verdict = "met" if ratio <= 0.25 else "not met"
        print(f"  (issue 15 target <= 0.25: {verdict})")
    if "impulse" in results:
        rtf = results["impulse"]["real_time_factor"]
        verdict = "met" if rtf >= 10.0 else "not met"
        print(f"impulse plant loop real-time factor = {rtf:.2f} (target >= 10: {verdict})")
        if not args.no_floor:
            config = WalkConfig(duration=args.duration)
            floor = min(time_floor(config) for _ in range(args.repeat))
            n = round(args.duration / config.time_step)
            walk = results["impulse"]["wall_time"]
            print(
                f"per plant tick: walk {1e6 * walk / n:.1f} us, floor diagram {1e6 * floor / n:.1f}"
                f" us: {walk / floor:.2f} x the floor (target <= 2.5: "
                f"{'met' if walk / floor <= 2.5 else 'not met'})"
            )
    if not args.no_process:
        whole = min(time_process(args.duration) for _ in range(args.repeat))
        print(
            f"whole `python diagrams/walk.py --duration {args.duration:g}` (start-up, walk, "
            f"figures, replay): {whole:.2f} s (target <= 4 s for 10 s: "
            f"{'met' if whole <= 4.0 else 'not met'})"
        )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        keep = {n: {k: m[k] for k in m if k != "touchdown_times"} for n, m in results.items()}
        args.json.write_text(json.dumps(keep, indent=2, sort_keys=True))
        print(f"metrics written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
