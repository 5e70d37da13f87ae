"""Compile (and cache) the package's numba kernels once: ``python -m biped_drake.precompile``.

The kernels (`biped_drake._jit.kernel`) compile on their first call and store the machine
code in ``__pycache__``; every later process loads it in milliseconds. Without this step the
first walk after an install would pay the compile time (tens of seconds) inside its timed
simulation loop and report a misleading real-time factor. scripts/setup_venv.sh runs it
after installing.

It drives the real code paths with their real argument types, so exactly the signatures a
walk uses are compiled: a short default walk on ImpulsePlant (standing, the first steps:
contact shortcuts, active sets, the posture QP layer, force control, swing IK), a free box
drop and slide, and the dynamics entry points on the shipped models.
"""

from __future__ import annotations

import logging
import sys
import time

import numpy as np

__all__ = ["main", "precompile"]


def precompile(duration: float = 2.0) -> float:
    """Run the kernels' code paths once; return the wall time it took [s]."""
    from biped_drake import model_path
    from biped_drake.config import WalkConfig
    from biped_drake.model.robot import RobotModel
    from biped_drake.model.terrain import Slope
    from biped_drake.sim.impulse_plant import ImpulsePlant
    from biped_drake.walking.run import run_walk

    start = time.perf_counter()
    rng = np.random.default_rng(0)
    for name in ("biped20.urdf", "biped14.urdf", "box.urdf"):
        robot = RobotModel.from_file(model_path(name))
        x, v = robot.random_state(rng)
        robot.dynamics_terms(x, v)
        robot.inverse_dynamics(x, v, v)
        kin = robot.kinematics(x)
        robot.com_jacobian(x, kin)
        robot.point_jacobians(kin, robot.contact_links[:2], np.zeros((2, 3)))
        for terrain in (None, Slope(0.1)):  # the fall monitor's flat and terrain paths
            robot.fall_signals(x, kin, terrain)
    # a box dropped on the ground and sliding (the plant's contact paths)
    from pydrake.systems.analysis import Simulator

    box = RobotModel.from_file(model_path("box.urdf"))
    plant = ImpulsePlant(box, time_step=2.0**-10, friction=0.5)
    sim = Simulator(plant)
    x0 = box.neutral_configuration(p_B=[0.0, 0.0, 0.06])
    plant.set_state(sim.get_mutable_context(), x0, np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.3]))
    sim.AdvanceTo(0.2)
    # the opt-in compiled interior point (contact.interior_point): the box's 4 bottom corners
    # sliding, with one active-set guess only so that the interior point decides
    from biped_drake.contact import ImpulseSolver

    x = box.neutral_configuration(p_B=[0.0, 0.0, 0.025])
    kin = box.kinematics(x)
    corners = box.contact_points_W(kin)
    low = np.flatnonzero(corners[:, 2] < corners[:, 2].min() + 1e-9)
    J = box.point_jacobians(kin, box.contact_links[low], corners[low])
    v = np.array([0.6, 0.8, 0.0, 0.0, 0.0, 0.0])
    dfb = -(2.0**-10) * box.bias(x, v)
    solver = ImpulseSolver(0.3, 0.0, max_active_set=1, interior_point=True)
    up = np.tile([0.0, 0.0, 1.0], (low.size, 1))
    solver.solve(box.mass_matrix(x), J, up, v, dfb, None, box.contact_links[low], corners[low])
    # the walk itself (its logger output and figures are not needed)
    run_walk(WalkConfig(duration=duration))
    return time.perf_counter() - start


def main(argv=None) -> int:
    """Console entry: compile the kernels, print the time taken; exit status 0."""
    del argv
    logging.basicConfig(level=logging.WARNING)
    wall = precompile()
    print(f"[precompile] numba kernels compiled and cached in {wall:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
