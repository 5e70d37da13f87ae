"""RobotModel and Newton-Euler dynamics against MultibodyPlant and closed forms."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from biped_drake import model_path, rotation
from biped_drake.model import dynamics
from biped_drake.model.robot import RobotModel

# Relative tolerance of every comparison with MultibodyPlant (issue 2): both sides are exact
# recursions in double precision; observed errors are ~1e-15 relative.
RTOL = 1e-10
NUM_STATES = 20
MODELS = ["biped20.urdf", "biped14.urdf", "box.urdf"]


@pytest.fixture(scope="module", params=MODELS)
def robot(request):
    return RobotModel.from_file(model_path(request.param))


def random_state(robot, rng):
    """A random paper state: base anywhere, any attitude, joints within +-1.5 rad."""
    quat = rng.normal(size=4)
    A = RotationMatrix(Quaternion(quat / np.linalg.norm(quat))).matrix()
    x = np.concatenate([rng.normal(size=3), A.ravel(), rng.uniform(-1.5, 1.5, robot.num_joints)])
    v = rng.normal(size=robot.num_velocities)
    vdot = rng.normal(size=robot.num_velocities)
    return x, v, vdot


def set_drake(robot, x, v):
    q, vd = robot.to_drake(x, v)
    robot.plant.SetPositions(robot.plant_context, q)
    robot.plant.SetVelocities(robot.plant_context, vd)


def to_paper_matrix(robot, M_drake):
    """H_paper with H_drake = H_paper[perm][:, perm] (rows only if M is a vector)."""
    perm = robot.velocity_permutation()
    out = np.empty_like(M_drake)
    if M_drake.ndim == 1:
        out[perm] = M_drake
    elif M_drake.shape[0] == M_drake.shape[1]:
        out[np.ix_(perm, perm)] = M_drake
    else:
        out[:, perm] = M_drake
    return out


def rel_err(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


def states(robot, seed=0):
    rng = np.random.default_rng(seed)
    return [random_state(robot, rng) for _ in range(NUM_STATES)]


def test_mass_matrix_matches_multibodyplant(robot):
    """H by unit accelerations equals CalcMassMatrix and CalcMassMatrixViaInverseDynamics."""
    for x, v, _ in states(robot, 1):
        set_drake(robot, x, v)
        H = robot.mass_matrix(x)
        H1 = to_paper_matrix(robot, robot.plant.CalcMassMatrix(robot.plant_context))
        H2 = to_paper_matrix(
            robot, robot.plant.CalcMassMatrixViaInverseDynamics(robot.plant_context)
        )
        assert rel_err(H, H1) < RTOL
        assert rel_err(H, H2) < RTOL


def test_mass_matrix_symmetric_positive_definite(robot):
    """H is symmetric to rounding and positive definite."""
    for x, _, _ in states(robot, 2):
        H = robot.mass_matrix(x)
        assert np.abs(H - H.T).max() < 1e-12 * np.abs(H).max()
        assert np.linalg.eigvalsh(0.5 * (H + H.T)).min() > 0.0


def test_bias_matches_multibodyplant(robot):
    """b = C v + g equals CalcBiasTerm - CalcGravityGeneralizedForces."""
    plant, ctx = robot.plant, robot.plant_context
    for x, v, _ in states(robot, 3):
        set_drake(robot, x, v)
        b_ref = to_paper_matrix(
            robot, plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)
        )
        assert rel_err(robot.bias(x, v), b_ref) < RTOL


def test_gravity_matches_multibodyplant(robot):
    """g(x) equals -CalcGravityGeneralizedForces (Drake's sign is the applied force)."""
    for x, v, _ in states(robot, 4):
        set_drake(robot, x, v)
        g_ref = to_paper_matrix(
            robot, -robot.plant.CalcGravityGeneralizedForces(robot.plant_context)
        )
        assert rel_err(robot.gravity(x), g_ref) < RTOL


def test_inverse_dynamics_matches_multibodyplant(robot):
    """u = H vdot + b + D omega equals CalcInverseDynamics with force elements (damping)."""
    plant, ctx = robot.plant, robot.plant_context
    for x, v, vdot in states(robot, 5):
        set_drake(robot, x, v)
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(ctx, forces)
        _, vdot_drake = robot.to_drake(x, vdot)
        u_ref = to_paper_matrix(robot, plant.CalcInverseDynamics(ctx, vdot_drake, forces))
        u = robot.inverse_dynamics(x, v, vdot)
        assert rel_err(u, u_ref) < RTOL
        # Consistency with the pieces: u = H vdot + b + D omega.
        H, b = robot.mass_matrix(x), robot.bias(x, v)
        expect = H @ vdot + b
        expect[6:] += robot.damping * v[6:]
        assert rel_err(u, expect) < RTOL


def test_point_jacobians_match_multibodyplant(robot):
    """Contact-point Jacobians K^T equal CalcJacobianTranslationalVelocity (w.r.t. v)."""
    plant, ctx = robot.plant, robot.plant_context
    world = plant.world_frame()
    for x, v, _ in states(robot, 6):
        set_drake(robot, x, v)
        kin = robot.kinematics(x)
        p_W = robot.contact_points_W(kin)
        J = robot.point_jacobians(kin, robot.contact_links, p_W)
        for k, link in enumerate(robot.contact_links):
            frame = plant.GetBodyByName(robot.link_names[link]).body_frame()
            J_ref = plant.CalcJacobianTranslationalVelocity(
                ctx, JacobianWrtVariable.kV, frame, robot.contact_p_L[k], world, world
            )
            assert rel_err(J[k], to_paper_matrix(robot, J_ref)) < RTOL
            # Positions too: the point from Drake's kinematics.
            p_ref = plant.CalcPointsPositions(ctx, frame, robot.contact_p_L[k], world)[:, 0]
            assert np.abs(p_W[k] - p_ref).max() < 1e-12 * max(1.0, np.abs(p_ref).max())


def test_point_jacobian_finite_difference(robot):
    """J v equals the finite-difference velocity of a body point (central, step 1e-6)."""
    rng = np.random.default_rng(7)
    x, v, _ = random_state(robot, rng)
    link = robot.tree.num_links - 1
    p_L = rng.normal(size=3) * 0.1
    kin = robot.kinematics(x)
    p_W = kin.p_WL[link] + kin.R_WL[link] @ p_L
    J = robot.point_jacobians(kin, [link], p_W[None])[0]

    def point_at(eps):
        x2 = x.copy()
        x2[0:3] += eps * v[0:3]
        A = x[3:12].reshape(3, 3)
        x2[3:12] = (rotation.rodrigues(eps * v[3:6]) @ A).ravel()  # Eq 5
        x2[12:] += eps * v[6:]
        k2 = robot.kinematics(x2)
        return k2.p_WL[link] + k2.R_WL[link] @ p_L

    h = 1e-6
    fd = (point_at(h) - point_at(-h)) / (2 * h)
    # Central differences: truncation O(h^2) ~ 1e-12, rounding ~1e-16/h ~ 1e-10.
    assert np.abs(J @ v - fd).max() < 1e-8


def test_com_and_com_jacobian_match_multibodyplant(robot):
    """COM position and its Jacobian equal MultibodyPlant's."""
    plant, ctx = robot.plant, robot.plant_context
    world = plant.world_frame()
    for x, v, _ in states(robot, 8):
        set_drake(robot, x, v)
        com_ref = plant.CalcCenterOfMassPositionInWorld(ctx)
        assert rel_err(robot.com(x), com_ref) < RTOL
        J_ref = plant.CalcJacobianCenterOfMassTranslationalVelocity(
            ctx, JacobianWrtVariable.kV, world, world
        )
        assert rel_err(robot.com_jacobian(x), to_paper_matrix(robot, J_ref)) < RTOL


def test_drake_conversion_round_trip(robot):
    """from_drake(to_drake(x, v)) == (x, v), and Drake's quaternion is unit and w >= 0."""
    for x, v, _ in states(robot, 9):
        q, vd = robot.to_drake(x, v)
        x2, v2 = robot.from_drake(q, vd)
        assert np.abs(x2 - x).max() < 1e-14 * 10
        assert np.array_equal(v2, v)
        quat = q[robot._q_quat]
        assert abs(np.linalg.norm(quat) - 1.0) < 1e-15 * 10 and quat[0] >= 0.0


def test_biped20_table2():
    """biped20 has 20 revolute joints, 28.744 kg, 0.99 m, and Table 2's part masses."""
    r = RobotModel.from_file(model_path("biped20.urdf"))
    assert r.num_joints == 20
    assert r.total_mass == pytest.approx(28.744, abs=1e-12)
    m = dict(zip(r.link_names, r.tree.mass, strict=True))
    for s in "rl":
        assert m[f"{s}_hip_yaw_link"] + m[f"{s}_hip_roll_link"] + m[f"{s}_thigh"] == pytest.approx(
            2.0
        )
        assert m[f"{s}_shin"] == pytest.approx(2.0)
        assert m[f"{s}_ankle_link"] + m[f"{s}_foot"] == pytest.approx(1.5)
        arm = ["shoulder_pitch_link", "shoulder_roll_link", "upper_arm", "forearm"]
        assert sum(m[f"{s}_{a}"] for a in arm) == pytest.approx(3.5)
    assert m["body"] == pytest.approx(8.0)
    assert m["head"] == pytest.approx(2.744)
    kin = r.kinematics(r.neutral_configuration())
    pts = r.contact_points_W(kin)
    # Lengths: thigh and shin 0.2 m (knee/ankle joint spacing), total height 0.99 m.
    p = dict(zip(r.link_names, kin.p_WL, strict=True))
    assert np.linalg.norm(p["r_shin"] - p["r_thigh"]) == pytest.approx(0.2)
    assert np.linalg.norm(p["r_ankle_link"] - p["r_shin"]) == pytest.approx(0.2)
    head_top = p["head"][2] + 0.14
    assert head_top - pts[:, 2].min() == pytest.approx(0.99)
    # Arm 0.3 m: shoulder to the forearm's end.
    assert np.linalg.norm(p["r_forearm"] - p["r_upper_arm"]) + 0.15 == pytest.approx(0.3)
    # Feet: 0.2 x 0.1 m soles, sole center under the ankle.
    assert [f.name for f in r.feet] == ["r_foot", "l_foot"]
    for f in r.feet:
        assert (2 * f.half_length, 2 * f.half_width) == pytest.approx((0.2, 0.1))
        R_WS, p_WS = r.foot_pose(kin, f)
        assert np.allclose(R_WS, np.eye(3))
        assert p_WS[2] == pytest.approx(pts[:, 2].min())
    expected = [
        f"{s}_{j}"
        for s in "rl"
        for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    ] + [
        f"{s}_{j}"
        for s in "rl"
        for j in ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
    ]
    assert r.joint_names == expected
    assert np.all(r.damping > 0)
    assert np.all(r.joint_lower < r.joint_upper)
    assert np.all(np.isfinite(r.joint_effort)) and np.all(r.joint_effort > 0)


def test_biped14_table1_indexing():
    """biped14 links follow Fig. 4 / Table 1: inner and outer links of links 1, 2, 7, 8, 14."""
    r = RobotModel.from_file(model_path("biped14.urdf"))
    assert r.num_joints == 14
    parent = r.tree.parent  # 0-based; the paper's link i is our i - 1 (head is welded, last)
    inner = {i + 1: parent[i] + 1 for i in range(1, 15)}
    outer = {i + 1: sorted(j + 1 for j in range(1, 15) if parent[j] == i) for i in range(15)}
    assert (inner[2], inner[7], inner[8], inner[14]) == (1, 6, 1, 1)
    assert outer[1] == [2, 8, 14, 15]
    assert outer[2] == [3] and outer[7] == [] and outer[8] == [9] and outer[14] == []


def test_free_box_closed_form():
    """A free box's H is blockdiag(m I, I_W) at its COM and b is the gyroscopic term."""
    r = RobotModel.from_file(model_path("box.urdf"))
    rng = np.random.default_rng(11)
    x, v, _ = random_state(r, rng)
    A = x[3:12].reshape(3, 3)
    I_B = np.diag(
        [1 / 12 * (0.1**2 + 0.05**2), 1 / 12 * (0.2**2 + 0.05**2), 1 / 12 * (0.2**2 + 0.1**2)]
    )
    I_W = A @ I_B @ A.T
    H = r.mass_matrix(x)
    assert np.allclose(H[:3, :3], np.eye(3), rtol=0, atol=1e-15)
    assert np.allclose(H[3:, 3:], I_W, rtol=0, atol=1e-15)
    assert np.allclose(H[:3, 3:], 0, atol=1e-15)
    w = v[3:6]
    b = r.bias(x, v, gravity=(0, 0, 0))
    assert np.allclose(b[:3], 0, atol=1e-15)
    assert np.allclose(b[3:], np.cross(w, I_W @ w), rtol=1e-13, atol=1e-15)
    assert r.gravity(x) == pytest.approx([0, 0, 9.81, 0, 0, 0], abs=1e-14)


# ---------------------------------------------------------------------- bad input
BOX_LINK = """<link name="{name}"><inertial><mass value="{mass}"/>
<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"""


def write_urdf(tmp_path, body, name="bad.urdf"):
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?><robot name="bad">{body}</robot>')
    return path


def test_missing_file():
    """A missing model file raises FileNotFoundError naming the file."""
    with pytest.raises(FileNotFoundError, match="no_such_robot.urdf"):
        RobotModel.from_file("no_such_robot.urdf")


def test_malformed_file(tmp_path):
    """A malformed model file raises ValueError naming the file."""
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ValueError, match="broken.urdf"):
        RobotModel.from_file(path)


def test_unsupported_joint_type(tmp_path):
    """A prismatic joint raises ValueError naming the joint and its type."""
    body = (
        BOX_LINK.format(name="a", mass=1, ixx=0.01)
        + BOX_LINK.format(name="b", mass=1, ixx=0.01)
        + '<joint name="slide" type="prismatic"><parent link="a"/><child link="b"/>'
        '<axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    )
    with pytest.raises(ValueError, match="prismatic.*slide|slide.*prismatic"):
        RobotModel.from_file(write_urdf(tmp_path, body))


@pytest.mark.parametrize("mass", [0.0, -1.0])
def test_non_positive_mass(tmp_path, mass):
    """A link with zero or negative mass raises ValueError naming the link or file."""
    path = write_urdf(tmp_path, BOX_LINK.format(name="lump", mass=mass, ixx=0.01))
    with pytest.raises(ValueError, match="lump|bad.urdf"):
        RobotModel.from_file(path)


@pytest.mark.parametrize("ixx", [0.0, -0.01])
def test_non_positive_inertia(tmp_path, ixx):
    """A link with a zero or negative principal inertia raises ValueError."""
    path = write_urdf(tmp_path, BOX_LINK.format(name="flat", mass=1.0, ixx=ixx))
    with pytest.raises(ValueError, match="flat|bad.urdf"):
        RobotModel.from_file(path)


def test_bad_state_vectors():
    """Wrong-length or non-finite x, v, vdot raise ValueError naming the argument."""
    r = RobotModel.from_file(model_path("biped14.urdf"))
    x = r.neutral_configuration()
    v = np.zeros(r.num_velocities)
    with pytest.raises(ValueError, match="x must have shape"):
        r.mass_matrix(x[:-1])
    bad = x.copy()
    bad[13] = np.nan
    with pytest.raises(ValueError, match="x must be finite"):
        r.mass_matrix(bad)
    skewed = x.copy()
    skewed[3] = 2.0
    with pytest.raises(ValueError, match="A_B is not a rotation"):
        r.gravity(skewed)
    with pytest.raises(ValueError, match="v must have shape"):
        r.bias(x, v[:-1])
    with pytest.raises(ValueError, match="v must be finite"):
        r.bias(x, np.full_like(v, np.inf))
    with pytest.raises(ValueError, match="vdot must have shape"):
        r.inverse_dynamics(x, v, v[:3])
    with pytest.raises(ValueError, match="vdot must be finite"):
        r.inverse_dynamics(x, v, np.full_like(v, np.nan))


def test_sphere_contact_points(tmp_path):
    """A collision sphere gives one contact point at its center with its radius."""
    body = (
        '<link name="ball"><inertial><mass value="1"/><inertia ixx="0.004" ixy="0" ixz="0" '
        'iyy="0.004" iyz="0" izz="0.004"/></inertial><collision><origin xyz="0 0 0.1"/>'
        '<geometry><sphere radius="0.1"/></geometry></collision></link>'
    )
    r = RobotModel.from_file(write_urdf(tmp_path, body, "ball.urdf"))
    assert r.num_joints == 0
    assert r.contact_radius.tolist() == [0.1]
    assert r.contact_p_L.tolist() == [[0.0, 0.0, 0.1]]
    assert r.feet == []


def test_random_state_is_valid_and_seeded():
    """random_state gives a valid paper state (A_B a rotation) and repeats for one seed."""
    r = RobotModel.from_file(model_path("biped14.urdf"))
    x1, v1 = r.random_state(np.random.default_rng(3))
    x2, v2 = r.random_state(np.random.default_rng(3))
    assert np.array_equal(x1, x2) and np.array_equal(v1, v2)
    r.check_x(x1)  # raises if A_B is not a rotation
    assert v1.shape == (r.num_velocities,) and np.all(np.abs(x1[12:]) <= 1.5)


def test_memoized_dynamics_follow_the_state(robot):
    """RobotModel's memo (keyed by the bytes of x, v, gravity) never returns a stale H or b.

    Each call's answer is compared with a fresh, unmemoized computation after changing x in
    place, v only, gravity only, and after interleaving kinematics/bias/dynamics_terms calls.
    Exact equality: the memo must return the very same numbers the kernels give.
    """
    rng = np.random.default_rng(11)
    tree = robot.tree
    x, v, _ = random_state(robot, rng)
    g = np.array([0.0, 0.0, -9.81])

    def fresh(x, v, g):
        kin = dynamics.kinematics(tree, x)
        return dynamics.mass_matrix(kin), dynamics.rnea(kin, v, None, g)

    for _ in range(4):
        kin, H, b = robot.dynamics_terms(x, v, g)
        H0, b0 = fresh(x, v, g)
        assert np.array_equal(H, H0) and np.array_equal(b, b0)
        assert robot.kinematics(x) is kin  # a lookup
        assert robot.bias(x, v, kin, g) is b
        assert not H.flags.writeable and not b.flags.writeable
        v2 = v + rng.normal(size=v.shape)  # same x, new v: b recomputed, H kept
        kin2, H2, b2 = robot.dynamics_terms(x, v2, g)
        assert kin2 is kin and H2 is H and np.array_equal(b2, fresh(x, v2, g)[1])
        g2 = g + rng.normal(size=3)  # new gravity only
        assert np.array_equal(robot.dynamics_terms(x, v2, g2)[2], fresh(x, v2, g2)[1])
        x[12:] += rng.normal(size=robot.num_joints) * 0.1  # x changed in place
        x[0:3] += rng.normal(size=3)
        assert np.array_equal(robot.mass_matrix(x, robot.kinematics(x)), fresh(x, v, g)[0])


def test_body_clearance_matches_brute_force_over_the_probe_shapes(robot):
    """body_clearance equals the minimum over the probes of a brute-force lowest point: a
    sphere's center z minus its radius, a disk's 3600 rim points sampled (rim sampling
    error <= r (1 - cos(pi/3600)) ~ 4e-7 r, hence the 1e-7 m tolerance), on random states."""
    if robot.probe_links.size == 0:
        pytest.skip("model without body probes")
    angles = np.linspace(0.0, 2.0 * np.pi, 3600, endpoint=False)
    for x, _, _ in states(robot, seed=3):
        kin = robot.kinematics(x)
        lowest = []
        for j, link in enumerate(robot.probe_links):
            R, p = kin.R_WL[link], kin.p_WL[link]
            c = p + R @ robot.probe_p_L[j]
            a = R @ robot.probe_axis_L[j]
            r = robot.probe_radius[j]
            if not a.any():
                lowest.append(c[2] - r)
                continue
            e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(a, e1)
            rim = c + r * (np.cos(angles)[:, None] * e1 + np.sin(angles)[:, None] * e2)
            lowest.append(rim[:, 2].min())
        j = int(np.argmin(lowest))
        clearance, link = robot.body_clearance(kin)
        assert abs(clearance - lowest[j]) < 1e-7
        assert link == robot.link_names[robot.probe_links[j]]


def test_fall_signals_equal_their_parts(robot):
    """RobotModel.fall_signals (one compiled call on flat ground) equals, bitwise, its parts:
    report.tilt_deg, the COM height above the ground (`com`), `body_clearance` and its link,
    `foot_penetration`; on flat ground at two heights and on a slope (the terrain's path)."""
    from biped_drake.model.terrain import Flat, Slope
    from biped_drake.report import tilt_deg

    for terrain in (None, Flat(0.03), Slope(0.1)):
        for x, _, _ in states(robot, seed=5):
            kin = robot.kinematics(x)
            tilt, height, clearance, link, feet = robot.fall_signals(x, kin, terrain)
            com = robot.com(x, kin)
            ground = 0.0 if terrain is None else float(terrain.height(com[:2]))
            assert tilt == float(tilt_deg(x))
            assert height == com[2] - ground
            assert (clearance, link) == robot.body_clearance(kin, terrain)
            assert feet == robot.foot_penetration(kin)
