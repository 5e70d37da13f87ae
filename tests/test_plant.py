"""ImpulsePlant (issue 3): closed-form contact behaviour of the box and the biped, ports, faults."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import AffineSystem, ConstantVectorSource, VectorLogSink

from biped_drake import contact, model_path
from biped_drake.model.robot import RobotModel
from biped_drake.model.terrain import Flat, Slope
from biped_drake.sim.impulse_plant import ImpulsePlant

h = 2.0**-10  # [s], exact in binary (DESIGN, drake#15021)
G = 9.81  # [m/s^2]
HALF_HEIGHT = 0.025  # [m] models/box.urdf: the COM is 0.025 m above the sole


@pytest.fixture(scope="module")
def box():
    return RobotModel.from_file(model_path("box.urdf"))


@pytest.fixture(scope="module")
def biped():
    return RobotModel.from_file(model_path("biped20.urdf"))


def simulate(plant, x0, v0, T, torque=None, pd=None):
    """Run plant (optionally with constant torque or a joint PD hold) for T s; return logs.

    Returns (t (K,), x (K, 12+N), v (K, 6+N), impulses (K, 3m), active (K, m)), sampled each
    step; entry k is the state after k updates (t = k h).
    """
    robot = plant.robot
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    N = robot.num_joints
    if pd is not None:
        kp, kd, theta_ref = pd
        D = np.zeros((N, 18 + 2 * N))
        D[:, 12 : 12 + N] = -kp * np.eye(N)
        D[:, 18 + N :] = -kd * np.eye(N)
        ctrl = builder.AddSystem(AffineSystem(D=D, y0=kp * np.asarray(theta_ref)))
        builder.Connect(plant.GetOutputPort("state"), ctrl.get_input_port())
        builder.Connect(ctrl.get_output_port(), plant.GetInputPort("joint_torque"))
    elif torque is not None:
        src = builder.AddSystem(ConstantVectorSource(np.asarray(torque, dtype=float)))
        builder.Connect(src.get_output_port(), plant.GetInputPort("joint_torque"))
    logs = {}
    for name in ("state", "contact_impulses", "contact_active"):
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
    return t, s[:, :nx], s[:, nx:], data["contact_impulses"], data["contact_active"]


def lowest_point(robot, x):
    """The height [m] of the robot's lowest contact point (sphere bottoms) at configuration x."""
    return (robot.contact_points_W(robot.kinematics(x))[:, 2] - robot.contact_radius).min()


SLOP = 1e-4  # [m] ImpulsePlant's default slop: loaded points rest this deep


def standing_x0(robot, clearance=-SLOP):
    """The neutral configuration lifted so the lowest contact point is at `clearance` [m].

    The default puts the points at the plant's resting depth (the slop), where a resting
    body is in equilibrium from the first step.
    """
    x = robot.neutral_configuration()
    return robot.neutral_configuration(p_B=(0.0, 0.0, clearance - lowest_point(robot, x)))


def test_log_is_one_sample_per_step(box):
    """Log sample k is the state after k updates (free fall: z_k = z_0 - g h^2 k (k-1) / 2)."""
    plant = ImpulsePlant(box, time_step=h)
    t, x, v, _, _ = simulate(plant, standing_x0(box, 1.0), np.zeros(6), 20 * h)
    k = np.arange(len(t))
    np.testing.assert_allclose(t, k * h, atol=1e-15)
    # explicit Euler (Eq 45 uses v(t)): rounding of O(1) numbers only
    np.testing.assert_allclose(x[:, 2], x[0, 2] - G * h * h * k * (k - 1) / 2, atol=1e-13)
    np.testing.assert_allclose(v[:, 2], -G * h * k, atol=1e-13)


def test_plastic_drop_box_comes_to_rest(box):
    """lambda = 0: the box stops on impact, penetration stays below 2 h V + slop and decays."""
    drop = 0.1  # [m]
    plant = ImpulsePlant(box, time_step=h, restitution=0.0)
    t, x, v, imp, act = simulate(plant, standing_x0(box, drop), np.zeros(6), 1.5)
    V = math.sqrt(2 * G * drop)
    depth = -(x[:, 2] - HALF_HEIGHT)
    # Eq 45 moves positions with the pre-impulse velocity: at most two steps of approach
    assert depth.max() <= 2 * h * V + plant.slop
    late = t >= 0.5
    assert depth[late].max() <= plant.slop + 1e-9  # corrected down to the slop ...
    assert depth[t >= 1.0].max() <= depth[late & (t < 1.0)].max() + 1e-12  # ... not growing
    assert np.abs(v[late]).max() < 1e-9  # at rest (plastic: no bounce)
    assert x[t >= 0.2, 2].max() <= HALF_HEIGHT  # the correction never lifts it off
    # resting: the 4 bottom corners active, their impulses carry the weight m g h
    np.testing.assert_array_equal(act[-1].reshape(-1), box.contact_p_L[:, 2] < 0)
    assert imp[-1].reshape(-1, 3)[:, 2].sum() == pytest.approx(box.total_mass * G * h, rel=1e-9)


def _first_apex(t, z):
    """Height of the first maximum of z after its first minimum before 0.3 s (the bounce)."""
    k0 = int(np.argmin(z[t < 0.3]))
    return float(z[k0:].max())


def test_elastic_bounce_returns_to_drop_height(box):
    """lambda = 1: the box bounces back to its drop height (the discrete bounce is symmetric)."""
    drop = 0.1
    plant = ImpulsePlant(box, time_step=h, restitution=1.0)
    t, x, _, _, _ = simulate(plant, standing_x0(box, drop), np.zeros(6), 0.45)
    apex = _first_apex(t, x[:, 2] - HALF_HEIGHT)
    # the impact reverses v exactly (gravity of the impact step included) and explicit
    # Euler is time-symmetric about the apex: exact up to solver accuracy (~1e-8 m/s)
    assert apex == pytest.approx(drop, abs=1e-8)


def test_half_restitution_gives_quarter_height_first_order_in_h(box):
    """lambda = 0.5: apex -> lambda^2 drop with an error first order in h: between 0.5 and
    1.5 h V at h = 2^-10 ... 2^-14 s, and log|error| against log h of slope 1 (+-0.2)."""
    drop, lam = 0.1, 0.5
    V = math.sqrt(2 * G * drop)
    steps = h * 2.0 ** -np.arange(5)
    errors = []
    for step in steps:
        plant = ImpulsePlant(box, time_step=step, restitution=lam)
        t, x, _, _, _ = simulate_with_step(plant, standing_x0(box, drop), 0.4, step)
        errors.append(_first_apex(t, x[:, 2] - HALF_HEIGHT) - lam * lam * drop)
    # The impact resolves within two steps of approach (Eq 45 moves positions with the
    # pre-impulse velocity), a loss of c h V of rebound height with c set by where in its
    # step the impact falls: measured c = 0.84, 0.68, 1.12, 1.23, 0.72, always short.
    c = -np.array(errors) / (steps * V)
    assert np.all((0.5 < c) & (c < 1.5)), c
    # First order: the fitted slope is 1 up to that scatter of c, which can tilt it by at
    # most log(1.23 / 0.68) / log(16) = 0.21 over the 16x range of h (measured 0.96).
    slope = np.polyfit(np.log(steps), np.log(-np.array(errors)), 1)[0]
    assert 0.8 < slope < 1.2, slope


def simulate_with_step(plant, x0, T, step):
    """Like `simulate` for a plant with its own time step (no torque input)."""
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    port = plant.GetOutputPort("state")
    log = builder.AddSystem(VectorLogSink(port.size(), step))
    builder.Connect(port, log.get_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    plant.set_state(plant.GetMyMutableContextFromRoot(context), x0, np.zeros(6))
    sim.AdvanceTo(T)
    s = log.FindLog(context).data().T
    return log.FindLog(context).sample_times(), s[:, :12], s[:, 12:], None, None


@pytest.mark.parametrize("ratio, bound", [(1.0, 1e-4), (1.3, 1e-9)])
def test_incline_sticks_when_mu_at_least_tan(box, ratio, bound):
    """Tilted gravity (incline theta): the resting box does not move when mu >= tan(theta).

    mu > tan: the all-sticking solution is exact (v = 0 to rounding). mu = tan exactly is
    degenerate (friction saturated, the cone's boundary): the interior-point solution there
    slips by its tolerance, ~5e-7 m/s, and the resulting micro-hops creep ~1e-5 m in 1 s,
    while mu only 1 % below tan slides 1.4e-2 m; the bound 1e-4 m separates the two.
    """
    theta = 0.3
    gravity = G * np.array([math.sin(theta), 0.0, -math.cos(theta)])
    plant = ImpulsePlant(box, time_step=h, friction=ratio * math.tan(theta), gravity=gravity)
    x0 = standing_x0(box)
    _, x, v, _, _ = simulate(plant, x0, np.zeros(6), 1.0)
    assert np.abs(x[:, :2] - x0[:2]).max() < bound
    assert np.abs(x[:, 2] - x0[2]).max() <= plant.slop  # micro-hops settle within the slop
    if ratio > 1.0:
        assert np.abs(v).max() < 1e-9


def test_incline_slides_with_coulomb_acceleration(box):
    """mu < tan(theta): the box slides with a = g (sin - mu cos), judged by a fit of x(t)."""
    theta, mu = 0.3, 0.2
    gravity = G * np.array([math.sin(theta), 0.0, -math.cos(theta)])
    plant = ImpulsePlant(box, time_step=h, friction=mu, gravity=gravity)
    t, x, _, _, _ = simulate(plant, standing_x0(box), np.zeros(6), 1.0)
    a_fit = 2.0 * np.polyfit(t, x[:, 0], 2)[0]
    a = G * (math.sin(theta) - mu * math.cos(theta))
    # the velocity-level cone makes the slide a train of tiny hops (lift ~(mu v)^2/2g);
    # their average reproduces Coulomb friction (measured 0.07 %); 0.5 % bounds it
    assert a_fit == pytest.approx(a, rel=5e-3)


@pytest.mark.parametrize("mu, v0", [(0.5, 1.0), (0.3, 0.5)])
def test_sliding_block_stops_after_coulomb_distance(box, mu, v0):
    """A box launched at v0 stops after v0^2/(2 mu g) (to +0.6 %), at time v0/(mu g), and stays
    stopped."""
    plant = ImpulsePlant(box, time_step=h, friction=mu)
    t, x, v, _, _ = simulate(plant, standing_x0(box), np.array([v0, 0, 0, 0, 0, 0]), 0.6)
    d = x[-1, 0] - x[0, 0]
    # the velocity-level cone slides in tiny hops whose average is Coulomb friction; the
    # hops' flights carry no friction, so the slide is always a little long: the distance
    # (the closed form) is met to +0.6 % (measured +0.46 %, +0.54 %)
    assert 0.0 < d / (v0**2 / (2 * mu * G)) - 1.0 < 6e-3, d
    stopped = np.abs(v[:, 0]) < 1e-9
    k_stop = int(np.argmax(stopped))
    assert np.all(stopped[k_stop:])
    # the stop time hangs on the last, slowest hops (and the slop's sinking allowance): a
    # sanity bound only (measured 2.5 %, 0.6 % late)
    assert t[k_stop] == pytest.approx(v0 / (mu * G), rel=0.05)
    lift = x[:, 2].max() - HALF_HEIGHT
    assert 0.0 < lift <= 1.05 * (mu * v0) ** 2 / (2 * G)  # the gliding bound of the issue
    # the slide's contact steps (landings of its hops) are certified by the active set's
    # slide guesses; Clarabel alone gives the same slide (each solves every step to 1e-8
    # relative KKT residuals; measured agreement 2.7e-8 m)
    stats = plant.solver_stats()
    assert stats["active_set"] > 0 and stats["clarabel"] == 0, stats
    slow = ImpulsePlant(box, time_step=h, friction=mu, stick_shortcut=False, active_set=False)
    _, x_ref, _, _, _ = simulate(slow, standing_x0(box), np.array([v0, 0, 0, 0, 0, 0]), 0.6)
    assert slow.solver_stats()["clarabel"] > 0
    assert np.abs(x - x_ref).max() < 1e-7


def _momentum(robot, x, v):
    """Total linear momentum P and angular momentum about the world origin L (W)."""
    H = robot.mass_matrix(x)
    P = H[:3] @ v
    return P, H[3:6] @ v + np.cross(x[:3], P)  # base rows: P and L about the base origin


def test_free_flight_conserves_momentum_first_order(box, biped):
    """Zero gravity, no contact: momentum drifts only at first order (halves with h).

    Eq 48 keeps H(x_k) (v_k+1 - v_k) = -h b_k, so P = H[:3] v changes by (H_k+1 - H_k) v per
    step, O(h^2): a first-order drift, zero for the box (its H is constant in its base
    rows, the COM being the base origin), where P is exact to rounding.
    """
    rng = np.random.default_rng(7)
    x0 = biped.neutral_configuration(
        p_B=(0.0, 0.0, 5.0), theta=rng.uniform(-0.5, 0.5, biped.num_joints)
    )
    v0 = rng.normal(size=biped.num_velocities) * 0.5
    box_v0 = np.array([0.3, -0.2, 0.1, 2.0, 1.0, 3.0])
    drift_P, drift_L, drift_box = [], [], []
    for step in (h, h / 2):
        for robot, x_init, v_init in ((biped, x0, v0), (box, standing_x0(box, 5.0), box_v0)):
            plant = ImpulsePlant(robot, time_step=step, gravity=(0.0, 0.0, 0.0))
            sim = Simulator(plant)
            plant.set_state(sim.get_mutable_context(), x_init, v_init)
            sim.AdvanceTo(0.5)
            x1, v1 = plant.get_state(sim.get_context())
            P0, L0 = _momentum(robot, x_init, v_init)
            P1, L1 = _momentum(robot, x1, v1)
            A = x1[3:12].reshape(3, 3)
            assert np.abs(A.T @ A - np.eye(3)).max() < 1e-14  # Eq 49 + re-orthonormalization
            if robot is box:
                np.testing.assert_allclose(P1, P0, atol=1e-13)  # rounding of O(1) sums
                drift_box.append(np.linalg.norm(L1 - L0))
            else:
                drift_P.append(np.linalg.norm(P1 - P0))
                drift_L.append(np.linalg.norm(L1 - L0))
    for drift in (drift_P, drift_L, drift_box):
        assert 1.8 < drift[0] / drift[1] < 2.2, drift  # explicit Euler: first order
    assert drift_P[0] < 1e-3 * np.linalg.norm(P0)  # and small at h = 2^-10 s


def _rotor_box(tmp_path, rotor_mass=0.1):
    """A box (models/box.urdf) carrying a light rotor on a vertical joint at its center."""
    text = f"""<?xml version="1.0"?>
<robot name="rotor_box">
  <link name="box">
    <inertial><mass value="1.0"/>
      <inertia ixx="0.00104166666666667" ixy="0" ixz="0" iyy="0.00354166666666667" iyz="0"
               izz="0.00416666666666667"/></inertial>
    <collision><geometry><box size="0.2 0.1 0.05"/></geometry></collision>
  </link>
  <link name="rotor">
    <inertial><mass value="{rotor_mass}"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="2e-4"/></inertial>
  </link>
  <joint name="spin" type="revolute">
    <parent link="box"/><child link="rotor"/><axis xyz="0 0 1"/>
    <limit lower="-1e6" upper="1e6" effort="100" velocity="1e6"/>
  </joint>
</robot>
"""
    path = tmp_path / "rotor_box.urdf"
    path.write_text(text)
    return RobotModel.from_file(path)


@pytest.mark.parametrize("factor, sticks", [(0.9, True), (1.1, False)])
def test_twisting_moment_on_four_corners(tmp_path, factor, sticks):
    """A rotor's reaction yaw moment tau on the resting box sticks iff tau < mu m g r."""
    robot = _rotor_box(tmp_path)
    mu = 0.5
    r = math.hypot(0.1, 0.05)  # corner distance from the center [m]
    tau = factor * mu * robot.total_mass * G * r
    plant = ImpulsePlant(robot, time_step=h, friction=mu)
    _, x, v, _, _ = simulate(plant, standing_x0(robot), np.zeros(7), 0.25, torque=[tau])
    yaw_rate = v[:, 5]
    assert v[-1, 6] > 0.0  # the rotor spins up: the moment is applied
    if sticks:
        assert np.abs(yaw_rate).max() < 1e-9
    else:
        # the friction moment mu m g r resists: net -(factor - 1) mu m g r on the box
        assert yaw_rate[-1] < -1e-3


def test_kkt_residuals_of_plant_steps(box):
    """A sliding, tumbling box: every plant step satisfies Eqs 66, 79-84 (recomputed here)."""
    mu, lam = 0.4, 0.3
    plant = ImpulsePlant(box, time_step=h, friction=mu, restitution=lam)
    sim = Simulator(plant)
    context = sim.get_mutable_context()
    x = standing_x0(box, 0.002)
    plant.set_state(context, x, np.array([0.8, 0.1, -0.3, 0.5, -1.5, 2.0]))
    checked = 0
    for k in range(400):
        x, v = plant.get_state(context)
        sim.AdvanceTo((k + 1) * h)
        x1, v1 = plant.get_state(context)
        impulses = plant.GetOutputPort("contact_impulses").Eval(context).reshape(-1, 3)
        active = plant.GetOutputPort("contact_active").Eval(context) > 0.5
        kin = box.kinematics(x)
        phi, n_W, p_WC = contact.contact_geometry(Flat(), box.contact_points_W(kin), 0.0)
        np.testing.assert_array_equal(active, phi <= 0.0)
        if not active.any():
            continue
        H = box.mass_matrix(x, kin)
        dfb = -h * box.bias(x, v, kin)
        J = box.point_jacobians(kin, box.contact_links[active], p_WC[active])
        bias = contact.penetration_bias(phi[active], h, plant.stabilization, plant.slop)
        res = contact.kkt_residuals(J, n_W[active], v, v1, impulses[active], mu, lam, bias, H, dfb)
        V, P = max(1.0, np.abs(v).max()), max(1e-3, np.abs(impulses).max())
        # interior-point accuracy: 1e-8 on the scaled problem; 1e-6 relative leaves margin
        assert res["eq66"] < 1e-12, res
        for key in ("eq79", "eq82"):
            assert res[key] <= 1e-6 * P, (k, key, res)
        for key in ("eq80", "eq81", "eq84"):
            assert res[key] <= 1e-6 * P * V, (k, key, res)
        assert res["eq83"] <= 1e-6 * V, (k, res)
        checked += 1
    print("kkt checked", checked)
    assert checked > 100


def test_foot_wrench_of_resting_box(box):
    """At rest the foot wrench is the weight: f = (0, 0, m g), zero moment about the sole center."""
    plant = ImpulsePlant(box, time_step=h)
    sim = Simulator(plant)
    context = sim.get_mutable_context()
    plant.set_state(context, standing_x0(box), np.zeros(6))
    sim.AdvanceTo(0.1)
    w = plant.GetOutputPort("foot_wrenches").Eval(context)
    np.testing.assert_allclose(w[:3], [0.0, 0.0, box.total_mass * G], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(w[3:], 0.0, atol=1e-9)
    imp = plant.GetOutputPort("contact_impulses").Eval(context).reshape(-1, 3)
    np.testing.assert_allclose(imp.sum(0) / h, w[:3], rtol=1e-12)
    # every resting step (updates at t = k h < 0.1 s) is solved by the exact shortcut
    assert plant.solver_stats() == {
        "stick": math.ceil(0.1 / h),
        "active_set": 0,
        "interior_point": 0,
        "clarabel": 0,
    }


def test_biped_plastic_drop_with_pd_hold_settles(biped):
    """The biped dropped 2 cm under a joint PD hold lands, settles, and carries m g on its feet.

    Gains: explicit Euler needs Kd h / I < 2 for the lightest joint inertia (shoulder yaw,
    I = 1.3e-3 kg m^2): Kd = 1 N m s/rad, Kp = 150 N m/rad (damping ratio > 1 there).
    """
    N = biped.num_joints
    plant = ImpulsePlant(biped, time_step=h)
    x0 = standing_x0(biped, 0.02)
    t, x, v, imp, act = simulate(plant, x0, np.zeros(6 + N), 1.0, pd=(150.0, 1.0, np.zeros(N)))
    depth = -np.array([lowest_point(biped, xi) for xi in x[::8]])
    V = math.sqrt(2 * G * 0.02)
    assert depth.max() <= 2 * h * V + plant.slop
    late = t[::8] >= 0.6
    assert depth[late].max() <= plant.slop + 1e-9  # corrected down to the slop (+ rounding)
    assert depth[t[::8] >= 0.8].max() <= depth[late & (t[::8] < 0.8)].max() + 1e-12
    assert np.abs(v[-20:]).max() < 1e-3  # at rest (damped PD, plastic contact)
    fz = imp[-200:].reshape(200, -1, 3)[:, :, 2].sum(1).mean() / h
    assert fz == pytest.approx(biped.total_mass * G, rel=1e-3)
    feet = act[-1].reshape(-1)
    np.testing.assert_array_equal(feet, biped.contact_p_L[:, 2] < -1e-9)  # 8 sole corners


def test_biped_foot_wrenches_sum_to_impulses(biped):
    """A foot's wrench is its points' impulses / h and their moments about the sole center."""
    N = biped.num_joints
    plant = ImpulsePlant(biped, time_step=h)
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    src = builder.AddSystem(ConstantVectorSource(np.zeros(N)))
    builder.Connect(src.get_output_port(), plant.GetInputPort("joint_torque"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    context = sim.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.set_state(pc, standing_x0(biped), np.zeros(6 + N))
    sim.AdvanceTo(0.05)
    x, _ = plant.get_state(pc)
    sim.AdvanceTo(0.05 + h)
    kin = biped.kinematics(x)
    imp = plant.GetOutputPort("contact_impulses").Eval(pc).reshape(-1, 3)
    W = plant.GetOutputPort("foot_wrenches").Eval(pc).reshape(-1, 6)
    p = biped.contact_points_W(kin)
    for k, foot in enumerate(biped.feet):
        on = biped.contact_links == foot.link
        _, center = biped.foot_pose(kin, foot)
        np.testing.assert_allclose(W[k, :3], imp[on].sum(0) / h, rtol=1e-12, atol=1e-12)
        moment = np.cross(p[on] - center, imp[on]).sum(0) / h
        np.testing.assert_allclose(W[k, 3:], moment, rtol=1e-12, atol=1e-12)
    assert W[:, 2].sum() > 0.5 * biped.total_mass * G  # both feet loaded


def test_slope_terrain_box_slides_down(box):
    """On a Slope terrain with mu < tan, the box accelerates down the local incline."""
    theta, mu = 0.3, 0.1
    slope = Slope(theta)
    plant = ImpulsePlant(box, time_step=h, terrain=slope, friction=mu)
    # the box rests flush on the incline: rotate it by -theta about y (x uphill)
    c, s = math.cos(theta), math.sin(theta)
    A = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
    n = slope.normal(np.zeros(2))
    p_B = HALF_HEIGHT * n
    x0 = np.concatenate([p_B, A.ravel()])
    np.testing.assert_allclose(A @ [0, 0, 1.0], n, atol=1e-15)
    t, x, _, _, _ = simulate(plant, x0, np.zeros(6), 0.5)
    down = -np.array([c, 0.0, s])
    a_fit = 2.0 * np.polyfit(t, (x[:, :3] - p_B) @ down, 2)[0]
    assert a_fit == pytest.approx(G * (s - mu * c), rel=5e-3)


def test_no_direct_feedthrough(biped):
    """No output depends on the input directly (outputs copy state)."""
    plant = ImpulsePlant(biped, time_step=h)
    assert not plant.HasAnyDirectFeedthrough()
    for i in range(plant.num_input_ports()):
        for o in range(plant.num_output_ports()):
            assert not plant.HasDirectFeedthrough(i, o)
    names = [plant.get_output_port(o).get_name() for o in range(plant.num_output_ports())]
    assert names == ["state", "foot_wrenches", "contact_impulses", "contact_active"]
    inputs = [plant.get_input_port(i).get_name() for i in range(plant.num_input_ports())]
    assert inputs[0] == "joint_torque"  # then the optional inputs (DESIGN: external_force)
    assert plant.GetInputPort("joint_torque").size() == biped.num_joints
    sizes = [plant.get_output_port(o).size() for o in range(4)]
    m = plant.num_contact_points
    assert sizes == [18 + 2 * biped.num_joints, 6 * len(biped.feet), 3 * m, m]


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(restitution=1.01), ValueError, "restitution"),
        (dict(restitution=-0.5), ValueError, "restitution"),
        (dict(friction=-0.1), ValueError, "friction"),
        (dict(time_step=0.0), ValueError, "time_step"),
        (dict(time_step=-1e-3), ValueError, "time_step"),
        (dict(time_step=float("nan")), ValueError, "time_step"),
        (dict(time_step="1e-3"), TypeError, "time_step"),
        (dict(gravity=(0.0, 0.0)), ValueError, "gravity"),
        (dict(terrain="flat"), TypeError, "terrain"),
        (dict(stabilization=0.5), ValueError, "stabilization"),
    ],
)
def test_bad_arguments(box, kwargs, exc, match):
    """Bad plant arguments raise a clear exception naming the argument."""
    with pytest.raises(exc, match=match):
        ImpulsePlant(box, **kwargs)


def test_nan_torque_input_raises(biped):
    """A non-finite joint torque stops the simulation with an error naming the input and joint."""
    N = biped.num_joints
    torque = np.zeros(N)
    torque[3] = np.nan
    plant = ImpulsePlant(biped, time_step=h)
    with pytest.raises(ValueError, match=r"non-finite joint_torque at t = .*r_knee"):
        simulate(plant, standing_x0(biped), np.zeros(6 + N), 10 * h, torque=torque)


def test_nan_state_raises(box):
    """set_state rejects non-finite or non-rotation states; a NaN state in a context is caught."""
    plant = ImpulsePlant(box, time_step=h)
    context = plant.CreateDefaultContext()
    x = standing_x0(box)
    with pytest.raises(ValueError, match="v must be finite"):
        plant.set_state(context, x, np.full(6, np.inf))
    bad = x.copy()
    bad[3] = 2.0
    with pytest.raises(ValueError, match="rotation"):
        plant.set_state(context, bad, np.zeros(6))
    state = context.get_mutable_discrete_state(0)
    state.SetAtIndex(13, np.nan)  # v_B y
    sim = Simulator(plant, context)
    with pytest.raises(ValueError, match=r"non-finite state at t = 0 s \(entries \[13\]"):
        sim.AdvanceTo(h)


def test_contact_solver_failure_raises_with_time(box):
    """A contact solve that fails raises RuntimeError with the time and Clarabel's status."""
    plant = ImpulsePlant(box, time_step=h, friction=0.3, active_set=False, max_iterations=1)
    sim = Simulator(plant)
    plant.set_state(sim.get_mutable_context(), standing_x0(box), np.array([1.0, 0, 0, 0, 0, 0]))
    with pytest.raises(RuntimeError, match=r"contact solve failed at t = 0 s.*MaxIterations"):
        sim.AdvanceTo(h)


def test_unconnected_torque_is_zero(biped):
    """An unconnected joint_torque input means zero torque (like MultibodyPlant's actuation)."""
    N = biped.num_joints
    x0 = standing_x0(biped, 1.0)
    rng = np.random.default_rng(8)
    v0 = rng.normal(size=6 + N) * 0.1
    free = ImpulsePlant(biped, time_step=h)
    sim = Simulator(free)
    free.set_state(sim.get_mutable_context(), x0, v0)
    sim.AdvanceTo(5 * h)
    _, _, v_free, _, _ = simulate(ImpulsePlant(biped, time_step=h), x0, v0, 5 * h, np.zeros(N))
    np.testing.assert_array_equal(free.get_state(sim.get_context())[1], v_free[-1])


def _ball(tmp_path, radius=0.05):
    """A free 1 kg ball with a collision sphere (contact at its lowest point)."""
    I = 0.4 * radius**2
    path = tmp_path / "ball.urdf"
    path.write_text(
        f"""<?xml version="1.0"?>
<robot name="ball"><link name="ball">
  <inertial><mass value="1.0"/><inertia ixx="{I}" ixy="0" ixz="0" iyy="{I}" iyz="0" izz="{I}"/>
  </inertial>
  <collision><geometry><sphere radius="{radius}"/></geometry></collision>
</link></robot>
"""
    )
    return RobotModel.from_file(path)


def test_flat_fast_path_matches_generic_terrain(box, tmp_path):
    """Flat ground's fast path and the generic Terrain path (Slope of angle 0) agree exactly."""
    ball = _ball(tmp_path)
    for robot, v0 in ((box, [0.4, 0.1, -0.5, 1.0, -2.0, 0.5]), (ball, [0.5, 0, -0.3, 0, 0, 0])):
        x0 = standing_x0(robot, 0.01)
        runs = [
            simulate(ImpulsePlant(robot, time_step=h, terrain=t), x0, np.array(v0), 0.3)
            for t in (Flat(), Slope(0.0))
        ]
        np.testing.assert_allclose(runs[0][1], runs[1][1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(runs[0][3], runs[1][3], rtol=0, atol=1e-12)
    # the ball's sphere bottom touches: it rests with its center one radius up
    _, x, _, _, act = simulate(
        ImpulsePlant(ball, time_step=h), standing_x0(ball, 0.01), np.zeros(6), 0.5
    )
    assert x[-1, 2] == pytest.approx(0.05, abs=ImpulsePlant(ball).slop + 1e-12)
    assert act[-1, 0] == 1.0


def test_box_slides_into_a_riser_and_stops(box):
    """Steps terrain: a box sliding into a riser (horizontal normal) is stopped by it."""
    from biped_drake.model.terrain import Steps

    steps = Steps(rise=0.1, run=1.0, start=0.3)  # a wall 0.1 m high at x = 0.3
    plant = ImpulsePlant(box, time_step=h, terrain=steps, friction=0.2)
    v0 = 0.5  # [m/s]
    t, x, v, _, _ = simulate(plant, standing_x0(box), np.array([v0, 0, 0, 0, 0, 0]), 0.5)
    front = x[:, 0] + 0.1  # the box's front face (half length 0.1 m), A_B stays ~I
    # plastic impact on the riser: penetration below 2 h v0 + slop, then pushed back out
    assert front.max() <= 0.3 + 2 * h * v0 + plant.slop
    assert v[-1, 0] <= 1e-9  # stopped (or bounced back slowly by the correction)
    assert front[-1] <= 0.3 + plant.slop
    assert x[-1, 2] == pytest.approx(HALF_HEIGHT, abs=2e-3)  # still on the lower tread


# A double-support step of the default walk (biped_drake.config.WalkConfig, friction 0.8) at
# t = 60 h, recorded as the plant's pre-update state [x; v] and the joint torque it received.
_WALK_STATE = np.array(
    [
        -6.7833631610409242e-02,
        3.7644265652275833e-05,
        3.9051940480198649e-01,
        9.9999999016781349e-01,
        9.4729232886766397e-06,
        1.3990938727908913e-04,
        -9.4670313048935742e-06,
        9.9999999906841597e-01,
        -4.2113457534525669e-05,
        -1.3990978608630444e-04,
        4.2112132593909071e-05,
        9.9999998932590994e-01,
        9.4533210016372000e-06,
        -1.5262131056051478e-04,
        -7.5876440902726983e-01,
        9.7209791154872105e-01,
        -2.1347341190579786e-01,
        1.1050784340083118e-04,
        1.0051640040433060e-05,
        -1.5245146798021841e-04,
        -6.4036575494980152e-01,
        1.0886098295700433e00,
        -4.4838475939777889e-01,
        1.1034057202360233e-04,
        -2.7482117037876466e-06,
        2.6804460543411692e-08,
        6.9605971456111716e-07,
        1.0537404647421067e-06,
        -1.0055344307749400e-06,
        2.8720155994100460e-08,
        6.9561292687153279e-07,
        -1.2029238188037459e-06,
        -4.0180764188702941e-03,
        1.9011480523711012e-03,
        -1.2198189164419396e-02,
        1.5168858977614246e-03,
        2.4177832581266587e-03,
        9.1440031779102364e-04,
        -9.1563081487170024e-04,
        -7.1018528880546876e-03,
        -8.0130455000935574e-02,
        1.1515265779433181e-01,
        -3.7440023902613806e-02,
        5.5850935956956727e-03,
        -9.1562585679642438e-04,
        -7.1016581722906230e-03,
        -7.3973661290136244e-02,
        1.1261477515962282e-01,
        -4.0969445751162681e-02,
        5.5845910398952814e-03,
        -1.0520945420540787e-04,
        1.8869842608493529e-06,
        8.0913423397497783e-05,
        1.3108779022779574e-04,
        9.7484154883956467e-05,
        1.8282455647278912e-06,
        8.0926861300113090e-05,
        -1.3143295343970730e-04,
    ]
)
_WALK_TORQUE = np.array(
    [
        -2.5079759131975094e-02,
        1.1616571799763845e-01,
        3.6219000103763443e00,
        -9.7013028754549033e00,
        -4.6670700921640744e00,
        3.1097545990021674e-01,
        1.1451939781585889e-02,
        1.1619542733784945e-01,
        -3.2985837288975954e00,
        -1.4845664815998523e01,
        -4.6674251872479759e00,
        3.1097262655471997e-01,
        2.4498083738110261e-02,
        2.8392359949458150e-02,
        7.9542599469459199e-05,
        5.4420521814860928e-03,
        3.2419522637656621e-02,
        2.8391977313655153e-02,
        7.9560221791613115e-05,
        7.3890433244693712e-03,
    ]
)


def test_walk_step_certified_by_the_active_set(biped):
    """A walking step the stick/separate shortcut misses: the active set certifies Clarabel's v_+.

    Both feet on 4 sole corners, loads uneven; the shortcut's regularized impulses leave a
    cone, the twist form's least-squares sticking impulses (the active set's first guess) do
    not. The step agrees with a Clarabel-only plant and satisfies Eqs 66, 79-84.
    """
    nx = biped.num_positions
    x, v = _WALK_STATE[:nx], _WALK_STATE[nx:]
    results = {}
    for key, kwargs in (
        ("active_set", {}),
        ("clarabel", dict(stick_shortcut=False, active_set=False)),
    ):
        plant = ImpulsePlant(biped, time_step=h, friction=0.8, **kwargs)
        context = plant.CreateDefaultContext()
        plant.set_state(context, x, v)
        plant.GetInputPort("joint_torque").FixValue(context, _WALK_TORQUE)
        sim = Simulator(plant, context)
        sim.AdvanceTo(h)
        stats = plant.solver_stats()
        assert stats[key] == 1 and sum(stats.values()) == 1, stats
        imp = plant.GetOutputPort("contact_impulses").Eval(context).reshape(-1, 3)
        results[key] = (plant.get_state(context)[1], imp)
    v1, imp = results["active_set"]
    V = max(1.0, np.abs(v).max())
    # two solutions of one convex problem, each to the relative tolerance 1e-8 of the step's
    # velocity scale: v_+ agrees to that (measured 4e-10)
    np.testing.assert_allclose(v1, results["clarabel"][0], rtol=0, atol=1e-8 * V)
    kin = biped.kinematics(x)
    p = biped.contact_points_W(kin)
    active = p[:, 2] <= 0.0
    assert active.sum() == 8
    H = biped.mass_matrix(x, kin)
    dfb = -h * biped.bias(x, v, kin)
    dfb[6:] += h * (_WALK_TORQUE - biped.damping * v[6:])
    J = biped.point_jacobians(kin, biped.contact_links[active], p[active])
    bias = contact.penetration_bias(p[active, 2], h)
    res = contact.kkt_residuals(J, np.tile([0, 0, 1.0], (8, 1)), v, v1, imp[active], 0.8, 0.0,
                                bias, H, dfb)  # fmt: skip
    P = np.abs(imp).max()
    assert res["eq66"] < 1e-12 * max(P, 1.0), res
    for key in ("eq79", "eq82"):
        assert res[key] <= 1e-8 * P, res  # the cone to 1e-9 relative: exact
    for key in ("eq80", "eq81", "eq84"):
        assert res[key] <= 1e-8 * P * V, res  # the active set's tolerance (measured 5e-12)
    assert res["eq83"] <= 1e-8 * V, res


def test_compiled_flat_step_equals_the_solver_path(biped):
    """The compiled flat-ground step (`impulse_kernels.flat_step`: the uncontrollable impulse
    with an external wrench, the shortcut, the active set, the Euler update in one call)
    gives bitwise the states and impulses of the generic path (Slope(0): the same problem
    through `contact.ImpulseSolver`), over steps that each of its exits takes."""
    nx = biped.num_positions
    x, v = _WALK_STATE[:nx], _WALK_STATE[nx:]
    runs = {}
    for terrain in (Flat(), Slope(0.0)):
        plant = ImpulsePlant(biped, time_step=h, friction=0.8, terrain=terrain)
        context = plant.CreateDefaultContext()
        plant.set_state(context, x, v)
        plant.GetInputPort("joint_torque").FixValue(context, _WALK_TORQUE)
        plant.GetInputPort("external_force").FixValue(context, [0, 0, 1.0, 20.0, -15.0, 0])
        sim = Simulator(plant, context)
        states, impulses = [], []
        for k in range(1, 301):
            sim.AdvanceTo(k * h)
            states.append(context.get_discrete_state(0).CopyToVector())
            impulses.append(plant.GetOutputPort("contact_impulses").Eval(context).copy())
        runs[type(terrain).__name__] = (np.array(states), np.array(impulses), plant.solver_stats())
    (s_flat, i_flat, stats), (s_gen, i_gen, _) = runs["Flat"], runs["Slope"]
    np.testing.assert_array_equal(s_flat, s_gen)
    np.testing.assert_array_equal(i_flat, i_gen)
    # the exits of the compiled step: the shortcut, the active set, the solver past it
    assert stats["stick"] > 0 and stats["active_set"] > 0, stats
    assert stats["interior_point"] + stats["clarabel"] > 0, stats
