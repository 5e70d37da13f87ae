"""Leg chains, foot Jacobians and the Newton leg IK (biped_drake.model.legs)."""

import numpy as np
import pytest
from conftest import random_state, rotation_exp
from drake_reference import DrakeReference
from pydrake.math import RotationMatrix
from scipy.optimize import least_squares

from biped_drake.gait import LEFT, RIGHT
from biped_drake.model.legs import (
    foot_jacobian,
    leg_pose_jacobian,
    solve_leg_ik,
    solve_leg_ik_velocity,
)
from biped_drake.rotation import rotation_log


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


def drake_pose_error(robot, x, leg, R_des, p_des):
    """Return the sole's pose error [angle-axis of R_des R_WS^T; p_des - p_WS] (6,) [rad, m]
    at configuration x, from Drake's kinematics (DrakeReference) and Drake's AngleAxis."""
    R, p = DrakeReference(robot, x).sole_pose(leg.foot)
    aa = RotationMatrix(R_des @ R.T).ToAngleAxis()
    return np.r_[aa.angle() * aa.axis(), p_des - p]


def reference_leg_ik(robot, x, leg, R_des, p_des):
    """Return x with the leg's joints solving the sole pose by a generic solver: SciPy's
    Levenberg-Marquardt (finite-difference Jacobian) on Drake's pose error, from x."""

    def residual(theta):
        x2 = x.copy()
        x2[12 + leg.joints] = theta
        return drake_pose_error(robot, x2, leg, R_des, p_des)

    sol = least_squares(residual, x[12 + leg.joints], method="lm", xtol=1e-15, ftol=1e-15,
                        gtol=1e-15)  # fmt: skip
    out = x.copy()
    out[12 + leg.joints] = sol.x
    return out


def test_leg_chain_matches_full_body_kinematics(robot, legs):
    """The leg-chain sole pose and Jacobian equal the full-body ones (1e-12: rounding)."""
    rng = np.random.default_rng(10)
    for _ in range(20):
        x, _ = random_state(robot, rng)
        kin = robot.kinematics(x)
        for leg in legs.values():
            R, p, J = leg_pose_jacobian(robot, x, leg)
            R_ref, p_ref = robot.foot_pose(kin, leg.foot)
            assert np.allclose(R, R_ref, atol=1e-12) and np.allclose(p, p_ref, atol=1e-12)
            assert np.allclose(J, foot_jacobian(robot, kin, leg.foot)[:, leg.cols], atol=1e-12)


def test_leg_ik_matches_a_generic_solver_on_drake_kinematics(robot, legs):
    """The chain IK reaches the pose Drake's kinematics say it reaches (1e-10), in few
    iterations, and the same joint angles as SciPy's least squares from the same start."""
    rng = np.random.default_rng(11)
    for side, leg in legs.items():
        x = robot.neutral_configuration(p_B=[0, 0, 0.42], theta=rng.uniform(-0.2, 0.2, 20))
        x[12 + leg.joints] = [0.1, 0.05, -0.5, 0.9, -0.4, -0.05]
        for _ in range(4):
            y = 0.06 if side == LEFT else -0.06
            target = np.array([0.05, y, 0.04]) + rng.normal(size=3) * [0.03, 0.03, 0.01]
            R_des = rotation_exp(rng.normal(size=3) * 0.1)
            x_new, it, err = solve_leg_ik(robot, x, leg, R_des, target, tol=1e-10)
            assert err < 1e-10 and it < 10  # Newton: quadratic convergence from ~0.1 off
            # Drake's pose error at the IK's angles: the IK tolerance plus rounding
            assert np.abs(drake_pose_error(robot, x_new, leg, R_des, target)).max() < 1e-10
            x_ref = reference_leg_ik(robot, x, leg, R_des, target)
            assert np.abs(drake_pose_error(robot, x_ref, leg, R_des, target)).max() < 1e-10
            # the same solution branch: both tolerances 1e-10 through a leg Jacobian of
            # condition ~100 (a knee bent the other way would differ by ~1 rad)
            assert np.abs(x_new - x_ref).max() < 1e-8
            assert set(np.nonzero(x_new != x)[0]) <= set(12 + leg.joints)


def test_leg_ik_singular_start_falls_back_to_least_squares(robot, legs, monkeypatch):
    """From a straight leg (singular J) the IK takes least-squares steps and still converges."""
    calls = []
    lstsq = np.linalg.lstsq

    def counting(*args, **kwargs):
        calls.append(1)
        return lstsq(*args, **kwargs)

    monkeypatch.setattr(np.linalg, "lstsq", counting)
    leg = legs[RIGHT]
    x = robot.neutral_configuration(p_B=[0, 0, 0.45], theta=np.zeros(20))
    p0 = robot.foot_pose(robot.kinematics(x), leg.foot)[1]
    target = p0 + [0.02, 0.0, 0.05]
    x_ik, it, err = solve_leg_ik(robot, x, leg, np.eye(3), target, tol=1e-10, max_iter=50)
    assert calls and err < 1e-10
    assert np.allclose(robot.foot_pose(robot.kinematics(x_ik), leg.foot)[1], target, atol=1e-10)


def test_leg_ik_velocity_gives_the_sole_velocity(robot, legs):
    """solve_leg_ik_velocity's rates with the base velocity move the sole at V_des (1e-10)."""
    rng = np.random.default_rng(12)
    leg = legs[LEFT]
    x, v = random_state(robot, rng)
    x[12 + leg.joints] = [0.1, 0.05, -0.5, 0.9, -0.4, -0.05]
    R0, p0 = robot.foot_pose(robot.kinematics(x), leg.foot)
    V_des = rng.normal(size=6)
    theta, thetadot, it, err = solve_leg_ik_velocity(
        robot, x, v, leg, x[12 + leg.joints] + 0.01, R0, p0 + 0.01, V_des, tol=1e-11
    )
    assert err < 1e-11
    x_ik = x.copy()
    x_ik[12 + leg.joints] = theta
    v_ik = v.copy()
    v_ik[leg.cols] = thetadot
    J = foot_jacobian(robot, robot.kinematics(x_ik), leg.foot)
    assert np.allclose(J @ v_ik, V_des, atol=1e-10)
    with pytest.raises(ValueError, match="theta_guess"):
        solve_leg_ik_velocity(robot, x, v, leg, np.zeros(5), R0, p0, V_des)
    with pytest.raises(ValueError, match="max_iter"):
        solve_leg_ik(robot, x, leg, R0, p0, max_iter=-1)
