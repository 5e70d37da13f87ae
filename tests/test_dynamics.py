"""Fast paths of biped_drake.model.dynamics against plain references; diagrams/robot_info.py.

tests/test_robot.py checks H, b, g, u, K and the COM against MultibodyPlant; these tests pin
the pieces of the compiled kernels (link poses from the Rodrigues joint-transform constants,
spatial inertias, joint columns, link Jacobians, H by subtree composite inertias, point
forces in rnea, the fused dynamics_terms) against direct per-link formulas, including a tree
whose joint frames are not the child link frames (which the URDF models never have).
"""

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix

from biped_drake import model_path
from biped_drake import rotation as rot
from biped_drake.model import dynamics
from biped_drake.model.robot import RobotModel

ROOT = Path(__file__).resolve().parents[1]
ROBOT_INFO = ROOT / "diagrams" / "robot_info.py"
# Both sides are exact formulas in double precision; observed differences are ~1e-16
# relative, so 1e-12 leaves room for rounding and still catches any wrong term.
RTOL = 1e-12
MODELS = ["biped20.urdf", "biped14.urdf", "box.urdf"]


@pytest.fixture(scope="module", params=MODELS)
def robot(request):
    return RobotModel.from_file(model_path(request.param))


def random_x(robot, rng):
    """A random paper configuration: base anywhere, any attitude, joints within +-1.5 rad."""
    quat = rng.normal(size=4)
    A = RotationMatrix(Quaternion(quat / np.linalg.norm(quat))).matrix()
    return np.concatenate([rng.normal(size=3), A.ravel(), rng.uniform(-1.5, 1.5, robot.num_joints)])


def rel_err(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


def rotation(rng):
    quat = rng.normal(size=4)
    return RotationMatrix(Quaternion(quat / np.linalg.norm(quat))).matrix()


def naive_kinematics(tree, x):
    """Link poses, joint axes/origins in W, S and spatial inertias, link by link."""
    L, N = tree.num_links, tree.num_joints
    theta = x[12:]
    R = np.zeros((L, 3, 3))
    p = np.zeros((L, 3))
    R[0], p[0] = x[3:12].reshape(3, 3), x[0:3]
    S = np.zeros((6, 6 + N))
    S[3:, 0:3] = np.eye(3)
    S[0:3, 3:6] = np.eye(3)
    S[3:, 3:6] = rot.skew(x[0:3])
    for i in range(1, L):
        P = tree.parent[i]
        k = tree.q_index[i]
        angle = theta[k] if k < N else 0.0
        R_FM = rot.axis_angle_rotations(tree.axis_F[i][None], np.array([angle]))[0]
        R_WF = R[P] @ tree.R_PF[i]
        p_WF = p[P] + R[P] @ tree.p_PF[i]
        R[i] = R_WF @ R_FM @ tree.R_MC[i]
        p[i] = p_WF + R_WF @ R_FM @ tree.p_MC[i]
        if k < N:
            z = R_WF @ tree.axis_F[i]
            S[0:3, 6 + k] = z
            S[3:, 6 + k] = np.cross(p_WF, z)
    p_WCm = p + np.einsum("lij,lj->li", R, tree.com_L)
    I_Wo = dynamics.spatial_inertias(R, p_WCm, tree)  # the COM form, kept as reference
    return R, p, S, p_WCm, I_Wo


def test_kinematics_match_link_by_link_formulas(robot):
    """Poses, S, COMs and spatial inertias equal the per-link recursion (Eqs 49-59)."""
    rng = np.random.default_rng(21)
    for _ in range(10):
        x = random_x(robot, rng)
        kin = dynamics.kinematics(robot.tree, x)
        R, p, S, p_WCm, I_Wo = naive_kinematics(robot.tree, x)
        assert rel_err(kin.R_WL, R) < RTOL
        assert rel_err(kin.p_WL, p) < RTOL
        assert rel_err(kin.S, S) < RTOL
        assert rel_err(kin.p_WCm, p_WCm) < RTOL
        assert rel_err(kin.I_Wo, I_Wo) < RTOL


def test_kinematics_with_offset_joint_frames():
    """With joint frames M != child frames C (X_MC not identity) kinematics still match."""
    robot = RobotModel.from_file(model_path("biped14.urdf"))
    rng = np.random.default_rng(22)
    L = robot.tree.num_links
    R_MC = np.array([rotation(rng) for _ in range(L)])
    tree = dataclasses.replace(robot.tree, R_MC=R_MC, p_MC=0.1 * rng.normal(size=(L, 3)))
    for _ in range(5):
        x = random_x(robot, rng)
        kin = dynamics.kinematics(tree, x)
        R, p, S, p_WCm, I_Wo = naive_kinematics(tree, x)
        for got, want in ((kin.R_WL, R), (kin.p_WL, p), (kin.S, S), (kin.I_Wo, I_Wo)):
            assert rel_err(got, want) < RTOL
        assert rel_err(kin.p_WCm, p_WCm) < RTOL


def test_forward_kinematics_joint_frames(robot):
    """forward_kinematics returns X_WL and X_WF = X_W,parent X_PF, homogeneous."""
    rng = np.random.default_rng(23)
    tree = robot.tree
    x = random_x(robot, rng)
    X_WL, X_WF = dynamics.forward_kinematics(tree, x[0:3], x[3:12].reshape(3, 3), x[12:])
    R, p, *_ = naive_kinematics(tree, x)
    assert rel_err(X_WL[:, :3, :3], R) < RTOL and rel_err(X_WL[:, :3, 3], p) < RTOL
    assert np.array_equal(X_WL[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (tree.num_links, 1)))
    for i in range(1, tree.num_links):
        P = tree.parent[i]
        assert rel_err(X_WF[i, :3, :3], R[P] @ tree.R_PF[i]) < RTOL
        assert np.abs(X_WF[i, :3, 3] - (p[P] + R[P] @ tree.p_PF[i])).max() < 1e-12 * 10


def test_link_jacobians_give_drake_spatial_velocities(robot):
    """J_i v is each link's spatial velocity about Wo: [w; v_Bo - w x p_Bo] from Drake."""
    rng = np.random.default_rng(24)
    plant, ctx = robot.plant, robot.plant_context
    for _ in range(5):
        x = random_x(robot, rng)
        v = rng.normal(size=robot.num_velocities)
        q_d, v_d = robot.to_drake(x, v)
        plant.SetPositions(ctx, q_d)
        plant.SetVelocities(ctx, v_d)
        kin = dynamics.kinematics(robot.tree, x)
        V = kin.link_jacobians @ v
        for i, name in enumerate(robot.link_names):
            body = plant.GetBodyByName(name)
            V_WB = body.EvalSpatialVelocityInWorld(ctx)
            w, v_Bo = V_WB.rotational(), V_WB.translational()
            p_Bo = body.EvalPoseInWorld(ctx).translation()
            want = np.concatenate([w, v_Bo - np.cross(w, p_Bo)])
            assert np.abs(V[i] - want).max() < 1e-12 * max(1.0, np.abs(want).max())


def test_without_tree_constants_same_results(robot):
    """A Kinematics built without its tree (no precomputed constants) gives the same H, u."""
    rng = np.random.default_rng(25)
    x = random_x(robot, rng)
    v, vdot = rng.normal(size=(2, robot.num_velocities))
    kin = dynamics.kinematics(robot.tree, x)
    bare = dataclasses.replace(kin, tree=None)
    assert rel_err(dynamics.mass_matrix(bare), dynamics.mass_matrix(kin)) < RTOL
    g = dynamics.GRAVITY_W
    assert rel_err(dynamics.rnea(bare, v, vdot, g), dynamics.rnea(kin, v, vdot, g)) < RTOL


def test_rnea_point_forces_are_minus_k_transpose_f(robot):
    """Point forces f at world points enter as u = u(no force) - sum_p K_p^T f_p (Eq 65)."""
    rng = np.random.default_rng(26)
    x = random_x(robot, rng)
    v, vdot = rng.normal(size=(2, robot.num_velocities))
    kin = dynamics.kinematics(robot.tree, x)
    links = rng.integers(0, robot.tree.num_links, size=7)
    links[:2] = links[2]  # several forces on one link
    p_W = kin.p_WL[links] + rng.normal(size=(7, 3)) * 0.2
    f_W = rng.normal(size=(7, 3)) * 50.0
    g = dynamics.GRAVITY_W
    u = dynamics.rnea(kin, v, vdot, g, links, p_W, f_W)
    K = dynamics.point_jacobians(kin, links, p_W)  # checked against Drake in test_robot
    expect = dynamics.rnea(kin, v, vdot, g) - np.einsum("mij,mi->j", K, f_W)
    assert rel_err(u, expect) < RTOL


def test_link_jacobians_cached_and_unchanged_by_calls(robot):
    """link_jacobians is computed once; calling H and b leaves the Kinematics unchanged."""
    rng = np.random.default_rng(27)
    x = random_x(robot, rng)
    v = rng.normal(size=robot.num_velocities)
    kin = dynamics.kinematics(robot.tree, x)
    before = [a.copy() for a in (kin.R_WL, kin.p_WL, kin.S, kin.p_WCm, kin.I_Wo)]
    H1 = dynamics.mass_matrix(kin)
    J = kin.link_jacobians
    b1 = dynamics.rnea(kin, v, None, dynamics.GRAVITY_W)
    assert kin.link_jacobians is J
    assert np.array_equal(dynamics.mass_matrix(kin), H1)
    assert np.array_equal(dynamics.rnea(kin, v, None, dynamics.GRAVITY_W), b1)
    for a, b in zip(before, (kin.R_WL, kin.p_WL, kin.S, kin.p_WCm, kin.I_Wo), strict=True):
        assert np.array_equal(a, b)


def test_com_jacobian_matches_point_jacobians_of_link_coms(robot):
    """The subtree-moment COM Jacobian equals the mass-weighted link-COM point Jacobians."""
    rng = np.random.default_rng(28)
    kin = dynamics.kinematics(robot.tree, random_x(robot, rng))
    tree = robot.tree
    J = dynamics.point_jacobians(kin, np.arange(tree.num_links), kin.p_WCm)
    expect = np.tensordot(tree.mass, J, axes=1) / tree.mass.sum()
    assert rel_err(dynamics.com_jacobian(tree, kin), expect) < RTOL


def test_dynamics_terms_equal_separate_calls(robot):
    """The fused call returns exactly kinematics, mass_matrix and rnea(v, None, g)'s arrays."""
    rng = np.random.default_rng(29)
    tree = robot.tree
    for _ in range(5):
        x = random_x(robot, rng)
        v = rng.normal(size=robot.num_velocities)
        g = rng.normal(size=3) * 10.0
        kin, H, b = dynamics.dynamics_terms(tree, x, v, g)
        ref = dynamics.kinematics(tree, x)
        # Same compiled passes on the same inputs in the same order: bitwise equal.
        for name in ("R_WL", "p_WL", "S", "p_WCm", "I_Wo"):
            assert np.array_equal(getattr(kin, name), getattr(ref, name)), name
        assert kin.tree is tree and kin.mask is tree.mask and kin.col_link is tree.col_link
        assert np.array_equal(H, dynamics.mass_matrix(ref))
        assert np.array_equal(b, dynamics.rnea(ref, v, None, g))


def test_dynamics_terms_match_multibodyplant_and_are_fresh(robot):
    """Fused H and b (default gravity) equal Drake's; each call returns new arrays."""
    rng = np.random.default_rng(30)
    plant, ctx = robot.plant, robot.plant_context
    perm = robot.velocity_permutation()
    nv = robot.num_velocities
    previous = None
    for _ in range(5):
        x = random_x(robot, rng)
        v = rng.normal(size=nv)
        q_d, v_d = robot.to_drake(x, v)
        plant.SetPositions(ctx, q_d)
        plant.SetVelocities(ctx, v_d)
        kin, H, b = dynamics.dynamics_terms(robot.tree, x, v)
        H_d = np.empty((nv, nv))
        H_d[np.ix_(perm, perm)] = plant.CalcMassMatrix(ctx)
        b_d = np.empty(nv)
        b_d[perm] = plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)
        # test_robot's tolerance for MultibodyPlant: observed ~1e-15 relative.
        assert rel_err(H, H_d) < 1e-10
        assert rel_err(b, b_d) < 1e-10
        if previous is not None:  # no buffer reuse: the last results are unchanged
            kin0, H0, b0, copies = previous
            for arr, copy in zip((kin0.S, kin0.I_Wo, H0, b0), copies, strict=True):
                assert np.array_equal(arr, copy)
        previous = (kin, H, b, [a.copy() for a in (kin.S, kin.I_Wo, H, b)])


def test_mass_matrix_is_sum_over_links_of_jacobian_quadratic_forms(robot):
    """H (composite inertias of the subtrees) equals sum_i J_i^T I_i J_i link by link."""
    rng = np.random.default_rng(31)
    for _ in range(5):
        kin = dynamics.kinematics(robot.tree, random_x(robot, rng))
        J = kin.link_jacobians
        expect = np.einsum("lai,lab,lbj->ij", J, kin.I_Wo, J)
        assert rel_err(dynamics.mass_matrix(kin), expect) < RTOL


def test_bad_lengths_and_link_indices_raise():
    """Wrong vector lengths or link indices: ValueError naming the argument (no bad reads)."""
    robot = RobotModel.from_file(model_path("biped14.urdf"))
    tree, nv = robot.tree, robot.num_velocities
    x = random_x(robot, np.random.default_rng(32))
    v, g = np.zeros(nv), dynamics.GRAVITY_W
    kin = dynamics.kinematics(tree, x)
    cases = [
        ("x", lambda: dynamics.kinematics(tree, x[:-1])),
        ("x", lambda: dynamics.dynamics_terms(tree, x[:-1], v, g)),
        ("v", lambda: dynamics.dynamics_terms(tree, x, v[:-1], g)),
        ("gravity", lambda: dynamics.dynamics_terms(tree, x, v, g[:2])),
        ("v", lambda: dynamics.rnea(kin, v[:-1], None, g)),
        ("vdot", lambda: dynamics.rnea(kin, v, v[:-1], g)),
        ("gravity", lambda: dynamics.rnea(kin, v, None, np.zeros(4))),
        ("v", lambda: dynamics.motion_bias(kin, v[:-1])),
        ("point_links", lambda: dynamics.rnea(kin, v, None, g, [tree.num_links], x[:3], x[:3])),
        ("point_p_W", lambda: dynamics.rnea(kin, v, None, g, [1, 2], x[:3], x[:6])),
        ("links", lambda: dynamics.point_jacobians(kin, np.array([-1]), np.zeros((1, 3)))),
        ("p_W", lambda: dynamics.point_jacobians(kin, np.array([1, 2]), np.zeros((1, 3)))),
    ]
    for name, call in cases:
        with pytest.raises(ValueError, match=name):
            call()


# ---------------------------------------------------------------------- diagrams/robot_info.py
def run_robot_info(*args):
    return subprocess.run(
        [sys.executable, str(ROBOT_INFO), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )


def test_robot_info_default_model():
    """robot_info.py loads biped20 (exit 0), prints 28.744 kg, 20 joints, the H check."""
    res = run_robot_info("--states", "2")
    assert res.returncode == 0, res.stderr
    out = res.stdout
    assert "total mass: 28.744 kg" in out.splitlines()
    assert "joints: 20 revolute" in out
    assert "r_hip_yaw" in out and "contact points: 16" in out
    assert "sole 0.2 x 0.1 m" in out
    assert "H vs CalcMassMatrix:" in out


@pytest.mark.parametrize(
    "args, pattern",
    [
        (["--model", "no_such_robot.urdf"], "no_such_robot.urdf"),
        (["--states", "0"], "--states"),
        (["--states", "many"], "--states"),
        (["--bogus"], "--bogus"),
    ],
)
def test_robot_info_bad_arguments(args, pattern):
    """A missing model file or a bad flag or value: exit 2, one line on stderr, no traceback."""
    res = run_robot_info(*args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and pattern in lines[0], res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""


def test_robot_info_unloadable_model(tmp_path):
    """A malformed model file: exit 2, one line naming the file."""
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    res = run_robot_info("--model", str(bad))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "broken.urdf" in lines[0], res.stderr


def test_benchmark_runs():
    """benchmarks/dynamics.py runs (tiny settings) and prints the time and ratio tables."""
    res = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "dynamics.py"),
            *("--models", "box.urdf", "--states", "2", "--batches", "1", "--batch-time", "0.001"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    assert "robot.mass_matrix(x)" in res.stdout and "ratios ours / Drake" in res.stdout
