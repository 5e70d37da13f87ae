"""FootstepPlanner (walking.controllers): the DIPM landing decision (Eq 39) and its plan vector.

The planner's discrete update is run through Drake (`EvalUniquePeriodicDiscreteUpdate`) on
a state fed just before a step start, and its plan is checked against references computed
apart from it: the COM, its velocity and the sole centers from Drake's MultibodyPlant (not the
package's Newton-Euler kinematics), the touchdown state one tick ahead by the exact LIPM
(`dipm.lipm_state`, the closed form of Eq 37's pendulum), Eq 38's one-step prediction by the
same closed form over T, and the landing point by `FootPlacementPlanner.next_landing` (the
DIPM feedback of Eq 39, tested in test_pendulum.py) on those independently computed states.
"""

import numpy as np
import pytest

from biped_drake.config import WalkConfig
from biped_drake.control import dipm
from biped_drake.control.plan import (
    PLAN_COM0,
    PLAN_P_LAND,
    PLAN_P_STANCE,
    PLAN_P_SWING0,
    PLAN_SIZE,
    PLAN_STANCE,
    PLAN_STEP,
    PLAN_U,
    PLAN_W_HAT,
    PLAN_X3,
)
from biped_drake.gait import LEFT, RIGHT
from biped_drake.model.legs import standing_pose
from biped_drake.walking.planner import FootstepPlanner
from biped_drake.walking.setup import make_setup

GAIN = 0.5  # the disturbance filter gain under test (WalkConfig's default)


@pytest.fixture(scope="module")
def setup():
    return make_setup(WalkConfig())


def drake_com_and_soles(robot, legs, x, v):
    """Return (p_c, v_c, {side: sole center}) [m, m/s] in W from Drake's MultibodyPlant."""
    plant = robot.plant
    ctx = plant.CreateDefaultContext()
    q, vd = robot.to_drake(x, v)
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, vd)
    p_c = plant.CalcCenterOfMassPositionInWorld(ctx)
    v_c = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)
    world = plant.world_frame()
    soles = {}
    for side, leg in legs.items():
        frame = plant.GetBodyByName(robot.link_names[leg.foot.link]).body_frame()
        soles[side] = plant.CalcPointsPositions(ctx, frame, leg.foot.center_L, world)[:, 0]
    return p_c, v_c, soles


def walking_state(setup, k, rng, stance_xy, swing_xy, com_offset, vel_offset):
    """Return (x, v): a standing pose with the soles at stance_xy / swing_xy, the COM at step k's
    commanded touchdown position + com_offset and its velocity at the command + vel_offset
    (plus random joint rates: the COM velocity then needs the COM Jacobian, not just v_B)."""
    robot, legs = setup.robot, setup.legs
    cmd = setup.planner.command(k)  # rows x, y of [p_c, pdot_c, p_g]
    stance = setup.schedule.stance_of(k)
    feet = {stance: np.r_[stance_xy, 0.0], (LEFT if stance == RIGHT else RIGHT): np.r_[swing_xy, 0]}
    x = standing_pose(robot, legs, feet[RIGHT], feet[LEFT], com_xy=cmd[:, 0] + com_offset)
    v = np.zeros(robot.num_velocities)
    v[6:] = rng.normal(size=robot.num_joints) * 0.005
    v[:2] = cmd[:, 1] + vel_offset  # base velocity; the COM's differs by the joint rates
    return x, v


def decide(fp, context, n, x, v):
    """Feed (x, v) at tick n, run the planner's discrete update; return the new plan."""
    context.SetTime(n * fp.schedule.time_step)
    fp.GetInputPort("state").FixValue(context, np.r_[x, v])
    return fp.EvalUniquePeriodicDiscreteUpdate(context).get_vector(0).get_value().copy()


def first_decision(fp, context, setup, rng):
    """Return (x, v, plan) of step 0's decision from a state near the command: the feet of the
    initial stance, the COM 1 mm / -0.8 mm off the commanded touchdown position and 2 mm/s /
    -1 mm/s off its velocity (plus the joint rates'), so Eq 39's feedback acts (its gains,
    10.2 and 2.2 s, make that centimeters of landing shift)."""
    robot = setup.robot
    kin = robot.kinematics(setup.x0)
    feet = {side: robot.foot_pose(kin, leg.foot)[1][:2] for side, leg in setup.legs.items()}
    x, v = walking_state(setup, 0, rng, feet[RIGHT], feet[LEFT], [0.001, -0.0008], [0.002, -0.001])
    return x, v, decide(fp, context, setup.schedule.step_start_tick(0) - 1, x, v)


def expected_plan(setup, k, x, v, old_plan, gain):
    """The plan of step k from independent references (see the module docstring)."""
    robot, s, planner = setup.robot, setup.schedule, setup.planner
    h, omega = s.time_step, planner.omega
    p_c, v_c, soles = drake_com_and_soles(robot, setup.legs, x, v)
    # The touchdown state one tick ahead on the ending step's pendulum (its pivot: the
    # previous stance foot, or before step 0 the foot the initial movement swings over).
    pivot = old_plan[PLAN_P_STANCE] if k > 0 else old_plan[PLAN_P_SWING0]
    p1, v1, _ = dipm.lipm_state(p_c[:2], v_c[:2], pivot[:2], omega, h)
    p1 = np.r_[p1, p_c[2] + h * v_c[2]]  # no pendulum in z: constant velocity over a tick
    v1 = np.r_[v1, v_c[2]]
    stance = s.stance_of(k)
    p_st = np.r_[soles[stance][:2], 0.0]  # on the ground (height 0)
    p_sw = np.r_[soles[LEFT if stance == RIGHT else RIGHT][:2], 0.0]
    x3 = np.stack([p1[:2], v1[:2], p_st[:2]], axis=-1)  # rows x, y
    w_hat = old_plan[PLAN_W_HAT].reshape(2, 3).copy()
    if k > 0 and gain > 0.0:
        # Eq 38's prediction from the previous touchdown: the LIPM over T, then p_g = u
        prev = old_plan[PLAN_X3].reshape(2, 3)
        pc_T, vc_T, _ = dipm.lipm_state(prev[:, 0], prev[:, 1], prev[:, 2], omega, planner.T)
        pred = np.stack([pc_T, vc_T, old_plan[PLAN_U]], axis=-1)
        w_hat[0] += gain * ((x3 - pred)[0] - w_hat[0])  # sagittal plane only
    land = planner.next_landing(k, p1[:2], v1[:2], p_st[:2], planner.compensation(w_hat))
    return dict(step=k, stance=stance, p_st=p_st, p_sw=p_sw, land=land, com=np.r_[p1, v1],
                x3=x3, w_hat=w_hat)  # fmt: skip


def check_plan(plan, want, setup, k):
    """Assert every field of the plan layout against the expected values."""
    omega, h = setup.planner.omega, setup.schedule.time_step
    v_c = np.linalg.norm(want["com"][3:5])
    # The planner steps the touchdown state one tick ahead by a second-order Taylor step;
    # the reference is the exact LIPM: they differ by omega^2 h^2 |v| / 2 in velocity
    # (~1e-6 m/s here) and omega^2 h^3 |v| / 6 in position (~1e-9 m); twice that bounds it.
    tol_v, tol_p = omega**2 * h**2 * v_c, omega**2 * h**3 * v_c / 3.0 + 1e-12
    assert plan.shape == (PLAN_SIZE,)
    assert plan[PLAN_STEP] == k and plan[PLAN_STANCE] == want["stance"]
    # sole centers: the package's kinematics against Drake's (rounding, 1e-12 m)
    np.testing.assert_allclose(plan[PLAN_P_STANCE], want["p_st"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan[PLAN_P_SWING0], want["p_sw"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plan[PLAN_COM0][:3], want["com"][:3], rtol=0, atol=tol_p)
    np.testing.assert_allclose(plan[PLAN_COM0][3:], want["com"][3:], rtol=0, atol=tol_v)
    x3 = plan[PLAN_X3].reshape(2, 3)
    np.testing.assert_allclose(x3[:, 0], want["x3"][:, 0], rtol=0, atol=tol_p)
    np.testing.assert_allclose(x3[:, 1], want["x3"][:, 1], rtol=0, atol=tol_v)
    np.testing.assert_allclose(x3[:, 2], want["x3"][:, 2], rtol=0, atol=1e-12)
    # the landing is linear in the state: Eq 39's gains (f_0 = 10.2, f_1 = 2.2 s here) carry
    # the tolerances over, and the compensation adds < 1 s per m/s of the estimate's error
    f = np.abs(setup.planner.gains).max(axis=0)
    tol_land = f[0] * tol_p + (f[1] + 1.0) * tol_v
    np.testing.assert_allclose(plan[PLAN_W_HAT], want["w_hat"].ravel(), rtol=0, atol=tol_v)
    np.testing.assert_allclose(plan[PLAN_U], want["land"], rtol=0, atol=tol_land)
    np.testing.assert_allclose(plan[PLAN_P_LAND], np.r_[want["land"], 0.0], rtol=0, atol=tol_land)


def test_footstep_plan_is_the_dipm_landing_of_the_measured_state(setup):
    """Just before steps 0 and 1 the planner's update writes the DIPM landing (Eq 39) of the
    measured COM state, the disturbance estimate of Eq 38's residual and the plan layout."""
    s, planner, robot = setup.schedule, setup.planner, setup.robot
    fp = FootstepPlanner(robot, setup.legs, s, planner, setup.initial_plan, disturbance_gain=GAIN)
    context = fp.CreateDefaultContext()
    rng = np.random.default_rng(21)
    plan0 = setup.initial_plan
    x, v, plan1 = first_decision(fp, context, setup, rng)
    want0 = expected_plan(setup, 0, x, v, plan0, GAIN)
    check_plan(plan1, want0, setup, 0)
    assert want0["stance"] == RIGHT and not plan1[PLAN_W_HAT].any()  # no estimate yet
    # the state was off the command: the landing moved off the commanded foothold
    assert np.abs(plan1[PLAN_U] - planner.command(1)[:, 2]).max() > 1e-3
    # step 1: the left foot landed at step 0's landing point; the state differs from Eq 38's
    # prediction, so the disturbance estimate (sagittal) is nonzero and offsets the landing
    context.SetDiscreteState(0, plan1)
    x, v = walking_state(
        setup, 1, rng, plan1[PLAN_U] + [0.002, 0.001], plan1[PLAN_P_STANCE][:2], [-0.0005, 0.001],
        [0.001, 0.0],
    )  # fmt: skip
    plan2 = decide(fp, context, s.step_start_tick(1) - 1, x, v)
    want1 = expected_plan(setup, 1, x, v, plan1, GAIN)
    check_plan(plan2, want1, setup, 1)
    assert want1["stance"] == LEFT
    assert np.abs(plan2[PLAN_W_HAT][:3]).max() > 1e-3 and not plan2[PLAN_W_HAT][3:].any()


def test_footstep_planner_without_compensation_is_the_papers_dipm(setup):
    """disturbance_gain = 0 (the paper's DIPM): the estimate stays zero and the landing is the
    Eq 39 feedback alone, although the state is off Eq 38's prediction."""
    s, planner, robot = setup.schedule, setup.planner, setup.robot
    fp = FootstepPlanner(robot, setup.legs, s, planner, setup.initial_plan, disturbance_gain=0.0)
    context = fp.CreateDefaultContext()
    rng = np.random.default_rng(22)
    _, _, old = first_decision(fp, context, setup, rng)
    context.SetDiscreteState(0, old)
    x, v = walking_state(
        setup, 1, rng, old[PLAN_U] + [0.003, -0.002], old[PLAN_P_STANCE][:2], [0.001, 0.0],
        [-0.002, 0.001],
    )  # fmt: skip
    new = decide(fp, context, s.step_start_tick(1) - 1, x, v)
    want = expected_plan(setup, 1, x, v, old, 0.0)
    check_plan(new, want, setup, 1)
    assert not new[PLAN_W_HAT].any()
    # with the compensating planner the same state gives another landing: the gain matters
    with_gain = expected_plan(setup, 1, x, v, old, GAIN)
    assert np.abs(with_gain["land"] - want["land"]).max() > 1e-4
