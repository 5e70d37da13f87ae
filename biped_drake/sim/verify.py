"""DynamicsVerifier: checks the plant's Newton-Euler H and b against MultibodyPlant in a diagram.

The "MultibodyPlant used to verify mass matrices" of the design (issue 3, item 4). Every
``every`` plant steps (a periodic discrete update of period every * time_step) it reads the
plant's state [x; v], computes

  H, b = C v + g            with the robot's Newton-Euler recursion (biped_drake.model.dynamics)
  H_mbp, b_mbp              with a MultibodyPlant of the same model in its own context:
                            CalcMassMatrix, and CalcBiasTerm - CalcGravityGeneralizedForces
                            (Drake's q, v via robot.to_drake; rows/columns permuted to the
                            paper's velocity order),

and stores the relative errors max|H - H_mbp| / max|H_mbp| and max|b - b_mbp| / max|b_mbp|,
with the worst values so far, in its discrete state, copied to the output port
"relative_error" = [H error, b error, worst H error, worst b error] (no direct feedthrough).
Each check logs one line on the ``biped_drake.sim.verify`` logger (INFO; WARNING when an error
exceeds ``tolerance``).

The verification MultibodyPlant is the robot's own finalized continuous plant
(``robot.plant``), used only through this system's private context: it is never added to the
diagram, so the Simulator never integrates it (DESIGN "Drake practices").
"""

from __future__ import annotations

import logging
import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from biped_drake.model.dynamics import GRAVITY

__all__ = ["DynamicsVerifier"]

_log = logging.getLogger(__name__)


class DynamicsVerifier(LeafSystem):
    """Compares the robot's H and b with MultibodyPlant's every ``every`` plant steps.

    robot: `biped_drake.RobotModel`; time_step [s]: the plant's step; every >= 1: steps
    between checks; gravity (3,) [m/s^2]: the plant's gravity; tolerance: the relative error
    above which a check logs a warning.
    """

    def __init__(
        self, robot, time_step: float, every: int = 64, gravity=(0.0, 0.0, -GRAVITY), tolerance=1e-9
    ):
        super().__init__()
        if isinstance(time_step, bool) or not isinstance(time_step, (int, float)):
            raise TypeError(f"time_step must be a real number [s], got {type(time_step).__name__}")
        if not (math.isfinite(time_step) and time_step > 0.0):
            raise ValueError(f"time_step must be finite and > 0 [s], got {time_step}")
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)):
            raise TypeError(f"every must be an int (plant steps), got {type(every).__name__}")
        if every < 1:
            raise ValueError(f"every must be >= 1 plant step, got {every}")
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity must be a finite 3-vector [m/s^2], got {gravity!r}")
        tolerance = float(tolerance)
        if not tolerance > 0.0:
            raise ValueError(f"tolerance must be > 0, got {tolerance}")
        self.robot = robot
        self.period = float(time_step) * int(every)
        self.gravity = g
        self.tolerance = tolerance
        self._mbp = robot.plant
        self._mbp_context = self._mbp.CreateDefaultContext()
        self._perm = np.asarray(robot.velocity_permutation(), dtype=int)  # v_d = v_p[perm]
        self._nx = robot.num_positions
        g_mbp = np.asarray(self._mbp.gravity_field().gravity_vector())
        # MultibodyPlant's own gravity when it matches; otherwise the exact identity of a
        # uniform field on a floating tree: g(x) = H(x) [-gravity; 0; 0] (a rigid translation
        # of every link with acceleration -gravity), with MultibodyPlant's H.
        self._use_mbp_gravity = bool(np.array_equal(g_mbp, g))
        size = robot.num_positions + robot.num_velocities
        self._input = self.DeclareVectorInputPort("state", size)
        self._state = self.DeclareDiscreteState(4)
        self.DeclareStateOutputPort("relative_error", self._state)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._check)

    def compare(self, x, v) -> tuple[float, float]:
        """Return the relative errors (H, b) of the robot's dynamics vs MultibodyPlant at (x, v)."""
        robot = self.robot
        kin = robot.kinematics(x)
        H = robot.mass_matrix(x, kin)
        b = robot.bias(x, v, kin, self.gravity)
        q_d, v_d = robot.to_drake(x, v)
        mbp, ctx = self._mbp, self._mbp_context
        mbp.SetPositions(ctx, q_d)
        mbp.SetVelocities(ctx, v_d)
        perm = self._perm
        H_mbp = np.empty_like(H)
        H_mbp[np.ix_(perm, perm)] = mbp.CalcMassMatrix(ctx)
        b_mbp = np.empty_like(b)
        if self._use_mbp_gravity:
            b_mbp[perm] = mbp.CalcBiasTerm(ctx) - mbp.CalcGravityGeneralizedForces(ctx)
        else:
            b_mbp[perm] = mbp.CalcBiasTerm(ctx)
            b_mbp += H_mbp[:, :3] @ (-self.gravity)
        err_H = float(np.abs(H - H_mbp).max() / max(np.abs(H_mbp).max(), 1e-300))
        err_b = float(np.abs(b - b_mbp).max() / max(np.abs(b_mbp).max(), 1e-300))
        return err_H, err_b

    def _check(self, context, discrete_state) -> None:
        s = self._input.Eval(context)
        if not np.all(np.isfinite(s)):
            raise ValueError(
                f"DynamicsVerifier: non-finite state at t = {context.get_time():.9g} s"
            )
        err_H, err_b = self.compare(s[: self._nx], s[self._nx :])
        old = context.get_discrete_state(self._state).get_value()
        worst_H, worst_b = max(old[2], err_H), max(old[3], err_b)
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            [err_H, err_b, worst_H, worst_b]
        )
        level = logging.WARNING if max(err_H, err_b) > self.tolerance else logging.INFO
        _log.log(
            level,
            "t = %.6f s: Newton-Euler vs MultibodyPlant relative error H %.2e, b %.2e "
            "(worst %.2e, %.2e)",
            context.get_time(),
            err_H,
            err_b,
            worst_H,
            worst_b,
        )


# ---------------------------------------------------------------------- joint PD hold
