"""control.arm_swing: the shoulders' swing that cancels the legs' yaw momentum.

References: Drake's spatial momentum of the whole robot (MultibodyPlant, about the COM) at
poses other than the one the gain is computed at, and the stance sole's yaw moment of a
walk with and without the swing.
"""

from __future__ import annotations

import numpy as np
import pytest

from biped_drake.config import ConfigError, GaitConfig, WalkConfig
from biped_drake.control.arm_swing import ArmSwing, _yaw_momentum
from biped_drake.gait import LEFT, RIGHT
from biped_drake.model.legs import foot_jacobian
from biped_drake.walking.run import run_walk
from biped_drake.walking.setup import make_setup


@pytest.fixture(scope="module")
def setup():
    return make_setup(WalkConfig())


def _leg_rates(setup, x, d_dot):
    """Return v: the legs' joint rates moving the soles apart along x_B at d_dot [m/s]."""
    robot = setup.robot
    kin = robot.kinematics(x)
    v = np.zeros(robot.num_velocities)
    ex = x[3:12].reshape(3, 3)[:, 0]
    for side, sign in ((LEFT, 0.5), (RIGHT, -0.5)):
        leg = setup.legs[side]
        J = foot_jacobian(robot, kin, leg.foot)[:, 6 + leg.joints]
        v[6 + leg.joints] = np.linalg.solve(J, np.r_[np.zeros(3), sign * d_dot * ex])
    return v


def test_the_swing_cancels_the_legs_yaw_momentum(setup):
    """At the standing pose the arms' rates from (1) cancel the legs' yaw momentum (1e-12
    relative: the gain's definition, through `references`' rate and the measured soles'
    separation rate); at walking poses (knees and hips moved by up to 0.15 rad) they still
    cancel >= 85 % of it (the gain is first order). The momentum is Drake's."""
    robot, arm = setup.robot, ArmSwing(setup.robot, setup.legs, setup.x0)
    rng = np.random.default_rng(3)
    for trial in range(6):
        x = setup.x0.copy()
        if trial:
            for side in (LEFT, RIGHT):
                x[12 + setup.legs[side].joints[2:5]] += rng.uniform(-0.15, 0.15, 3)
        v = _leg_rates(setup, x, 0.4)
        L_legs = _yaw_momentum(robot, x, v)
        kin = robot.kinematics(x)
        d_dot = arm.separation(x, v, kin)[1]
        assert d_dot == pytest.approx(0.4, rel=1e-9)
        for j, (_, rate) in arm.references(x, v, kin).items():
            v[6 + j] = rate
        L = _yaw_momentum(robot, x, v)
        assert abs(L_legs) > 0.05  # the legs' momentum is not negligible [kg m^2/s]
        if trial == 0:
            assert abs(L) <= 1e-12 * abs(L_legs) + 1e-15
        else:
            assert abs(L) <= 0.15 * abs(L_legs)


def test_the_swing_is_clamped_and_antiphase(setup):
    """The shoulders swing in antiphase (right +s, left -s), the right arm forward with the
    left foot, and |s| <= max_angle with a zero rate at the clamp."""
    robot, arm = setup.robot, ArmSwing(setup.robot, setup.legs, setup.x0, max_angle=0.05)
    kin = robot.kinematics(setup.x0)
    v = _leg_rates(setup, setup.x0, 0.3)
    d = arm.separation(setup.x0, v, kin)[0]
    refs = arm.references(setup.x0, v, kin)
    (sR, rR), (sL, rL) = refs[arm.joints[RIGHT]], refs[arm.joints[LEFT]]
    assert sR == -sL and rR == -rL
    assert abs(sR) == pytest.approx(min(abs(arm.gain * d), 0.05), abs=1e-15)
    if abs(arm.gain * d) > 0.05:
        assert rR == 0.0
    with pytest.raises(ValueError, match="max_angle"):
        ArmSwing(robot, setup.legs, setup.x0, max_angle=0.0)
    with pytest.raises(ConfigError, match="arm_swing"):
        GaitConfig(arm_swing="yes")


@pytest.mark.slow
def test_the_swing_lowers_the_stance_soles_yaw_moment():
    """On the default walk (4 s, adaptation on) the stance sole's yaw moment RMS in single
    support falls by more than 40 % with the arm swing (measured: 1.17 -> 0.47 N m over
    10 s), and the walk's COM and ZMP metrics stay within the nominal targets."""
    rms = {}
    for arm in (False, True):
        g = GaitConfig(adaptation=True, arm_swing=arm)
        result = run_walk(WalkConfig(duration=4.0, verify_every=0, gait=g))
        assert result.outcome == "completed"
        log = result.log
        single = (log["t"] > 1.0) & (log["support"] != 0)
        n_z = np.where(log["support"] == 1, log["wrench_right"][:, 5], log["wrench_left"][:, 5])
        rms[arm] = float(np.sqrt(np.mean(n_z[single] ** 2)))
        assert result.metrics["com_rms_error"] <= 1e-3
        assert result.metrics["zmp_margin_min"] >= 0.020
    assert rms[True] < 0.6 * rms[False]
