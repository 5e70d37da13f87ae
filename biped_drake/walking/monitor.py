"""FallMonitor: the walking run's watch for a fall, as a LeafSystem (DESIGN "How a run ends").

Every control period it evaluates the fall signals of the plant state — the base tilt [deg],
the COM height above the ground below it [m], the clearance of the lowest non-foot link
above the ground [m] (`RobotModel.body_clearance`) and the feet's interpenetration [m]
(`RobotModel.foot_penetration`) — on its output port "fall_signals" (the
walking diagram logs it), and its periodic publish event ends the simulation
(`EventStatus.ReachedTermination`, whose message is the reason) as soon as
`report.fall_mask` says the robot has fallen: the run stops there, before the numbers of a
tumbling robot blow up, and its log ends at the fall. The definition of a fall is
`biped_drake.report` 's, the one the metrics and the sweeps use.

Imports: numpy, pydrake.systems.framework, biped_drake.report (the fall definition).
"""

from __future__ import annotations

import math

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from biped_drake.report import fall_mask, fall_reason

__all__ = ["FallMonitor"]


class FallMonitor(LeafSystem):
    """Input "state" [x; v]; output "fall_signals" [tilt deg, COM height m, clearance m,
    feet's penetration m].

    robot: a RobotModel; nominal_com_height [m] > 0 (the walk's pendulum height z_c);
    period [s] > 0 of the check (the control period); terrain: a `biped_drake.model.terrain`
    Terrain (None: flat ground z = 0), the ground the heights are measured from.
    """

    def __init__(self, robot, nominal_com_height: float, period: float, terrain=None):
        super().__init__()
        nominal, period = float(nominal_com_height), float(period)
        if not (math.isfinite(nominal) and nominal > 0.0):
            raise ValueError(f"nominal_com_height must be > 0 [m], got {nominal_com_height!r}")
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"period must be > 0 [s], got {period!r}")
        self.robot = robot
        self.nominal_com_height = nominal
        self.period = period
        self.terrain = terrain
        self._nx = robot.num_positions
        self.state_port = self.DeclareVectorInputPort(
            "state", robot.num_positions + robot.num_velocities
        )
        self.signals_port = self.DeclareVectorOutputPort(
            "fall_signals", BasicVector(4), self._calc_signals
        )
        self.DeclarePeriodicPublishEvent(period, 0.0, self._check)

    def signals(self, x) -> tuple[float, float, float, str, float]:
        """Return (tilt [deg], COM height above ground [m], clearance [m], its link name,
        the feet's penetration [m]) (`RobotModel.fall_signals`)."""
        kin = self.robot.kinematics(x)  # memoized: the controllers read the same state
        return self.robot.fall_signals(x, kin, self.terrain)

    def _calc_signals(self, context, output) -> None:
        x = self.state_port.Eval(context)[: self._nx]
        tilt, height, clearance, _, feet = self.signals(x)
        output.SetFromVector([tilt, height, clearance, feet])

    def _check(self, context):
        tilt, height, clearance, feet = self.signals_port.Eval(context)
        if not fall_mask(tilt, height, clearance, self.nominal_com_height, feet):
            return EventStatus.Succeeded()
        link = self.signals(self.state_port.Eval(context)[: self._nx])[3]
        reason = fall_reason(tilt, height, clearance, self.nominal_com_height, link, feet)
        return EventStatus.ReachedTermination(self, f"fell: {reason}")
