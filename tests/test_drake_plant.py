"""DrakePlant (issue 6): MultibodyPlant (SAP) behind ImpulsePlant's ports; closed-form contact."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource, VectorLogSink

from biped_drake import model_path
from biped_drake.model.robot import RobotModel
from biped_drake.model.terrain import Slope, Terrain, terrain_from_spec
from biped_drake.report.metrics import foot_slip
from biped_drake.sim.drake_plant import DrakePlant, relaxation_time_for_restitution
from biped_drake.sim.impulse_plant import ImpulsePlant

h = 2.0**-10  # [s], exact in binary (DESIGN, drake#15021)
G = 9.81  # [m/s^2]
HALF_HEIGHT = 0.025  # [m] models/box.urdf: the COM is 0.025 m above the sole
K = 1.0e6  # [N/m] DrakePlant's default point stiffness


@pytest.fixture(scope="module")
def box():
    return RobotModel.from_file(model_path("box.urdf"))


@pytest.fixture(scope="module")
def biped():
    return RobotModel.from_file(model_path("biped20.urdf"))


def lowest_point(robot, x):
    """The height [m] of the robot's lowest contact point at configuration x."""
    return robot.contact_points_W(robot.kinematics(x))[:, 2].min()


def standing_x0(robot, clearance=0.0):
    """The neutral configuration lifted so the lowest contact point is at `clearance` [m]."""
    x = robot.neutral_configuration()
    return robot.neutral_configuration(p_B=(0.0, 0.0, clearance - lowest_point(robot, x)))


def pd_hold(robot, kp=300.0):
    """Joint PD gains (kp, kd) (N,): stiffness kp [N m/rad], each joint critically damped.

    kd_j = 2 sqrt(kp I_j) with I_j = 1 / (H^-1)_jj the joint's effective inertia at the
    neutral pose: the explicit velocity feedback is stable at h for every joint (kd h / I =
    2 sqrt(kp / I) h <= 0.93 < 2 for the lightest joint).
    """
    H = robot.mass_matrix(robot.neutral_configuration())
    inertia = 1.0 / np.diag(np.linalg.inv(H))[6:]
    return np.full(robot.num_joints, kp), 2.0 * np.sqrt(kp * inertia)


def simulate(plant, x0, v0, T, torque=None, pd=None):
    """Run plant (optionally with constant torque or a joint PD hold) for T s; return logs.

    pd = (kp (N,), kd (N,), theta_ref (N,)): tau = kp (theta_ref - theta) - kd omega.

    Returns (t (K,), x (K, 12+N), v (K, 6+N), foot_wrenches (K, 6 nf), impulses (K, 3m)),
    sampled each step; entry k is the state after k updates (t = k h).
    """
    robot = plant.robot
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    N = robot.num_joints
    if pd is not None:
        kp, kd, theta_ref = pd
        D = np.zeros((N, 18 + 2 * N))
        D[:, 12 : 12 + N] = -np.diag(kp)
        D[:, 18 + N :] = -np.diag(kd)
        ctrl = builder.AddSystem(AffineSystem(D=D, y0=kp * np.asarray(theta_ref)))
        builder.Connect(plant.GetOutputPort("state"), ctrl.get_input_port())
        builder.Connect(ctrl.get_output_port(), plant.GetInputPort("joint_torque"))
    elif torque is not None:
        src = builder.AddSystem(ConstantVectorSource(np.asarray(torque, dtype=float)))
        builder.Connect(src.get_output_port(), plant.GetInputPort("joint_torque"))
    logs = {}
    for name in ("state", "foot_wrenches", "contact_impulses"):
        port = plant.GetOutputPort(name)
        logs[name] = builder.AddSystem(VectorLogSink(port.size(), h))
        builder.Connect(port, logs[name].get_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    plant.set_state(plant.GetMyMutableContextFromRoot(context), x0, v0)
    sim.AdvanceTo(T)
    data = {k: s.FindLog(context).data().T for k, s in logs.items()}
    t = logs["state"].FindLog(context).sample_times()
    s = data["state"]
    nx = 12 + N
    return t, s[:, :nx], s[:, nx:], data["foot_wrenches"], data["contact_impulses"]


# ---------------------------------------------------------------------- interface
@pytest.mark.parametrize("model", ["biped20.urdf", "box.urdf"])
def test_ports_match_impulse_plant(model):
    """The inputs and the first four outputs have ImpulsePlant's names, sizes and order."""
    robot = RobotModel.from_file(model_path(model))
    drake, impulse = DrakePlant(robot, time_step=h), ImpulsePlant(robot, time_step=h)
    assert drake.num_input_ports() == impulse.num_input_ports() >= 1
    for i in range(impulse.num_input_ports()):
        a, b = drake.get_input_port(i), impulse.get_input_port(i)
        assert (a.get_name(), a.size()) == (b.get_name(), b.size())
    assert drake.get_input_port(0).get_name() == "joint_torque"
    for o in range(impulse.num_output_ports()):
        a, b = drake.get_output_port(o), impulse.get_output_port(o)
        assert (a.get_name(), a.size()) == (b.get_name(), b.size())
    assert drake.num_contact_points == impulse.num_contact_points


def test_no_direct_feedthrough(biped):
    """No output depends on joint_torque directly (sampled plant outputs; state -> adapter)."""
    plant = DrakePlant(biped, time_step=h)
    state = plant.GetOutputPort("state").get_index()
    assert not plant.HasDirectFeedthrough(plant.GetInputPort("joint_torque").get_index(), state)
    for i in range(plant.num_input_ports()):
        for o in range(plant.num_output_ports()):
            assert not plant.HasDirectFeedthrough(i, o), plant.get_output_port(o).get_name()
    assert not plant.HasAnyDirectFeedthrough()


@pytest.mark.parametrize("model", ["biped20.urdf", "box.urdf"])
def test_state_round_trips(model):
    """set_state(x, v) then the "state" port and get_state return (x, v); q, v are to_drake's."""
    robot = RobotModel.from_file(model_path(model))
    plant = DrakePlant(robot, time_step=h)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    mbp = plant.multibody_plant
    mbp_context = plant.GetSubsystemContext(mbp, context)
    for _ in range(10):
        quat = rng.normal(size=4)
        A = RotationMatrix(Quaternion(quat / np.linalg.norm(quat))).matrix()
        x = np.concatenate(
            [rng.normal(size=3), A.ravel(), rng.uniform(-1.5, 1.5, robot.num_joints)]
        )
        v = rng.normal(size=robot.num_velocities)
        plant.set_state(context, x, v)
        q_ref, vd_ref = robot.to_drake(x, v)
        np.testing.assert_array_equal(mbp.GetPositions(mbp_context), q_ref)
        np.testing.assert_array_equal(mbp.GetVelocities(mbp_context), vd_ref)
        # rotation -> quaternion -> rotation: rounding of unit-size numbers only
        s = plant.GetOutputPort("state").Eval(context)
        np.testing.assert_allclose(s, np.concatenate([x, v]), rtol=0, atol=1e-12)
        x2, v2 = plant.get_state(context)
        np.testing.assert_allclose(x2, x, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(v2, v)


def test_set_state_validates(box):
    """set_state rejects a wrong-size x and a non-rotation A_B with a ValueError."""
    plant = DrakePlant(box, time_step=h)
    context = plant.CreateDefaultContext()
    with pytest.raises(ValueError, match="x"):
        plant.set_state(context, np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match="rotation"):
        plant.set_state(context, np.r_[np.zeros(3), 2.0 * np.eye(3).ravel()], np.zeros(6))


def test_torque_maps_to_actuation_with_implicit_damping(biped):
    """One step in free fall without gravity: v1 = h (H + h D)^-1 [0; tau] (SAP's step).

    The joint torque enters in robot.joint_names order; SAP treats joint damping D implicitly.
    The reference is the robot's own Newton-Euler H (an independent implementation).
    """
    N = biped.num_joints
    rng = np.random.default_rng(11)
    tau = rng.normal(size=N)
    x0 = biped.neutral_configuration(p_B=(0.0, 0.0, 1.0), theta=rng.uniform(-0.5, 0.5, N))
    plant = DrakePlant(biped, time_step=h, gravity=(0.0, 0.0, 0.0))
    _, x, v, _, _ = simulate(plant, x0, np.zeros(6 + N), h, torque=tau)
    H = biped.mass_matrix(x0)
    D = np.zeros_like(H)
    D[6:, 6:] = np.diag(biped.damping)
    v_ref = h * np.linalg.solve(H + h * D, np.r_[np.zeros(6), tau])
    # a linear solve without contact: measured 2.6e-14 relative
    np.testing.assert_allclose(v[-1], v_ref, rtol=0, atol=1e-10 * np.abs(v_ref).max())
    np.testing.assert_allclose(x[-1, 12:], x0[12:] + h * v[-1, 6:], rtol=0, atol=1e-15)


def test_unconnected_torque_is_zero(biped):
    """With joint_torque unconnected the robot falls freely (zero actuation), as ImpulsePlant."""
    plant = DrakePlant(biped, time_step=h)
    sim = Simulator(plant)
    context = sim.get_mutable_context()
    x0 = standing_x0(biped, 1.0)
    plant.set_state(context, x0, np.zeros(biped.num_velocities))
    sim.AdvanceTo(10 * h)
    x, v = plant.get_state(context)
    np.testing.assert_allclose(v[2], -G * 10 * h, rtol=1e-12)  # free fall (symplectic Euler)
    np.testing.assert_allclose(v[6:], 0.0, atol=1e-12)  # a straight, unloaded tree: no joint motion
    np.testing.assert_allclose(x[12:], x0[12:], atol=1e-12)


# ---------------------------------------------------------------------- contact
def test_box_drop_settles_at_static_deflection(box):
    """A box dropped 0.1 m lands, sinks to m g / (4 k) on its 4 bottom corners, and stays."""
    drop = 0.1  # [m]
    plant = DrakePlant(box, time_step=h)
    t, x, v, W, imp = simulate(plant, standing_x0(box, drop), np.zeros(6), 1.0)
    V = math.sqrt(2 * G * drop)
    depth = HALF_HEIGHT - x[:, 2]
    assert depth.max() <= h * V  # implicit contact: at most one step of approach
    late = t >= 0.5
    static = box.total_mass * G / (4 * K)  # 2.45 um
    # SAP at rest: a linear solve of the spring forces; measured error ~1e-12 m
    np.testing.assert_allclose(depth[late], static, rtol=1e-6)
    assert np.abs(v[late]).max() < 1e-6  # at rest (measured ~1e-10)
    # the wrench on the sole is the weight, with no moment about the sole center (SAP's
    # solver tolerance: measured 1.2e-6 N)
    np.testing.assert_allclose(W[-1, :3], [0.0, 0.0, box.total_mass * G], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(W[-1, 3:], 0.0, atol=1e-6)
    p = imp[-1].reshape(-1, 3)
    np.testing.assert_allclose(p.sum(0) / h, W[-1, :3], rtol=1e-12, atol=1e-12)
    bottom = box.contact_p_L[:, 2] < 0
    np.testing.assert_allclose(p[bottom, 2], box.total_mass * G * h / 4, rtol=1e-6)
    np.testing.assert_array_equal(p[~bottom], 0.0)


def test_plastic_drop_bounce_is_bounded(box):
    """restitution 0: the first rebound reaches at most (e^-2)^2 of the drop height.

    e^-2 is the speed a critically damped linear contact releases its point with (the
    force clamp (.)_+ opens before the spring relaxes); SAP's implicit step only lowers it.
    """
    drop = 0.1
    plant = DrakePlant(box, time_step=h, restitution=0.0)
    assert plant.relaxation_time == pytest.approx(2.0 * math.sqrt(box.total_mass / 4 / K))
    t, x, _, _, _ = simulate(plant, standing_x0(box, drop), np.zeros(6), 0.45)
    z = x[:, 2] - HALF_HEIGHT
    k0 = int(np.argmin(z[: int(0.3 / h)]))
    apex = z[k0:].max()
    assert 0.0 < apex <= math.exp(-4.0) * drop  # measured 1.2 mm of 1.8 mm


# The rebound speed ratio sqrt(apex / drop) of the box dropped 0.1 m at h = 2^-10 s for
# restitution e = 0, 0.5, 1, as the README documents it ("Impulse contact vs. Drake's SAP",
# measured by diagrams/compare_plants.py).
SAP_REBOUND = {0.0: 0.11, 0.5: 0.18, 1.0: 0.21}


def test_restitution_raises_the_rebound_ratio_as_documented(box):
    """SAP's restitution (a relaxation time) is no coefficient: the rebound speed ratio rises
    with e, monotone, to the documented 0.11 / 0.18 / 0.21 for e = 0 / 0.5 / 1 (+-0.005)."""
    drop = 0.1
    ratio = {}
    for e in SAP_REBOUND:
        plant = DrakePlant(box, time_step=h, restitution=e)
        t, x, _, _, _ = simulate(plant, standing_x0(box, drop), np.zeros(6), 0.45)
        z = x[:, 2] - HALF_HEIGHT
        k0 = int(np.argmin(z[t < 0.3]))
        ratio[e] = math.sqrt(max(z[k0:].max(), 0.0) / drop)
    # measured 0.1090, 0.1782, 0.2104 (as compare_plants.py's); the band +-0.005 is the
    # README's rounding to two digits
    for e, documented in SAP_REBOUND.items():
        assert abs(ratio[e] - documented) <= 5e-3, (e, ratio[e])
    assert ratio[0.0] < ratio[0.5] < ratio[1.0] < 0.5  # monotone, and far below e = 1


def test_biped_pd_hold_settles_and_feet_carry_weight(biped):
    """The biped dropped 2 cm under a joint PD hold settles: f_z = m g, sum of depths = m g / k."""
    N = biped.num_joints
    plant = DrakePlant(biped, time_step=h)
    x0 = standing_x0(biped, 0.02)
    t, x, v, W, _ = simulate(plant, x0, np.zeros(6 + N), 1.5, pd=(*pd_hold(biped), np.zeros(N)))
    rest = t >= 1.3
    assert np.abs(v[rest]).max() < 1e-6  # at rest
    mg = biped.total_mass * G
    fz = W[rest][:, 2::6].sum(axis=1)
    np.testing.assert_allclose(fz, mg, rtol=1e-6)
    p = biped.contact_points_W(biped.kinematics(x[-1]))
    depth = np.maximum(0.0, -p[:, 2])
    sole = biped.contact_p_L[:, 2] < -1e-9
    # at rest f_n = k depth per point (no normal velocity): the depths add up to m g / k;
    # a sphere touches at its vertex to r (1 - cos tilt) ~ 1e-12 m here
    assert depth.sum() == pytest.approx(mg / K, rel=1e-5)
    assert np.all(depth[sole] > 0.0) and np.all(depth[~sole] == 0.0)
    assert depth.max() < 1e-4  # small penetration at rest (mean 35 um per sole corner)
    # the standing height: the neutral pose sunk by the corners' depth (the feet are level)
    assert x[-1, 2] == pytest.approx(x0[2] - 0.02 - depth[sole].mean(), abs=1e-7)


def test_box_at_rest_on_slope_wrench_balances_gravity(box):
    """At rest on an incline (mu > tan), f = (0, 0, m g) and n = m g c (n_W x z) about the sole.

    The COM is c = 0.025 m above the sole center along the slope normal n_W: the moment of
    the contact about the sole center cancels the moment of gravity about it.
    """
    theta, mu = 0.3, 0.8
    slope = Slope(theta)
    plant = DrakePlant(box, time_step=h, terrain=slope, friction=mu)
    c, s = math.cos(theta), math.sin(theta)
    A = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])  # flush on the incline
    n_W = slope.normal(np.zeros(2))
    t, x, v, W, _ = simulate(
        plant, np.concatenate([HALF_HEIGHT * n_W, A.ravel()]), np.zeros(6), 1.0
    )
    rest = t >= 0.5
    # SAP's regularized friction lets a loaded contact creep: measured 1.8e-6 m/s
    assert np.abs(v[rest]).max() < 1e-5
    mg = box.total_mass * G
    f_ref = np.tile([0.0, 0.0, mg], (rest.sum(), 1))
    np.testing.assert_allclose(W[rest][:, :3], f_ref, atol=1e-5)  # measured 2.3e-7 N
    moment = mg * HALF_HEIGHT * np.cross(n_W, [0.0, 0.0, 1.0])  # (0, 0.0725, 0) [N m]
    # the creep and SAP's solver tolerance: measured 1e-6 N m (1.4 % of the moment's 0.0725)
    np.testing.assert_allclose(W[rest][:, 3:], np.tile(moment, (rest.sum(), 1)), atol=1e-5)


def test_foot_wrenches_are_sums_of_point_forces(biped):
    """A foot's wrench is the sum of Drake's point forces on it and their moments about its sole."""
    N = biped.num_joints
    plant = DrakePlant(biped, time_step=h)
    theta = np.zeros(N)
    theta[biped.joint_index("r_ankle_roll")] = 0.05  # [rad] uneven loads while settling
    kp, kd = pd_hold(biped)
    D = np.zeros((N, 18 + 2 * N))
    D[:, 12 : 12 + N] = -np.diag(kp)
    D[:, 18 + N :] = -np.diag(kd)
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    ctrl = builder.AddSystem(AffineSystem(D=D, y0=kp * theta))  # PD hold at theta
    builder.Connect(plant.GetOutputPort("state"), ctrl.get_input_port())
    builder.Connect(ctrl.get_output_port(), plant.GetInputPort("joint_torque"))
    sim = Simulator(builder.Build())
    context = sim.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(context)
    x0 = biped.neutral_configuration(theta=theta)
    x0[2] -= lowest_point(biped, x0)
    plant.set_state(pc, x0, np.zeros(6 + N))
    sim.AdvanceTo(0.05)
    W = plant.GetOutputPort("foot_wrenches").Eval(pc).reshape(-1, 6)
    results = plant.GetOutputPort("contact_results").Eval(pc)
    mbp = plant.multibody_plant
    x, _ = plant.get_state(pc)
    kin = biped.kinematics(x)
    assert results.num_point_pair_contacts() > 0
    for k, foot in enumerate(biped.feet):
        body = mbp.GetBodyByName(foot.name).index()
        _, center = biped.foot_pose(kin, foot)
        f, n = np.zeros(3), np.zeros(3)
        for i in range(results.num_point_pair_contacts()):
            c = results.point_pair_contact_info(i)
            sign = 1.0 if c.bodyB_index() == body else -1.0 if c.bodyA_index() == body else 0.0
            f += sign * c.contact_force()
            n += sign * np.cross(c.contact_point() - center, c.contact_force())
        # the same sums in another order: rounding only
        np.testing.assert_allclose(W[k, :3], f, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(W[k, 3:], n, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("mu, v0", [(0.5, 1.0), (0.3, 0.5)])
def test_sliding_box_stops_after_coulomb_distance(box, mu, v0):
    """A box launched at v0 stops after v0^2/(2 mu g) at v0/(mu g) (SAP's regularized friction)."""
    plant = DrakePlant(box, time_step=h, friction=mu)
    x0 = standing_x0(box, -box.total_mass * G / (4 * K))  # at its static deflection
    t, x, v, _, _ = simulate(plant, x0, np.array([v0, 0, 0, 0, 0, 0]), 0.6)
    d = x[-1, 0] - x[0, 0]
    # SAP regularizes friction (creep below ~1e-4 m/s): measured -0.5 % (distance), +2 % (time)
    assert d == pytest.approx(v0**2 / (2 * mu * G), rel=1e-2)
    k_stop = int(np.argmax(np.abs(v[:, 0]) < 1e-4))
    assert t[k_stop] == pytest.approx(v0 / (mu * G), rel=3e-2)
    assert np.abs(v[k_stop:, 0]).max() < 1e-4 and abs(v[-1, 0]) < 1e-8  # stays stopped
    lift = x[:, 2].max() - x0[2]  # convex cone: the sliding sole separates ("gliding")
    assert 0.0 < lift <= (mu * v0) ** 2 / (2 * G)  # measured 6.8 mm of 12.7 (mu 0.5, v0 1)


def test_slope_terrain_box_slides_down(box):
    """On a Slope with mu < tan, the box accelerates down at g (sin - mu cos)."""
    theta, mu = 0.3, 0.1
    slope = Slope(theta)
    plant = DrakePlant(box, time_step=h, terrain=slope, friction=mu)
    c, s = math.cos(theta), math.sin(theta)
    A = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])  # flush on the incline
    p_B = HALF_HEIGHT * slope.normal(np.zeros(2))
    t, x, _, _, _ = simulate(plant, np.concatenate([p_B, A.ravel()]), np.zeros(6), 0.5)
    down = -np.array([c, 0.0, s])
    late = t >= 0.1  # after the contact's initial settling
    a_fit = 2.0 * np.polyfit(t[late], (x[late, :3] - p_B) @ down, 2)[0]
    assert a_fit == pytest.approx(G * (s - mu * c), rel=1e-3)  # measured 1.3e-4


def test_joint_limits_flag(biped):
    """joint_limits=False removes the model's joint limits; True keeps the robot's limits."""
    free = DrakePlant(biped, time_step=h).multibody_plant
    kept = DrakePlant(biped, time_step=h, joint_limits=True).multibody_plant
    for k, name in enumerate(biped.joint_names):
        assert free.GetJointByName(name).position_lower_limits()[0] == -np.inf
        assert free.GetJointByName(name).position_upper_limits()[0] == np.inf
        assert kept.GetJointByName(name).position_lower_limits()[0] == biped.joint_lower[k]
        assert kept.GetJointByName(name).position_upper_limits()[0] == biped.joint_upper[k]


def test_relaxation_time_for_restitution():
    """tau_d(e) = 2 zeta sqrt(m/k) with e = exp(-zeta pi / sqrt(1 - zeta^2)); e = 0 critical."""
    m, k = 2.0, 1e5
    assert relaxation_time_for_restitution(0.0, k, m) == pytest.approx(2 * math.sqrt(m / k))
    assert relaxation_time_for_restitution(1.0, k, m) == 0.0
    for e in (0.1, 0.5, 0.9):
        zeta = relaxation_time_for_restitution(e, k, m) / (2 * math.sqrt(m / k))
        assert math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)) == pytest.approx(e, rel=1e-12)
    with pytest.raises(ValueError, match="restitution"):
        relaxation_time_for_restitution(1.5, k, m)


class _NoBoxes(Terrain):
    """A user's own height field, without boxes(): DrakePlant cannot collide with it."""

    def height(self, p_xy):
        return np.zeros(np.shape(p_xy)[:-1])

    def normal(self, p_xy):
        return np.broadcast_to([0.0, 0.0, 1.0], np.shape(p_xy)[:-1] + (3,))

    def phi_and_normal(self, p_W):
        p = np.asarray(p_W, dtype=float)
        return p[..., 2], self.normal(p[..., :2])


# ---------------------------------------------------------------------- terrain
def _raised_tread(spec):
    """The terrain of spec and a box center (x, y) [m] above a raised tread or tile of it."""
    terrain = terrain_from_spec(spec)
    if spec.startswith("step"):
        return terrain, (terrain.start + 0.3, 0.0)  # the 0.2 m long box well on the tread
    # the first tile of the row y in [0, 0.3) higher than 1 cm; the box fits in it (0.05 m
    # margin along x, 0.1 m along y)
    S = terrain.size
    xc = terrain.start + S * (np.arange(20) + 0.5)
    heights = terrain.height(np.c_[xc, np.full(20, 0.5 * S)])
    return terrain, (xc[int(np.argmax(heights > 0.01))], 0.5 * S)


@pytest.mark.parametrize("spec", ["step:0.05", "tiles:0.03,0.3,1"])
def test_box_rests_on_a_raised_tread_on_both_plants(box, spec):
    """A box dropped 1 cm onto a raised tread (a step, a tile) rests on it at its height.

    ImpulsePlant's sole rests at its penetration slop below the tread (measured 1.0000e-4 m),
    SAP's at the static deflection m g / (4 k) = 2.45e-6 m (measured 2.453e-6 m).
    """
    terrain, (bx, by) = _raised_tread(spec)
    top = float(terrain.height(np.array([bx, by])))
    assert top > 0.01  # raised above the ground before it
    x0 = box.neutral_configuration(p_B=(bx, by, top + HALF_HEIGHT + 0.01))
    impulse = ImpulsePlant(box, time_step=h, terrain=terrain)
    drake = DrakePlant(box, time_step=h, terrain=terrain)
    for plant, depth, tol in (
        (impulse, impulse.slop, 1e-9),  # the slop, to the correction's convergence
        (drake, box.total_mass * G / (4 * K), 1e-8),  # a linear spring: SAP's tolerance
    ):
        t, x, v, _, _ = simulate(plant, x0, np.zeros(6), 1.0)
        late = t >= 0.6
        sole = x[late, 2] - HALF_HEIGHT  # the bottom face's height (A_B stays I)
        np.testing.assert_allclose(sole, top - depth, rtol=0, atol=tol)
        np.testing.assert_allclose(x[late, :2], np.tile([bx, by], (late.sum(), 1)), atol=1e-9)
        assert np.abs(v[late]).max() < 1e-6  # at rest (measured 7e-10 on SAP)


@pytest.mark.parametrize("spec", ["flat", "slope:10", "side-slope:-5", "stairs:0.05,0.3",
                                  "hole:0.05,0.2", "tiles:0.02,0.2,4"])  # fmt: skip
def test_ground_geometry_is_the_terrains_boxes(box, spec):
    """The ground is the terrain's boxes, filtered against the model's boxes, not its spheres."""
    terrain = terrain_from_spec(spec)
    plant = DrakePlant(box, time_step=h, terrain=terrain)
    boxes = terrain.boxes()
    inspector = plant.scene_graph.model_inspector()
    assert len(plant.ground_geometries) == len(boxes)
    for gid, ((R, p), size) in zip(plant.ground_geometries, boxes, strict=True):
        shape = inspector.GetShape(gid)
        np.testing.assert_array_equal([shape.width(), shape.depth(), shape.height()], size)
        X = inspector.GetPoseInFrame(gid)
        np.testing.assert_allclose(X.rotation().matrix(), R, atol=1e-15)
        np.testing.assert_array_equal(X.translation(), p)
    mbp = plant.multibody_plant
    own = set(g.get_value() for g in plant.contact_geometries)
    parsed = [g for g in mbp.GetCollisionGeometriesForBody(mbp.GetBodyByName("box"))
              if g.get_value() not in own]  # fmt: skip
    assert parsed
    for g in plant.ground_geometries[:50]:
        assert all(inspector.CollisionFiltered(a, g) for a in parsed)
        assert not any(inspector.CollisionFiltered(a, g) for a in plant.contact_geometries)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(restitution=1.01), ValueError, "restitution"),
        (dict(restitution=-0.5), ValueError, "restitution"),
        (dict(restitution="0"), TypeError, "restitution"),
        (dict(friction=-0.1), ValueError, "friction"),
        (dict(time_step=0.0), ValueError, "time_step"),
        (dict(time_step=float("nan")), ValueError, "time_step"),
        (dict(time_step="1e-3"), TypeError, "time_step"),
        (dict(gravity=(0.0, 0.0)), ValueError, "gravity"),
        (dict(terrain="flat"), TypeError, "terrain"),
        (dict(terrain=_NoBoxes()), ValueError, "terrain"),
        (dict(terrain_extent=((1.0, 0.0), (0.0, 1.0))), ValueError, "extent"),
        (dict(point_stiffness=0.0), ValueError, "point_stiffness"),
        (dict(relaxation_time=-1e-3), ValueError, "relaxation_time"),
        (dict(sphere_radius=0.0), ValueError, "sphere_radius"),
        (dict(near_rigid_threshold=-1.0), ValueError, "near_rigid_threshold"),
        (dict(joint_limits=1), TypeError, "joint_limits"),
    ],
)
def test_bad_arguments(box, kwargs, exc, match):
    """Bad plant arguments raise a clear exception naming the argument."""
    with pytest.raises(exc, match=match):
        DrakePlant(box, **kwargs)


def test_bad_robot():
    """A robot without a model file raises TypeError."""
    with pytest.raises(TypeError, match="robot"):
        DrakePlant(object(), time_step=h)


# ---------------------------------------------------------------------- scripts
REPO = Path(__file__).resolve().parents[1]
SCRIPTS = ["benchmarks/walk.py", "diagrams/compare_plants.py"]


@pytest.mark.parametrize("script", SCRIPTS)
@pytest.mark.parametrize("args", [["--bogus"], ["--walk-duration", "x", "--duration", "-1"]])
def test_scripts_reject_bad_flags_in_one_line(script, args):
    """A bad flag: exit status 2, one line on stderr naming the script, no traceback."""
    proc = subprocess.run(
        [sys.executable, str(REPO / script), *args], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{Path(script).name}: error: "), lines
    assert proc.stdout == ""


def test_foot_slip_metric(biped):
    """foot_slip: the largest horizontal drift of a loaded, supporting sole within a phase."""
    T = 10
    mg = biped.total_mass * G
    support = np.array([0, 0, 1, 1, 1, 0, 2, 2, 2, 0])  # double, right, double, left, double
    right, left = np.zeros((T, 3)), np.zeros((T, 3))
    right[2:5, 0] = [0.0, 0.001, 0.003]  # the right sole slides 3 mm in x while supporting
    right[5:, 0] = 0.003
    left[6:9, :2] = [[0.2, 0.0], [0.2, 0.0], [0.2, 0.002]]  # the left swings in, slips 2 mm
    left[9] = left[8]
    wr, wl = np.zeros((T, 6)), np.zeros((T, 6))
    wr[:, 2] = np.where(np.isin(support, (0, 1)), 0.5 * mg, 0.0)
    wl[:, 2] = np.where(np.isin(support, (0, 2)), 0.5 * mg, 0.0)
    wl[5, 2] = 0.0  # the left lands at sample 6: unloaded at 5, so no phase spans the swing
    m = foot_slip(
        {"support": support, "foot_right": right, "foot_left": left,
         "wrench_right": wr, "wrench_left": wl},
        biped.total_mass,
    )  # fmt: skip
    assert m["foot_slip_max"] == pytest.approx(0.003, abs=1e-15)
    # phases [start, stop): right [0, 6) 3 mm and [9, 10) 0; left [0, 2) 0 and [6, 10) 2 mm
    assert m["support_phases"] == 4
    assert m["foot_slip_mean"] == pytest.approx((0.003 + 0.0 + 0.0 + 0.002) / 4, abs=1e-15)
