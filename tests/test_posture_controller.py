"""Tests of walking.controllers.PostureController: one Drake discrete update of Eq 16 + the QP.

The reference is independent of the controller's code path: the COM and the sole frames from
Drake's MultibodyPlant, Eq 16 written out here, and the foot-wrench QP of Eqs 22-36 built as
its own MathematicalProgram (Eq 14 and the Eq 29 limits typed out) and solved by Clarabel.
"""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions
from pydrake.systems.analysis import Simulator

from biped_drake.config import WalkConfig
from biped_drake.control.foot_wrench_qp import FootWrenchQP
from biped_drake.control.posture import PostureGains
from biped_drake.gait import DOUBLE, LEFT, RIGHT
from biped_drake.model.dynamics import GRAVITY
from biped_drake.walking.controllers import PostureController
from biped_drake.walking.setup import make_setup

MU_MARGIN = 0.9  # the QP's friction is 0.9 of the model's (as in the walking diagram)


@pytest.fixture(scope="module")
def standing():
    """The default walk's setup, its QP parameters and a PostureController built from them."""
    config = WalkConfig()
    setup = make_setup(config)
    p, foot = config.posture, setup.robot.feet[0]
    params = dict(
        mu=MU_MARGIN * config.contact.friction, mu_yaw=p.yaw_friction,
        d_x=foot.half_length - p.zmp_margin, d_y=foot.half_width - p.zmp_margin,
        weights=p.weights, eps=p.eps,
    )  # fmt: skip
    gains = PostureGains(p.kp_com, p.kd_com, p.kp_att, p.kd_att)
    controller = PostureController(
        setup.robot, setup.legs, setup.schedule, setup.reference, FootWrenchQP(**params),
        gains, setup.inertia, control_ticks=config.control_ticks,
    )  # fmt: skip
    return setup, params, gains, controller


def skew(a):
    """[a x] built column by column from cross products with the unit vectors."""
    return np.column_stack([np.cross(a, e) for e in np.eye(3)])


def reference_qp(u, r, R_WS, support, params):
    """f_A (12,) of Eqs 22-36 by Clarabel: cost 1/2 |K f - u|^2_C1 + eps/2 f^T C2 f (Eq 27 in
    double support; 0 in single support, where the swing wrench is fixed to zero), the
    limits of Eq 29 on each supporting foot's wrench in its sole frame."""
    K = np.hstack([np.block([[np.eye(3), np.zeros((3, 3))], [skew(rk), np.eye(3)]]) for rk in r])
    C1 = np.diag(params["weights"])
    C2 = np.block([[np.eye(6), -np.eye(6)], [-np.eye(6), np.eye(6)]]) * all(support)
    prog = MathematicalProgram()
    f = prog.NewContinuousVariables(12, "f_A")
    prog.AddQuadraticCost(K.T @ C1 @ K + params["eps"] * C2, -K.T @ C1 @ u, f, is_convex=True)
    mu, mu_yaw, d_x, d_y = (params[k] for k in ("mu", "mu_yaw", "d_x", "d_y"))
    for k in range(2):
        if not support[k]:
            prog.AddLinearEqualityConstraint(np.eye(6), np.zeros(6), f[6 * k : 6 * k + 6])
            continue
        R = R_WS[k]  # a sole-frame component i of a world vector w is R[:, i] . w
        rows = [np.r_[-R[:, 2], np.zeros(3)]]  # -f_z <= 0 (Eq 17)
        for i, bound, moment in ((0, mu, 0), (1, mu, 0), (0, d_y, 1), (1, d_x, 1), (2, mu_yaw, 1)):
            for sign in (1.0, -1.0):  # +-(f_x, f_y; n_x, n_y, n_z) <= bound f_z (Eqs 18-21)
                row = np.r_[-bound * R[:, 2], np.zeros(3)]
                row[3 * moment : 3 * moment + 3] += sign * R[:, i]
                rows.append(row)
        G = np.array(rows)
        prog.AddLinearConstraint(G, np.full(11, -np.inf), np.zeros(11), f[6 * k : 6 * k + 6])
    options = SolverOptions()
    for key in ("tol_gap_abs", "tol_gap_rel", "tol_feas"):
        options.SetOption(ClarabelSolver.id(), key, 1e-10)
    result = ClarabelSolver().Solve(prog, None, options)
    assert result.is_success()
    return result.GetSolution(f), K


def test_posture_controller_update_equals_eq16_and_clarabel_qp(standing):
    """One discrete update at t = 0 (standing, initial plan) writes the foot-wrench reference
    of Eq 16 + the QP (against MultibodyPlant kinematics and Clarabel) and the COM target."""
    setup, params, gains, controller = standing
    robot = setup.robot
    context = controller.CreateDefaultContext()
    state = np.r_[setup.x0, np.zeros(robot.num_velocities)]
    controller.GetInputPort("state").FixValue(context, state)
    controller.GetInputPort("plan").FixValue(context, setup.initial_plan)
    before = context.get_discrete_state(0).get_value().copy()
    # The events due at t = 0 (a control tick), as a simulation of the controller alone runs
    # them (it has several periodic events: the control ticks and the ticks before support
    # changes, so there is no unique periodic update to evaluate).
    sim = Simulator(controller, context)
    sim.AdvanceTo(0.5 * setup.schedule.time_step)
    f_A = context.get_discrete_state(0).get_value().copy()
    target = context.get_discrete_state(1).get_value().copy()
    assert not np.array_equal(f_A, before)  # the update ran (tick 0 is a control tick)

    # What the update is for: tick 1's phase and COM target (inputs of the posture law).
    h = setup.schedule.time_step
    support = setup.schedule.phase(1).support
    sup = (support in (DOUBLE, RIGHT), support in (DOUBLE, LEFT))
    p_ref, v_ref, a_ref = setup.reference.posture_target(h, setup.initial_plan)
    np.testing.assert_array_equal(target, np.r_[p_ref, v_ref, a_ref])

    # Kinematics by MultibodyPlant: COM, base attitude, sole frames.
    plant = robot.plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, robot.to_drake(setup.x0, np.zeros(robot.num_velocities))[0])
    p_c = plant.CalcCenterOfMassPositionInWorld(ctx)
    R_WB = setup.x0[3:12].reshape(3, 3)
    R_WS, p_WS = [], []
    for side in (RIGHT, LEFT):
        foot = setup.legs[side].foot
        X_WL = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName(foot.name))
        R_WS.append(X_WL.rotation().matrix() @ foot.R_LS)
        p_WS.append(X_WL.translation() + X_WL.rotation().matrix() @ foot.center_L)

    # Eq 16 at rest (v = 0, w = 0, R_ref = I): u = M (Kp e + Kd v_ref + a_ref) - M g; I Kp e_R.
    M = robot.total_mass
    aa = RotationMatrix.ProjectToRotationMatrix(R_WB.T).ToAngleAxis()  # log(I R_WB^T)
    u = np.r_[
        M * (gains.kp_com * (p_ref - p_c) + gains.kd_com * v_ref + a_ref) + [0.0, 0.0, M * GRAVITY],
        setup.inertia * gains.kp_rot * aa.angle() * aa.axis(),
    ]
    f_ref, K = reference_qp(u, [p - p_c for p in p_WS], R_WS, sup, params)
    # 1e-4 N: Clarabel's 1e-10 gap on the eps-curvature (internal force) direction, with
    # margin; the realized wrench is better conditioned (1e-6 N, N m).
    np.testing.assert_allclose(f_A, f_ref, atol=1e-4)
    np.testing.assert_allclose(K @ f_A, K @ f_ref, atol=1e-6)
    assert f_A[2] + f_A[8] > 0.5 * M * GRAVITY  # the feet carry the weight
    assert controller.qp.last_info.success and not controller.qp.last_info.used_fallback
