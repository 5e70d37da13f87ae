"""Leg IK, foot Jacobians, the whole-body force control and the gait schedule."""

import numpy as np
import pytest

from biped_drake import model_path
from biped_drake.gait import DOUBLE, LEFT, RIGHT, GaitSchedule, quintic
from biped_drake.legs import (
    WholeBodyForceControl,
    find_legs,
    foot_jacobian,
    point_bias_acceleration,
    rotation_log,
    solve_leg_ik,
    spatial_velocities_and_bias,
)
from biped_drake.robot import RobotModel


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_file(model_path("biped20.urdf"))


@pytest.fixture(scope="module")
def legs(robot):
    return find_legs(robot)


def random_state(robot, rng):
    x = robot.neutral_configuration(p_B=rng.normal(size=3), theta=rng.uniform(-0.6, 0.6, 20))
    A = rotation_exp(rng.normal(size=3) * 0.5)
    x[3:12] = A.ravel()
    return x, rng.normal(size=robot.num_velocities)


def rotation_exp(w):
    from biped_drake.dynamics import rodrigues

    return rodrigues(np.asarray(w, float))


def test_find_legs(robot, legs):
    """Each leg is the 6-joint chain from the body to its foot, right first."""
    assert [robot.joint_names[j] for j in legs[RIGHT].joints] == [
        "r_hip_yaw", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch", "r_ankle_roll"
    ]  # fmt: skip
    assert legs[LEFT].foot.name == "l_foot"


def test_rotation_log_inverts_exp():
    """rotation_log(exp(w)) == w for angles up to near pi (1e-9: arccos conditioning)."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        w = rng.normal(size=3)
        w *= rng.uniform(0, 3.1) / np.linalg.norm(w)
        assert np.allclose(rotation_log(rotation_exp(w)), w, atol=1e-9)


def test_foot_jacobian_finite_difference(robot, legs):
    """The foot Jacobian's rows give the sole's angular and linear velocity (central FD)."""
    rng = np.random.default_rng(1)
    x, v = random_state(robot, rng)
    foot = legs[LEFT].foot
    J = foot_jacobian(robot, robot.kinematics(x), foot)

    def pose(eps):
        x2 = x.copy()
        x2[0:3] += eps * v[0:3]
        x2[3:12] = (rotation_exp(eps * v[3:6]) @ x[3:12].reshape(3, 3)).ravel()
        x2[12:] += eps * v[6:]
        return robot.foot_pose(robot.kinematics(x2), foot)

    h = 1e-6
    (Rp, pp), (Rm, pm) = pose(h), pose(-h)
    w_fd = rotation_log(Rp @ Rm.T) / (2 * h)
    v_fd = (pp - pm) / (2 * h)
    # Central differences: O(h^2) truncation, ~1e-10 rounding.
    assert np.allclose(J @ v, np.r_[w_fd, v_fd], atol=1e-7)


def test_bias_acceleration_finite_difference(robot, legs):
    """Jdot v of the sole (vdot = 0) equals d/dt (J v) along the motion (central FD)."""
    rng = np.random.default_rng(2)
    x, v = random_state(robot, rng)
    foot = legs[RIGHT].foot

    def sole_velocity(eps):
        x2 = x.copy()
        x2[0:3] += eps * v[0:3]
        x2[3:12] = (rotation_exp(eps * v[3:6]) @ x[3:12].reshape(3, 3)).ravel()
        x2[12:] += eps * v[6:]
        kin = robot.kinematics(x2)
        return foot_jacobian(robot, kin, foot) @ v

    kin = robot.kinematics(x)
    V, A0 = spatial_velocities_and_bias(kin, v)
    p = robot.foot_pose(kin, foot)[1]
    a = point_bias_acceleration(V[foot.link], A0[foot.link], p)
    h = 1e-6
    fd = (sole_velocity(h) - sole_velocity(-h)) / (2 * h)
    assert np.allclose(a, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))


def test_leg_ik_reaches_target(robot, legs):
    """Newton IK puts the sole at a reachable pose to 1e-10 in a few iterations."""
    rng = np.random.default_rng(3)
    x = robot.neutral_configuration(p_B=[0, 0, 0.42], theta=np.zeros(20))
    x[12 + legs[RIGHT].joints] = [0.1, 0.05, -0.5, 0.9, -0.4, -0.05]
    for _ in range(10):
        target = np.array([0.05, -0.06, 0.04]) + rng.normal(size=3) * [0.03, 0.03, 0.01]
        R_des = rotation_exp(rng.normal(size=3) * 0.1)
        x_ik, it, err = solve_leg_ik(robot, x, legs[RIGHT], R_des, target, tol=1e-10)
        R, p = robot.foot_pose(robot.kinematics(x_ik), legs[RIGHT].foot)
        assert err < 1e-10 and it < 15
        assert np.allclose(p, target, atol=1e-10)
        assert np.allclose(R, R_des, atol=1e-10)
        # Only the leg's joints moved.
        moved = np.nonzero(x_ik != x)[0]
        assert set(moved) <= set(12 + legs[RIGHT].joints)


def test_force_control_realizes_wrenches(robot, legs):
    """With the computed torque, the dynamics (Eq 7) with the reference wrenches hold,
    the support soles do not accelerate, and the servo joints get their accelerations."""
    rng = np.random.default_rng(4)
    x, v = random_state(robot, rng)
    wbc = WholeBodyForceControl(robot, legs)
    W = rng.normal(size=6) * [10, 10, 100, 2, 2, 1]
    qdd = rng.normal(size=20)
    tau, vdot = wbc.torque(x, v, {RIGHT: W}, qdd, sole_damping=0.0)
    kin = robot.kinematics(x)
    H, b = robot.mass_matrix(x), robot.bias(x, v)
    J = foot_jacobian(robot, kin, legs[RIGHT].foot)
    uE = J[3:].T @ W[:3] + J[:3].T @ W[3:]
    u = np.r_[np.zeros(6), tau - robot.damping * v[6:]]
    assert np.allclose(H @ vdot + b, u + uE, atol=1e-9 * np.abs(b).max())
    V, A0 = spatial_velocities_and_bias(kin, v)
    acc = J @ vdot + point_bias_acceleration(
        V[legs[RIGHT].foot.link],
        A0[legs[RIGHT].foot.link],
        robot.foot_pose(kin, legs[RIGHT].foot)[1],
    )
    assert np.abs(acc).max() < 1e-9
    servo = np.setdiff1d(np.arange(20), legs[RIGHT].joints)
    assert np.allclose(vdot[6 + servo], qdd[servo], atol=1e-9)


def test_schedule_phases():
    """The schedule counts ticks: double support, then swing from m = 0 up to landing."""
    s = GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.05, "right")
    assert s.step_ticks == 512 and s.ds_ticks == 51 and s.start_ticks == 1024
    assert s.phase(0).step == -1 and s.phase(1023).support == DOUBLE
    p = s.phase(1024)
    assert (p.step, p.support, p.step_start) == (0, DOUBLE, True)
    p = s.phase(1024 + 51)
    assert (p.support, p.swing_phase) == (RIGHT, 0.0)
    p = s.phase(1024 + 511)
    assert p.support == RIGHT and 0.99 < p.swing_phase < 1.0
    p = s.phase(1024 + 512)
    assert (p.step, p.stance, p.step_start) == (1, LEFT, True)
    with pytest.raises(ValueError, match="double_support"):
        GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.6)
    with pytest.raises(ValueError, match="first_support"):
        GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.05, "middle")


def test_quintic_boundary_conditions():
    """The quintic meets both end states exactly and its derivatives match (FD)."""
    p, v, a = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, np.array([0.0, 1.5]))
    assert (
        np.allclose(p, [1.0, 2.0]) and np.allclose(v, [0.5, -0.3]) and np.allclose(a, [-0.2, 0.7])
    )
    t, h = 0.6, 1e-6
    pp, vp, _ = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, t + h)
    pm, vm, _ = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, t - h)
    _, v0, a0 = quintic(1.0, 0.5, -0.2, 2.0, -0.3, 0.7, 1.5, t)
    assert abs((pp - pm) / (2 * h) - v0) < 1e-8 and abs((vp - vm) / (2 * h) - a0) < 1e-8
