"""Whole-body force control (biped_drake.control.whole_body): wrenches, servo, references."""

import numpy as np
import pytest
from conftest import random_state, rotation_exp
from drake_reference import DrakeReference

from biped_drake.control.whole_body import (
    WholeBodyForceControl,
    clip_effort,
    point_bias_acceleration,
    servo_acceleration,
    spatial_velocities_and_bias,
)
from biped_drake.gait import DOUBLE, LEFT, RIGHT
from biped_drake.model.legs import Leg, foot_jacobian, solve_leg_ik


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


def assert_realizes(robot, legs, x, v, support, qdd, sole_damping, tau, vdot, servo):
    """Assert, with Drake's MultibodyPlant, that (tau, vdot) is what whole-body force control
    promises: Drake's inverse dynamics of vdot with the support wrenches applied at the soles
    is [0 (unactuated base); tau] (Eq 7 with Drake's H, b, J and joint damping), each support
    sole's acceleration J vdot + Jdot v is -sole_damping J v (Drake's Jacobian and bias
    acceleration), and the servo joints have the accelerations qdd. These conditions fix vdot
    (a square system), so they are the reference itself."""
    ref = DrakeReference(robot, x, v)
    wrenches = [(legs[side].foot, W) for side, W in support.items()]
    u = ref.inverse_dynamics(vdot, wrenches)
    scale = np.abs(u).max()
    # rounding of sums of ~1e2 N m terms through a system of condition ~1e4: 1e-9 relative
    np.testing.assert_allclose(u[:6], 0.0, atol=1e-9 * scale)
    np.testing.assert_allclose(u[6:], tau, atol=1e-9 * scale)
    for side in support:
        foot = legs[side].foot
        J = ref.sole_jacobian(foot)
        acc = J @ vdot + ref.sole_bias(foot)
        np.testing.assert_allclose(acc, -sole_damping * (J @ v), atol=1e-9 * np.abs(vdot).max())
    np.testing.assert_allclose(vdot[6 + servo], qdd[servo], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("sides", [(), (RIGHT,), (LEFT,), (RIGHT, LEFT), (LEFT, RIGHT)])
def test_force_control_matches_drake_inverse_dynamics(robot, legs, sides):
    """The kernel's torques and accelerations satisfy Eq 7, the still soles and the servo as
    Drake's MultibodyPlant computes them (inverse dynamics, sole Jacobians, bias terms)."""
    rng = np.random.default_rng(13)
    wbc = WholeBodyForceControl(robot, legs)
    for _ in range(5):
        x, v = random_state(robot, rng)
        support = {s: rng.normal(size=6) * [10, 10, 100, 2, 2, 1] for s in sides}
        qdd = rng.normal(size=20) * 10
        tau, vdot = wbc.torque(x, v, support, qdd, sole_damping=20.0)
        servo = np.setdiff1d(np.arange(20), np.concatenate([legs[s].joints for s in sides] + [[]]))
        assert_realizes(robot, legs, x, v, support, qdd, 20.0, tau, vdot, servo.astype(int))


def drake_least_squares(robot, legs, x, v, support, qdd, sole_damping):
    """The least-squares accelerations of Eq 7's base rows and the support soles' rows over
    the base and support-leg unknowns (the servo joints given), built from Drake's H, bias,
    sole Jacobians and bias accelerations and solved by np.linalg.lstsq; and the torque."""
    ref = DrakeReference(robot, x, v)
    nv = robot.num_velocities
    H = ref.mass_matrix()
    wrenches = [(legs[side].foot, W) for side, W in support.items()]
    bias = ref.inverse_dynamics(np.zeros(nv), wrenches)  # C v + g + D omega - K W
    unknown = list(range(6)) + [6 + j for side in support for j in legs[side].joints]
    known = np.setdiff1d(np.arange(6, nv), unknown)
    rows, rhs = [H[:6]], [-bias[:6]]
    for side in support:
        foot = legs[side].foot
        J = ref.sole_jacobian(foot)
        rows.append(J)
        rhs.append(-sole_damping * (J @ v) - ref.sole_bias(foot))
    A, r = np.vstack(rows), np.concatenate(rhs)
    vdot = np.zeros(nv)
    vdot[known] = qdd[known - 6]
    r = r - A[:, known] @ vdot[known]
    vdot[unknown] = np.linalg.lstsq(A[:, unknown], r, rcond=None)[0]
    return (H @ vdot + bias)[6:], vdot


def test_torque_phase_equals_torque(robot, legs):
    """torque_phase(code, [W_R; W_L]) is torque with that support's dict (exactly)."""
    rng = np.random.default_rng(14)
    wbc = WholeBodyForceControl(robot, legs)
    x, v = random_state(robot, rng)
    W = rng.normal(size=12) * 50
    qdd = rng.normal(size=20)
    cases = {DOUBLE: {RIGHT: W[:6], LEFT: W[6:]}, RIGHT: {RIGHT: W[:6]}, LEFT: {LEFT: W[6:]}}
    for code, support in cases.items():
        assert np.array_equal(
            wbc.torque_phase(x, v, code, W, qdd), wbc.torque(x, v, support, qdd)[0]
        )
    with pytest.raises(ValueError, match="qdd_servo"):
        wbc.torque(x, v, {RIGHT: W[:6]}, qdd[:19])
    with pytest.raises(ValueError, match="wrench"):
        wbc.torque_phase(x, v, DOUBLE, W[:6], qdd)


def test_servo_torque_is_servo_then_torque_then_clip(robot, legs):
    """servo_torque (one compiled call) equals servo_acceleration, torque_phase and
    clip_effort in turn, bitwise, with and without clipping; a non-square support system
    takes the least-squares path there too."""
    rng = np.random.default_rng(16)
    N = robot.num_joints
    full = legs[RIGHT]
    short = {RIGHT: Leg(RIGHT, full.foot, full.joints[:5], full.cols[:5]), LEFT: legs[LEFT]}
    for leg_set in (legs, short):
        wbc = WholeBodyForceControl(robot, leg_set)
        for _ in range(5):
            x, v = random_state(robot, rng)
            W = rng.normal(size=12) * 50
            ref = np.r_[rng.normal(size=3 * N), 0.01]
            t, kp, kd = 0.013, 2500.0, 100.0
            for code in (DOUBLE, RIGHT, LEFT):
                for effort in (np.full(N, np.inf), np.full(N, 5.0)):
                    qdd = np.empty(N)
                    servo_acceleration(ref, x[12:], v[6:], t, kp, kd, qdd)
                    expected = wbc.torque_phase(x, v, code, W, qdd)
                    clipped = clip_effort(expected, effort)
                    tau, hit = wbc.servo_torque(x, v, code, W, ref, t, kp, kd, effort)
                    assert np.array_equal(tau, expected) and hit == clipped
                    assert hit == bool(np.isfinite(effort).all())


def test_force_control_non_square_system_uses_least_squares(robot, legs):
    """A support leg without its last joint (then a servo joint) gives an overdetermined
    system; the least-squares fallback equals np.linalg.lstsq on Drake's H, b and sole rows
    (1e-9 relative: rounding)."""
    rng = np.random.default_rng(15)
    full = legs[RIGHT]
    short = Leg(RIGHT, full.foot, full.joints[:5], full.cols[:5])
    sub = {RIGHT: short, LEFT: legs[LEFT]}
    x, v = random_state(robot, rng)
    support = {RIGHT: rng.normal(size=6) * 20}
    qdd = rng.normal(size=20)
    tau, vdot = WholeBodyForceControl(robot, sub).torque(x, v, support, qdd)
    tau_ref, vdot_ref = drake_least_squares(robot, sub, x, v, support, qdd, 20.0)
    assert np.abs(tau - tau_ref).max() < 1e-9 * np.abs(tau_ref).max()
    assert np.abs(vdot - vdot_ref).max() < 1e-9 * np.abs(vdot_ref).max()
    # overdetermined indeed: the sole's rows hold only in the least-squares sense
    ref = DrakeReference(robot, x, v)
    J = ref.sole_jacobian(short.foot)
    assert np.abs(J @ vdot + ref.sole_bias(short.foot) + 20.0 * (J @ v)).max() > 1e-6
    with pytest.raises(ValueError, match="revolute joints"):
        solve_leg_ik(robot, x, short, np.eye(3), np.zeros(3))
