"""The controller systems' fast paths against the schedule, pendulum and legs references."""

import inspect

import numpy as np
import pytest
from drake_reference import DrakeReference
from numpy.polynomial import Polynomial

from biped_drake.config import WalkConfig
from biped_drake.control import dipm
from biped_drake.control.plan import (
    PLAN_COM0,
    PLAN_COP,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_START,
    PLAN_STEP,
)
from biped_drake.control.reference import WalkingReference
from biped_drake.control.swing import swing_position, swing_velocity
from biped_drake.control.whole_body import WholeBodyForceControl
from biped_drake.gait import DOUBLE, LEFT, RIGHT, GaitSchedule, TickPhases
from biped_drake.model.legs import foot_jacobian
from biped_drake.walking.controllers import LegController
from biped_drake.walking.planner import FootstepPlanner
from biped_drake.walking.setup import make_setup


@pytest.fixture(scope="module")
def setup():
    return make_setup(WalkConfig())


@pytest.mark.parametrize(
    "schedule",
    [
        GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.05, "right"),
        GaitSchedule.from_seconds(2**-8, 0.0, 0.3, 0.0, "left"),
    ],
)
def test_tick_phases_match_schedule(schedule):
    """TickPhases' support code and step starts equal GaitSchedule.phase at every tick."""
    ticks = TickPhases(schedule)
    for n in range(schedule.start_ticks + 5 * 2 * schedule.step_ticks + 7):
        ph = schedule.phase(n)
        assert ticks.support(n) == ph.support and ticks.step_start(n) == ph.step_start
        assert ticks.tick(n * schedule.time_step) == schedule.tick(n * schedule.time_step)


@pytest.mark.parametrize(
    "schedule, control_ticks",
    [
        (GaitSchedule.from_seconds(2**-10, 1.0, 0.6, 0.05, "right"), 4),  # 614, 51 ticks
        (GaitSchedule.from_seconds(2**-10, 1.0, 0.5, 0.05, "right"), 4),  # 512, 51 ticks
        (GaitSchedule.from_seconds(2**-8, 0.0, 0.3, 0.0, "left"), 3),
    ],
)
def test_upper_layer_plans_for_the_support_in_force(schedule, control_ticks):
    """Updating at the ticks TickPhases.due selects, the support the last update planned for
    (that of its tick + 1) is the schedule's support at every later tick until the next one;
    the updates are the control ticks plus one per support change off the control grid."""
    ticks = TickPhases(schedule)
    n_end = schedule.start_ticks + 4 * 2 * schedule.step_ticks
    planned = None
    extra = 0
    for n in range(n_end):
        if planned is not None:  # the torque at tick n uses the references of the last update
            assert planned == schedule.phase(n).support, n
        if ticks.due(n, control_ticks):
            planned = schedule.phase(n + 1).support
            extra += n % control_ticks != 0
    changes = sum(
        schedule.phase(n + 1).support != schedule.phase(n).support and n % control_ticks != 0
        for n in range(n_end)
    )
    assert extra == changes
    assert changes > 0  # the cases do have phase boundaries off the control grid


def test_posture_target_matches_lipm_state(setup):
    """While walking, the posture target is dipm.lipm_state about the stance foot moved by
    the plan's CoP offset, from the touchdown COM state (1e-13: rounding); before walking it
    is the command."""
    ref = WalkingReference(setup.gait, setup.schedule, setup.reference.p0.tolist() + [0.0], 0.3)
    rng = np.random.default_rng(1)
    s = setup.schedule
    for k in range(4):
        plan = rng.normal(size=PLAN_SIZE) * 0.1
        plan[PLAN_STEP], plan[PLAN_START] = k, s.step_start_tick(k)
        t = (s.step_start_tick(k) + rng.integers(0, s.step_ticks)) * s.time_step
        p, v, a = ref.posture_target(t, plan)
        com0 = plan[PLAN_COM0]
        tau = t - s.step_start_tick(k) * s.time_step
        expect = dipm.lipm_state(
            com0[:2], com0[3:5], plan[PLAN_P_STANCE][:2] + plan[PLAN_COP], setup.gait.omega, tau
        )
        for got, want, z in zip((p, v, a), expect, (0.3, 0.0, 0.0), strict=True):
            assert np.allclose(got, np.r_[want, z], rtol=1e-13, atol=1e-13)
    # Before walking (ticks: the precomputed table; off the tick grid or after t0 with the
    # plan of step -1: command itself). 1e-14: vectorized against scalar numpy evaluation.
    plan[PLAN_STEP] = -1
    times = [n * s.time_step for n in range(s.start_ticks + 2)] + [0.1001, 0.8001, 2.0]
    for t in times:
        for got, want in zip(ref.posture_target(t, plan), ref.command(t), strict=True):
            assert np.allclose(got, want, rtol=0, atol=1e-14)


def make_leg_controller(setup):
    robot = setup.robot
    lc = LegController(robot, setup.legs, setup.schedule, setup.x0[12:].copy(), 0.04,
                       control_ticks=4)  # fmt: skip
    return lc, lc.CreateDefaultContext()


def walking_plan(setup, stance):
    kin = setup.robot.kinematics(setup.x0)
    feet = {side: setup.robot.foot_pose(kin, leg.foot)[1] for side, leg in setup.legs.items()}
    swing = LEFT if stance == RIGHT else RIGHT
    plan = setup.initial_plan.copy()
    plan[PLAN_STEP], plan[PLAN_STANCE] = (
        (0 if stance == setup.schedule.first_support else 1),
        stance,
    )
    plan[PLAN_P_STANCE] = feet[stance]
    plan[PLAN_P_SWING0] = feet[swing]
    plan[PLAN_P_LAND] = feet[swing] + [0.06, 0.01, 0.0]
    return plan


SOLE_DAMPING = (
    inspect.signature(WholeBodyForceControl.torque_phase).parameters["sole_damping"].default
)  # [1/s] what the leg controller's torque output uses


def test_leg_torque_output_servos_the_held_trajectory_and_imposes_the_wrenches(setup):
    """The torque output, applied to Drake's MultibodyPlant with the reference wrenches on the
    support soles, gives the servo joints the PD acceleration toward the held quadratic
    trajectory evaluated at the output's time, and keeps the support soles from
    accelerating (damped); torques beyond the effort limits are clipped to them."""
    robot, s = setup.robot, setup.schedule
    lc, ctx = make_leg_controller(setup)
    rng = np.random.default_rng(2)
    N = robot.num_joints
    for n in (10, s.start_ticks + 3, s.start_ticks + 100, s.start_ticks + s.step_ticks + 100):
        x = setup.x0.copy()
        x[12:] += rng.normal(size=N) * 0.02
        v = rng.normal(size=robot.num_velocities) * 0.1
        sup = s.phase(n).support
        sides = [RIGHT, LEFT] if sup == DOUBLE else [sup]
        # the weight shared by the support soles with no moment about the COM (a body in
        # balance, so no joint saturates), plus some shear, normal force and moments
        W = rng.normal(size=12) * np.tile([2.0, 2.0, 10.0, 0.5, 0.5, 0.2], 2)
        kin = robot.kinematics(x)
        for side in sides:
            f = np.array([0.0, 0.0, robot.total_mass * 9.81 / len(sides)])
            r = robot.com(x) - robot.foot_pose(kin, setup.legs[side].foot)[1]
            W[6 * (side == LEFT) : 6 * (side == LEFT) + 6] += np.r_[f, np.cross(r, f)]
        t = n * s.time_step
        t_ref = t - 2 * s.time_step  # the references were set two ticks ago
        # a quadratic joint trajectory of the time since t, evaluated by numpy's polynomials;
        # the references hold its value, rate and acceleration at t_ref
        coeffs = rng.normal(size=(N, 3)) * [0.002, 0.05, 0.5]
        coeffs[:, 0] += x[12:]
        traj = [Polynomial(c) for c in coeffs]
        dt = t_ref - t
        ref = np.r_[
            [p(dt) for p in traj], [p.deriv()(dt) for p in traj], [p.deriv(2)(dt) for p in traj],
            t_ref,
        ]  # fmt: skip
        lc.GetInputPort("state").FixValue(ctx, np.r_[x, v])
        lc.GetInputPort("plan").FixValue(ctx, walking_plan(setup, s.phase(n).stance))
        lc.GetInputPort("foot_wrench_ref").FixValue(ctx, W)
        ctx.SetDiscreteState(0, ref)
        ctx.SetTime(t)
        tau = lc.GetOutputPort("joint_torque").Eval(ctx)
        assert np.all(np.abs(tau) < robot.joint_effort), (n, tau)  # not clipped (see below)
        # the servo's target: the PD toward the trajectory at the output's time t
        pos = np.array([p(0.0) for p in traj])
        vel = np.array([p.deriv()(0.0) for p in traj])
        acc = np.array([p.deriv(2)(0.0) for p in traj])
        qdd = acc + lc.kp * (pos - x[12:]) + lc.kd * (vel - v[6:])
        wrenches = [(setup.legs[side].foot, W[:6] if side == RIGHT else W[6:]) for side in sides]
        ref_plant = DrakeReference(robot, x, v)
        vdot = ref_plant.forward_dynamics(tau, wrenches)
        servo = np.setdiff1d(np.arange(N), np.concatenate([setup.legs[d].joints for d in sides]))
        # forward dynamics of torques from an inverse-dynamics solve: rounding through H^-1
        # (condition ~1e4) of ~1e2 N m terms, 1e-8 relative to the accelerations
        scale = max(1.0, np.abs(qdd).max())
        np.testing.assert_allclose(vdot[6 + servo], qdd[servo], rtol=0, atol=1e-8 * scale)
        for side in sides:
            foot = setup.legs[side].foot
            J = ref_plant.sole_jacobian(foot)
            still = J @ vdot + ref_plant.sole_bias(foot) + SOLE_DAMPING * (J @ v)
            np.testing.assert_allclose(still, 0.0, atol=1e-8 * scale)
    # a tenfold weight on the right sole (single support right): the ankle and knee torques
    # exceed the 150 N m limit and are clipped to it, exactly
    n = s.start_ticks + 100
    assert s.phase(n).support == RIGHT
    saturated = lc.num_saturated
    lc.GetInputPort("foot_wrench_ref").FixValue(
        ctx, np.r_[0, 0, 3000.0, 50.0, 50.0, 0, 0, 0, 0, 0, 0, 0]
    )
    ctx.SetTime(n * s.time_step)
    tau = lc.GetOutputPort("joint_torque").Eval(ctx)
    limit = robot.joint_effort
    clipped = np.abs(tau) == limit
    assert clipped.any() and np.all(np.abs(tau) <= limit) and lc.num_saturated == saturated + 1


def test_leg_update_tracks_the_swing_reference(setup):
    """The swing update's joint references put the sole at the swing position (1e-7: the IK
    tolerance), their rates give it the swing velocity with the measured base velocity
    (1e-9), the accelerations are the backward difference and the other joints are held."""
    robot, s = setup.robot, setup.schedule
    lc, ctx = make_leg_controller(setup)
    rng = np.random.default_rng(3)
    N = robot.num_joints
    n = s.start_ticks + s.ds_ticks + 120  # tick n + 1 is in the swing of step 0
    ph = s.phase(n + 1)
    assert ph.swing_phase > 0
    plan = walking_plan(setup, ph.stance)
    swing = setup.legs[LEFT if ph.stance == RIGHT else RIGHT]
    x = setup.x0.copy()
    v = rng.normal(size=robot.num_velocities) * 0.1
    t = n * s.time_step
    lc.GetInputPort("state").FixValue(ctx, np.r_[x, v])
    lc.GetInputPort("plan").FixValue(ctx, plan)
    lc.GetInputPort("foot_wrench_ref").FixValue(ctx, np.zeros(12))
    ctx.SetTime(t)
    state = ctx.get_mutable_discrete_state()
    # The last update 4 ticks ago (a control period) and 2 ticks ago (an extra update before
    # a support change): the acceleration is the difference over that time.
    news = {}
    for back in (4, 2):
        old = np.r_[setup.x0[12:], rng.normal(size=2 * N) * 0.1, t - back * s.time_step]
        ctx.SetDiscreteState(0, old)
        lc._update(ctx, state)
        news[back] = (old, state.get_vector(0).get_value().copy())
    old, new = news[4]
    p0, p1 = plan[PLAN_P_SWING0], plan[PLAN_P_LAND]
    p_ref = swing_position(p0, p1, 0.04, ph.swing_phase)
    v_ref = swing_velocity(p0, p1, 0.04, ph.swing_phase, s.swing_duration)
    x_ik = x.copy()
    x_ik[12:] = new[:N]
    kin = robot.kinematics(x_ik)
    R, p = robot.foot_pose(kin, swing.foot)
    assert np.abs(p - p_ref).max() < 1e-7 and np.abs(R - np.eye(3)).max() < 1e-7
    v_ik = v.copy()
    v_ik[6:] = new[N : 2 * N]
    assert np.allclose(
        foot_jacobian(robot, kin, swing.foot) @ v_ik, np.r_[0, 0, 0, v_ref], atol=1e-9
    )
    others = np.setdiff1d(np.arange(N), swing.joints)
    assert np.array_equal(new[others], old[others])
    assert not new[N + others].any() and not new[2 * N + others].any()
    for back, (old, new) in news.items():
        want = (new[N + swing.joints] - old[N + swing.joints]) / (back * s.time_step)
        assert np.array_equal(new[2 * N + swing.joints], want) and new[3 * N] == t


def test_leg_controller_acts_before_a_lift_off_off_the_control_grid(setup):
    """With 51 ticks of double support and a 4-tick control period, the lift-off of step 0 is
    off the control grid: the per-tick event updates the references on the tick before it
    (the first swing tick: the sole reference is the swing start, no feedforward
    acceleration), and leaves them alone on the other ticks between control ticks."""
    robot, s = setup.robot, setup.schedule
    lc, ctx = make_leg_controller(setup)
    n_off = s.start_ticks + s.ds_ticks  # first swing tick of step 0
    assert n_off % lc.control_ticks != 0 and s.phase(n_off).swing_phase == 0.0
    N = robot.num_joints
    plan = walking_plan(setup, s.phase(n_off).stance)
    swing = setup.legs[LEFT if s.phase(n_off).stance == RIGHT else RIGHT]
    lc.GetInputPort("state").FixValue(ctx, np.r_[setup.x0, np.zeros(robot.num_velocities)])
    lc.GetInputPort("plan").FixValue(ctx, plan)
    lc.GetInputPort("foot_wrench_ref").FixValue(ctx, np.zeros(12))
    stale = np.r_[setup.x0[12:] + 0.3, np.zeros(2 * N), 0.0]  # held since the last swing
    acted = []
    for n in range(n_off - 3, n_off + 1):
        if n % lc.control_ticks == 0:
            continue
        ctx.SetDiscreteState(0, stale)
        ctx.SetTime(n * s.time_step)
        state = ctx.get_mutable_discrete_state()
        lc._on_tick(ctx, state)
        if not np.array_equal(state.get_vector(0).get_value(), stale):
            acted.append(n)
            new = state.get_vector(0).get_value().copy()
    assert acted == [n_off - 1]
    x_ik = setup.x0.copy()
    x_ik[12:] = new[:N]
    _, p = robot.foot_pose(robot.kinematics(x_ik), swing.foot)
    # 1e-7: the IK tolerance; the swing starts at PLAN_P_SWING0.
    assert np.abs(p - plan[PLAN_P_SWING0]).max() < 1e-7
    assert not new[2 * N : 3 * N].any() and new[3 * N] == (n_off - 1) * s.time_step


def test_planner_acts_only_before_step_starts(setup):
    """The planner's per-tick update changes the plan only on the tick before a step start."""
    s = setup.schedule
    fp = FootstepPlanner(setup.robot, setup.legs, s, setup.planner, setup.initial_plan)
    ctx = fp.CreateDefaultContext()
    fp.GetInputPort("state").FixValue(ctx, np.r_[setup.x0, np.zeros(setup.robot.num_velocities)])
    state = ctx.get_mutable_discrete_state()
    acted = []
    for n in range(s.start_ticks - 3, s.start_ticks + 2 * s.step_ticks + 3):
        ctx.SetTime(n * s.time_step)
        before = state.get_vector(0).get_value().copy()
        fp._update(ctx, state)
        if not np.array_equal(state.get_vector(0).get_value(), before):
            acted.append(n)
    starts = [s.step_start_tick(k) - 1 for k in range(3)]
    assert acted == starts and fp.num_decisions == 3


def test_vectorized_commands_equal_the_scalar_command(setup):
    """WalkingReference.commands(t) (the log's com_ref) equals command(t) sample by sample,
    across the initial quintic, its join with the gait orbit and the walk (to 1e-15 m: the
    vectorized transcendental functions may round differently in the last bit)."""
    ref = setup.reference
    t = np.concatenate([np.linspace(0.0, 10.0, 997), [ref.t_join, np.nextafter(ref.t_join, 0)]])
    P, V, A = ref.commands(t)
    for i, ti in enumerate(t):
        p, v, a = ref.command(ti)
        np.testing.assert_allclose(P[i], p, rtol=0, atol=1e-15)
        np.testing.assert_allclose(V[i], v, rtol=0, atol=1e-14)
        np.testing.assert_allclose(A[i], a, rtol=0, atol=1e-13)
