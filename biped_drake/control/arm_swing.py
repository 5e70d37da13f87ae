"""Arm swing that cancels the legs' yaw angular momentum (the paper's ref. [17]; extension).

Walking, the legs swing in antiphase: the swing foot moves forward relative to the body
while the stance foot moves backward, and with the feet w/2 to each side this is a yaw
angular momentum about the COM that the stance sole must hold by a friction torque. The
paper cites [17]: "the walking motion becomes more robust when the arm swing motion
compensates the yaw axis moment". Here the shoulders' pitch joints swing in antiphase
(right arm forward with the left foot) by

    s = k d,   d = x_B(p_L) - x_B(p_R),                                           (1)

d [m] the two soles' separation along the body's forward axis x_B, and the gain k [rad/m]
makes the arms' yaw momentum cancel the legs' to first order at the standing pose:

    k = - L_z(legs: d_dot = 1 m/s, base still) / L_z(arms: s_dot = 1 rad/s)

both about the COM, from Drake's `CalcSpatialMomentumInWorldAboutPoint` at the standing
pose (the legs' joint rates from their sole Jacobians, the soles not turning). The servo
joints' references are theta_rest + sigma s (sigma = +1 for one arm, -1 for the other),
with the rate sigma k d_dot from the measured soles' velocities; |s| <= `max_angle`.

Frames: world W, body B (the floating base). Imports: numpy, biped_drake.model.
"""

from __future__ import annotations

import math

import numpy as np

from biped_drake.gait import LEFT, RIGHT
from biped_drake.model.legs import Leg, foot_jacobian
from biped_drake.model.robot import RobotModel

__all__ = ["ArmSwing"]

SHOULDERS = {RIGHT: "r_shoulder_pitch", LEFT: "l_shoulder_pitch"}


def _yaw_momentum(robot: RobotModel, x: np.ndarray, v: np.ndarray) -> float:
    """Return the z component of the angular momentum about the COM [kg m^2/s] in W (Drake)."""
    plant, context = robot.plant, robot.plant_context
    q, v_d = robot.to_drake(x, v)
    plant.SetPositions(context, q)
    plant.SetVelocities(context, v_d)
    p_c = plant.CalcCenterOfMassPositionInWorld(context)
    return float(plant.CalcSpatialMomentumInWorldAboutPoint(context, p_c).rotational()[2])


class ArmSwing:
    """Shoulder-pitch references that cancel the legs' yaw momentum, (1).

    robot, legs: the model and its legs; x0: the standing pose the gain is computed at;
    max_angle [rad] > 0 bounds the swing s.
    """

    def __init__(self, robot: RobotModel, legs: dict[int, Leg], x0, max_angle: float = 0.6):
        if not (math.isfinite(max_angle) and max_angle > 0.0):
            raise ValueError(f"max_angle must be finite and > 0, got {max_angle!r}")
        try:
            self.joints = {s: robot.joint_index(n) for s, n in SHOULDERS.items()}
        except (KeyError, ValueError) as err:
            raise ValueError(f"arm swing needs the joints {sorted(SHOULDERS.values())}") from err
        self.robot, self.legs, self.max_angle = robot, legs, float(max_angle)
        x0 = np.asarray(x0, float)
        nv = robot.num_velocities
        kin = robot.kinematics(x0)
        # The legs: each sole moves by +-1/2 m/s along x_B (the base still, soles not turning).
        R_WB = x0[3:12].reshape(3, 3)
        v_legs = np.zeros(nv)
        for side, sign in ((LEFT, 0.5), (RIGHT, -0.5)):
            leg = legs[side]
            J = foot_jacobian(robot, kin, leg.foot)[:, 6 + leg.joints]
            V = np.r_[np.zeros(3), sign * R_WB[:, 0]]
            v_legs[6 + leg.joints] = np.linalg.solve(J, V)
        v_arms = np.zeros(nv)
        v_arms[6 + self.joints[RIGHT]] = 1.0
        v_arms[6 + self.joints[LEFT]] = -1.0
        L_legs, L_arms = _yaw_momentum(robot, x0, v_legs), _yaw_momentum(robot, x0, v_arms)
        if not abs(L_arms) > 1e-9:
            raise ValueError("the shoulders' pitch joints make no yaw momentum at this pose")
        self.gain = -L_legs / L_arms  # k [rad/m]: right shoulder +s, left -s
        self.sign = {RIGHT: 1.0, LEFT: -1.0}

    def separation(self, x, v, kin) -> tuple[float, float]:
        """Return (d [m], d_dot [m/s]): the soles' separation x_B . (p_L - p_R) along the
        body's forward axis and its rate (x_B held: the base's yaw rate is small walking)."""
        R_WB = np.asarray(x[3:12]).reshape(3, 3)
        ex = R_WB[:, 0]
        p, pdot = {}, {}
        for side in (LEFT, RIGHT):
            foot = self.legs[side].foot
            p[side] = self.robot.foot_pose(kin, foot)[1]
            pdot[side] = foot_jacobian(self.robot, kin, foot)[3:] @ v
        r, rdot = p[LEFT] - p[RIGHT], pdot[LEFT] - pdot[RIGHT]
        return float(ex @ r), float(ex @ rdot)

    def references(self, x, v, kin) -> dict[int, tuple[float, float]]:
        """Return {joint index: (offset [rad], rate [rad/s])} of the shoulders from the rest
        pose, (1), the swing clamped to +-max_angle (its rate zero there)."""
        d, d_dot = self.separation(x, v, kin)
        s, s_dot = self.gain * d, self.gain * d_dot
        if abs(s) > self.max_angle:
            s, s_dot = math.copysign(self.max_angle, s), 0.0
        return {self.joints[side]: (self.sign[side] * s, self.sign[side] * s_dot)
                for side in (RIGHT, LEFT)}  # fmt: skip
