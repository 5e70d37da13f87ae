"""Leg IK, foot Jacobians, the whole-body force control and the gait schedule."""

import numpy as np
import pytest

from biped_drake import model_path
from biped_drake.gait import DOUBLE, LEFT, RIGHT, GaitSchedule, quintic
from biped_drake.legs import (
    Leg,
    WholeBodyForceControl,
    find_legs,
    foot_jacobian,
    leg_pose_jacobian,
    point_bias_acceleration,
    solve_leg_ik,
    solve_leg_ik_velocity,
    spatial_velocities_and_bias,
)
from biped_drake.robot import RobotModel
from biped_drake.rotation import rotation_log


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
    from biped_drake.rotation import rodrigues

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


# --------------------------------------------------------------------------------------------
# The leg chain, the IK and the force control against full-body references
# --------------------------------------------------------------------------------------------


def reference_leg_ik(robot, x, leg, R_des, p_des, tol, max_iter):
    """The Newton IK on full-body kinematics and least squares (the reference algorithm)."""
    x = np.array(x, dtype=float)
    err = np.inf
    for it in range(max_iter + 1):
        kin = robot.kinematics(x)
        R_WS, p_WS = robot.foot_pose(kin, leg.foot)
        e = np.concatenate([rotation_log(R_des @ R_WS.T), p_des - p_WS])
        err = float(np.abs(e).max())
        if err < tol or it == max_iter:
            return x, it, err
        J = foot_jacobian(robot, kin, leg.foot)[:, leg.cols]
        step = np.linalg.lstsq(J, e, rcond=None)[0]
        x[12 + leg.joints] += min(1.0, 0.5 / max(np.abs(step).max(), 1e-300)) * step
    return x, max_iter, err


def reference_torque(robot, legs, x, v, support, qdd, sole_damping):
    """Eq 7 with the support soles' rows, solved as a dense system from H, b and J (numpy)."""
    kin = robot.kinematics(x)
    H, b = robot.mass_matrix(x, kin), robot.bias(x, v, kin)
    V, A0 = spatial_velocities_and_bias(kin, v)
    nv = robot.num_velocities
    uE, rows, rhs = np.zeros(nv), [H[:6]], []
    unknown = list(range(6))
    for side, W in support.items():
        leg = legs[side]
        J = foot_jacobian(robot, kin, leg.foot)
        uE += J[3:].T @ W[:3] + J[:3].T @ W[3:]
        p = robot.foot_pose(kin, leg.foot)[1]
        rows.append(J)
        rhs.append(
            -sole_damping * (J @ v)
            - point_bias_acceleration(V[leg.foot.link], A0[leg.foot.link], p)
        )
        unknown += list(leg.cols)
    known = np.setdiff1d(np.arange(6, nv), unknown)
    vdot = np.zeros(nv)
    vdot[known] = qdd[known - 6]
    A = np.vstack(rows)
    r = np.concatenate([uE[:6] - b[:6]] + rhs) - A[:, known] @ vdot[known]
    vdot[unknown] = np.linalg.lstsq(A[:, unknown], r, rcond=None)[0]
    return H[6:] @ vdot + b[6:] - uE[6:] + robot.damping * v[6:], vdot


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


def test_leg_ik_matches_full_body_newton(robot, legs):
    """The chain IK takes the reference Newton iterates: same iteration count, same angles
    (1e-12: both converge to 1e-10 along iterates equal to rounding)."""
    rng = np.random.default_rng(11)
    for side, leg in legs.items():
        x = robot.neutral_configuration(p_B=[0, 0, 0.42], theta=rng.uniform(-0.2, 0.2, 20))
        x[12 + leg.joints] = [0.1, 0.05, -0.5, 0.9, -0.4, -0.05]
        for _ in range(10):
            y = 0.06 if side == LEFT else -0.06
            target = np.array([0.05, y, 0.04]) + rng.normal(size=3) * [0.03, 0.03, 0.01]
            R_des = rotation_exp(rng.normal(size=3) * 0.1)
            x_new, it, err = solve_leg_ik(robot, x, leg, R_des, target, tol=1e-10)
            x_ref, it_ref, err_ref = reference_leg_ik(robot, x, leg, R_des, target, 1e-10, 30)
            assert it == it_ref and err < 1e-10 and err_ref < 1e-10
            assert np.abs(x_new - x_ref).max() < 1e-12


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


@pytest.mark.parametrize("sides", [(), (RIGHT,), (LEFT,), (RIGHT, LEFT), (LEFT, RIGHT)])
def test_force_control_matches_dense_reference(robot, legs, sides):
    """The kernel's torques and accelerations equal the dense numpy solution of the same
    system (1e-9 relative: rounding of a system with condition ~1e4)."""
    rng = np.random.default_rng(13)
    wbc = WholeBodyForceControl(robot, legs)
    for _ in range(5):
        x, v = random_state(robot, rng)
        support = {s: rng.normal(size=6) * [10, 10, 100, 2, 2, 1] for s in sides}
        qdd = rng.normal(size=20) * 10
        tau, vdot = wbc.torque(x, v, support, qdd, sole_damping=20.0)
        tau_ref, vdot_ref = reference_torque(robot, legs, x, v, support, qdd, 20.0)
        assert np.abs(tau - tau_ref).max() < 1e-9 * np.abs(tau_ref).max()
        assert np.abs(vdot - vdot_ref).max() < 1e-9 * np.abs(vdot_ref).max()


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


def test_force_control_non_square_system_uses_least_squares(robot, legs):
    """A support leg without its last joint (then a servo joint) gives an overdetermined
    system; the least-squares fallback equals the dense reference (1e-9 relative: rounding)."""
    rng = np.random.default_rng(15)
    full = legs[RIGHT]
    short = Leg(RIGHT, full.foot, full.joints[:5], full.cols[:5])
    sub = {RIGHT: short, LEFT: legs[LEFT]}
    x, v = random_state(robot, rng)
    support = {RIGHT: rng.normal(size=6) * 20}
    qdd = rng.normal(size=20)
    tau, vdot = WholeBodyForceControl(robot, sub).torque(x, v, support, qdd)
    tau_ref, vdot_ref = reference_torque(robot, sub, x, v, support, qdd, 20.0)
    assert np.abs(tau - tau_ref).max() < 1e-9 * np.abs(tau_ref).max()
    with pytest.raises(ValueError, match="revolute joints"):
        solve_leg_ik(robot, x, short, np.eye(3), np.zeros(3))
