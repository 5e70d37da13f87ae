"""Tests of biped_drake.control.posture: the Eq 16 feedback u_E* and its gains.

References are independent of the module: closed forms (gravity support, feedforward, the
attitude error of a rotation built from an angle and an axis), Drake's AngleAxis and
RotationMatrix, and closed-loop simulations of a point mass and a rigid body.
"""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RotationMatrix

from biped_drake.control.posture import (
    PostureGains,
    gravity_bias,
    nominal_inertia_matrix,
    posture_feedback,
    yield_to_step,
)

MASS = 28.744  # [kg], Table 2
G = 9.81  # [m/s^2]
WEIGHT = MASS * G  # [N]


def Rz(t):
    return RotationMatrix.MakeZRotation(t).matrix()


def random_rotation(rng):
    """Uniformly random rotation (normalized Gaussian quaternion)."""
    q = rng.normal(size=4)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()


def attitude_error(R, R_ref):
    """u_E*'s rotational rows with kp_rot = inertia = 1 and no damping: log(R_ref R^T)."""
    gains = PostureGains(np.zeros(3), np.zeros(3), np.ones(3), np.zeros(3))
    u = posture_feedback(np.zeros(3), np.zeros(3), R, np.zeros(3), p_WCm_ref=np.zeros(3),
                         R_WB_ref=R_ref, gains=gains, mass=MASS, inertia=np.ones(3))  # fmt: skip
    return u[3:]


def drake_angle(R):
    """The rotation angle of R by Drake (R projected to the nearest rotation first) [rad]."""
    return RotationMatrix.ProjectToRotationMatrix(R).ToAngleAxis().angle()


# ----------------------------------------------------------------------------------------------
# The attitude error (rotation log) and Eq 16
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "angle", [0.0, 1e-9, 1e-4, 0.3, 1.5, math.pi / 2, 2.5, math.pi - 1e-4, math.pi - 1e-8, math.pi]
)
def test_attitude_error_matches_drake_angle_axis(angle):
    """The attitude error log(R_ref) (R = I) equals Drake's angle * axis from 0 to pi (1e-12)."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R_ref = RotationMatrix(AngleAxis(angle, axis)).matrix()
        got = attitude_error(np.eye(3), R_ref)
        if angle > math.pi - 1e-6:  # axis and -axis are both valid at pi
            assert np.linalg.norm(got) == pytest.approx(angle, abs=1e-7)
            assert abs(abs(got @ axis) - angle) < 1e-7  # 1e-8 from pi: sign/axis ill-posed
        else:
            ref = RotationMatrix(R_ref).ToAngleAxis()
            # 1e-12 rad: round-off in R (a few ulp) amplified at most ~1/sin near pi/2.
            np.testing.assert_allclose(got, ref.angle() * ref.axis(), atol=1e-12)


def test_attitude_error_inverts_exponential():
    """exp(e_R) R = R_ref (Drake AngleAxis as the exponential) for random R, R_ref = I (1e-12)."""
    rng = np.random.default_rng(2)
    for _ in range(200):
        R = random_rotation(rng)
        w = attitude_error(R, np.eye(3))  # log(R^T)
        theta = np.linalg.norm(w)
        assert theta <= math.pi + 1e-12
        E = RotationMatrix(AngleAxis(theta, w / theta)).matrix()
        np.testing.assert_allclose(E @ R, np.eye(3), atol=1e-12)  # round-off of unit entries


def test_posture_feedback_at_reference_is_gravity_support():
    """With zero errors and zero reference accelerations u_E* = [0, 0, M g, 0, 0, 0] exactly."""
    gains = PostureGains.from_natural_frequency(3.0, 5.0)
    R = random_rotation(np.random.default_rng(3))
    u = posture_feedback(
        [0.1, 0.2, 0.6], [0.3, 0, 0], R, [0, 0.1, 0],
        p_WCm_ref=[0.1, 0.2, 0.6], R_WB_ref=R, v_WCm_ref=[0.3, 0, 0], w_WB_ref=[0, 0.1, 0],
        gains=gains, mass=MASS, inertia=[1.0, 1.2, 0.5],
    )  # fmt: skip
    np.testing.assert_array_equal(u[:3], [0.0, 0.0, WEIGHT])
    np.testing.assert_allclose(u[3:], 0.0, atol=1e-14)  # log(R R^T): R R^T = I to round-off
    np.testing.assert_array_equal(gravity_bias(MASS), [0.0, 0.0, WEIGHT, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(
        nominal_inertia_matrix(MASS, [1.0, 1.2, 0.5]), np.diag([MASS] * 3 + [1.0, 1.2, 0.5])
    )


def test_posture_feedback_feedforward_is_nominal_inertia_times_acceleration():
    """With zero errors u_E* = H_n [a_ref; alpha_ref] + b_n (reference accelerations only)."""
    gains = PostureGains.from_natural_frequency(3.0, 5.0)
    a_ref, alpha_ref, inertia = np.array([0.5, -0.2, 1.0]), np.array([2.0, -1.0, 0.3]), [1, 2, 3]
    u = posture_feedback(np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), p_WCm_ref=np.zeros(3),
                         R_WB_ref=np.eye(3), a_WCm_ref=a_ref, alpha_WB_ref=alpha_ref,
                         gains=gains, mass=MASS, inertia=inertia)  # fmt: skip
    expected = np.r_[MASS * a_ref + [0, 0, WEIGHT], np.multiply(inertia, alpha_ref)]
    np.testing.assert_allclose(u, expected, rtol=1e-15, atol=1e-12)  # round-off


def test_posture_feedback_gives_com_error_dynamics():
    """Applied to a point mass with gravity, u_E* gives e'' = -K_p e - K_d e' (e = p_ref - p)."""
    rng = np.random.default_rng(4)
    gains = PostureGains(rng.uniform(1, 20, 3), rng.uniform(1, 9, 3), np.ones(3), np.ones(3))
    g_W = np.array([0.0, 0.0, -G])
    for _ in range(20):
        p, v, p_ref, v_ref, a_ref = rng.normal(size=(5, 3))
        u = posture_feedback(
            p,
            v,
            np.eye(3),
            np.zeros(3),
            p_WCm_ref=p_ref,
            R_WB_ref=np.eye(3),
            v_WCm_ref=v_ref,
            a_WCm_ref=a_ref,
            gains=gains,
            mass=MASS,
            inertia=[1, 1, 1],
            g_W=g_W,
        )
        a = u[:3] / MASS + g_W  # Newton: M a = F + M g
        e, edot = p_ref - p, v_ref - v
        # 1e-12: a few round-offs on O(10 m/s^2) terms.
        np.testing.assert_allclose(a_ref - a, -gains.kp_com * e - gains.kd_com * edot, atol=1e-12)
        np.testing.assert_array_equal(u[3:], 0.0)  # no attitude error, no angular feedback


def test_posture_feedback_attitude_closed_loop_converges():
    """A free rigid body (spherical inertia) driven by the rotational rows converges to R_ref."""
    inertia = np.full(3, 0.8)  # [kg m^2]; spherical, so no gyroscopic term
    gains = PostureGains.from_natural_frequency(1.0, 4.0)
    rng = np.random.default_rng(5)
    R_ref = random_rotation(rng)
    R = RotationMatrix(AngleAxis(2.0, [0.0, 0.6, 0.8])).matrix() @ R_ref  # 2 rad off
    w = np.zeros(3)
    h = 1e-3
    for _ in range(5000):  # 5 s = 20 / omega: the error decays ~ t e^{-4 t}
        u = posture_feedback(
            np.zeros(3),
            np.zeros(3),
            R,
            w,
            p_WCm_ref=np.zeros(3),
            R_WB_ref=R_ref,
            gains=gains,
            mass=MASS,
            inertia=inertia,
        )
        w = w + h * u[3:] / inertia  # world-frame Euler equation, spherical inertia
        th = np.linalg.norm(w) * h
        if th > 0:
            R = RotationMatrix(AngleAxis(th, w / np.linalg.norm(w))).matrix() @ R
    # Linear error dynamics, damping ratio 1, omega 4: after 5 s the error is ~1e-7 rad; the
    # explicit integration adds O(h) damping error, so 1e-5 rad.
    assert drake_angle(R_ref @ R.T) < 1e-5
    assert np.linalg.norm(w) < 1e-4


def test_posture_feedback_attitude_sign():
    """R_ref = Rz(d) R gives moment I_z K_p d about +z (the error is log(R_ref R^T), world)."""
    gains = PostureGains(np.zeros(3), np.zeros(3), np.array([1.0, 2.0, 3.0]), np.zeros(3))
    R = random_rotation(np.random.default_rng(6))
    d = 0.01
    u = posture_feedback(
        np.zeros(3),
        np.zeros(3),
        R,
        np.zeros(3),
        p_WCm_ref=np.zeros(3),
        R_WB_ref=Rz(d) @ R,
        gains=gains,
        mass=MASS,
        inertia=[0.5, 0.6, 0.7],
    )
    np.testing.assert_allclose(u[3:], [0.0, 0.0, 0.7 * 3.0 * d], atol=1e-15)


def test_gains_from_natural_frequency_place_double_pole():
    """from_natural_frequency(w, zeta=1) gives s^2 + kd s + kp with a double root at -w."""
    gains = PostureGains.from_natural_frequency([2.0, 3.0, 4.0], 5.0)
    for kp, kd, w in zip(gains.kp_com, gains.kd_com, [2.0, 3.0, 4.0], strict=True):
        np.testing.assert_allclose(np.roots([1.0, kd, kp]), [-w, -w], rtol=1e-7)  # double root
    np.testing.assert_array_equal(gains.kp_rot, 25.0)
    with pytest.raises(ValueError, match="kp_com"):
        PostureGains([-1, 0, 0], np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="kd_rot"):
        PostureGains(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="omega_com"):
        PostureGains.from_natural_frequency([1.0, 2.0], 1.0)
    with pytest.raises(ValueError, match="omega_rot"):
        PostureGains.from_natural_frequency(1.0, -1.0)


@pytest.mark.parametrize(
    "override, name",
    [
        (dict(p_WCm=[0, 0, np.nan]), "p_WCm"),
        (dict(v_WCm=[0, 0]), "v_WCm"),
        (dict(R_WB=np.diag([1.0, 1.0, -1.0])), "R_WB"),
        (dict(R_WB_ref=2 * np.eye(3)), "R_WB_ref"),
        (dict(w_WB=[0, np.inf, 0]), "w_WB"),
        (dict(mass=0.0), "mass"),
        (dict(inertia=[1, 0, 1]), "inertia"),
        (dict(a_WCm_ref=np.zeros((3, 1))), "a_WCm_ref"),
        (dict(g_W=[0, 0]), "g_W"),
        (dict(alpha_WB_ref=[0, 0, np.nan]), "alpha_WB_ref"),
    ],
)
def test_posture_feedback_bad_inputs(override, name):
    """Non-finite, misshaped or non-rotation inputs raise ValueError naming the argument."""
    args = dict(
        p_WCm=np.zeros(3),
        v_WCm=np.zeros(3),
        R_WB=np.eye(3),
        w_WB=np.zeros(3),
        p_WCm_ref=np.zeros(3),
        R_WB_ref=np.eye(3),
        mass=MASS,
        inertia=[1, 1, 1],
        gains=PostureGains.from_natural_frequency(1.0, 1.0),
    )
    args.update(override)
    with pytest.raises(ValueError, match=name):
        posture_feedback(**args)


def test_posture_feedback_rejects_non_gains():
    """gains must be a PostureGains (TypeError otherwise)."""
    with pytest.raises(TypeError, match="gains"):
        posture_feedback(
            np.zeros(3),
            np.zeros(3),
            np.eye(3),
            np.zeros(3),
            p_WCm_ref=np.zeros(3),
            R_WB_ref=np.eye(3),
            gains=(1, 1),
            mass=MASS,
            inertia=[1, 1, 1],
        )


def test_posture_feedback_fast_and_checked_paths_agree():
    """Arrays (compiled path) and lists (checked path) give identical u_E*; large attitude
    errors (up to pi) give the moment inertia * kp * log(R_ref R^T) (1e-12 relative).
    """
    rng = np.random.default_rng(41)
    gains = PostureGains(*rng.uniform(1.0, 30.0, (4, 3)))
    inertia = np.array([0.9, 1.1, 0.4])
    for angle in (0.1, 1.5, 2.5, 3.1, math.pi - 1e-7):
        axis = rng.normal(size=3)
        R = random_rotation(rng)
        R_ref = RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis))).matrix() @ R
        p, v, w, p_ref = rng.normal(size=(4, 3))
        kw = dict(p_WCm_ref=p_ref, R_WB_ref=R_ref, gains=gains, mass=MASS, inertia=inertia)
        u = posture_feedback(p, v, R, w, **kw)
        kw_lists = dict(kw, p_WCm_ref=list(p_ref), R_WB_ref=R_ref.tolist(), inertia=list(inertia))
        u_lists = posture_feedback(list(p), list(v), R.tolist(), list(w), **kw_lists)
        np.testing.assert_array_equal(u, u_lists)
        e_R = angle * axis / np.linalg.norm(axis)  # log(R_ref R^T): R_ref built from it
        moment = inertia * (gains.kp_rot * e_R - gains.kd_rot * w)
        np.testing.assert_allclose(u[3:], moment, rtol=1e-12, atol=1e-12 * np.abs(moment).max())
        np.testing.assert_allclose(
            u[:3], MASS * (gains.kp_com * (p_ref - p) - gains.kd_com * v) + [0, 0, WEIGHT],
            rtol=1e-12,
        )  # fmt: skip


@pytest.mark.parametrize(
    "override, name",
    [
        (dict(p_WCm=np.array([0.0, np.nan, 0.0])), "p_WCm"),
        (dict(alpha_WB_ref=np.array([np.inf, 0.0, 0.0])), "alpha_WB_ref"),
        (dict(R_WB=np.diag([1.0, 1.0, -1.0])), "R_WB"),
        (dict(R_WB_ref=1.01 * np.eye(3)), "R_WB_ref"),
        (dict(inertia=np.array([1.0, 0.0, 1.0])), "inertia"),
        (dict(mass=-1.0), "mass"),
    ],
)
def test_posture_feedback_bad_array_inputs(override, name):
    """Bad values in float64 arrays (the compiled path) raise ValueError naming the argument."""
    args = dict(
        p_WCm=np.zeros(3), v_WCm=np.zeros(3), R_WB=np.eye(3), w_WB=np.zeros(3),
        p_WCm_ref=np.zeros(3), R_WB_ref=np.eye(3), mass=MASS, inertia=np.ones(3),
        gains=PostureGains.from_natural_frequency(1.0, 1.0),
    )  # fmt: skip
    args.update(override)
    with pytest.raises(ValueError, match=name):
        posture_feedback(**args)


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.5])
def test_yielding_to_a_step_scales_the_sagittal_com_feedback(heading):
    """posture_feedback with the yielded target equals posture_feedback with the COM gains
    along the heading's axis scaled by 1 - fraction (the other axes' unchanged; 1e-9 N):
    for heading 0 through PostureGains with kp, kd of x scaled, for any heading by the
    force's components in the heading frame. Fraction 0 returns the target unchanged."""
    rng = np.random.default_rng(11)
    R = random_rotation(rng)
    gains = PostureGains([64.0, 64.0, 225.0], [16.0, 16.0, 30.0], [64.0] * 3, [12.0] * 3)
    c, s = math.cos(heading), math.sin(heading)
    to_heading = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # W -> heading frame
    for _ in range(20):
        p, v = rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.3
        p_ref, v_ref = p + rng.normal(size=3) * 0.03, v + rng.normal(size=3) * 0.2
        same = yield_to_step(p_ref, v_ref, p, v, heading, 0.0)
        assert np.array_equal(same[0], p_ref) and np.array_equal(same[1], v_ref)
        f = rng.uniform(0.0, 1.0)
        yp, yv = yield_to_step(p_ref, v_ref, p, v, heading, f)
        kw = dict(gains=gains, mass=MASS, inertia=np.ones(3), w_WB_ref=np.zeros(3))
        u_yield = posture_feedback(
            p, v, R, np.zeros(3), p_WCm_ref=yp, R_WB_ref=R, v_WCm_ref=yv, **kw
        )
        u_full = posture_feedback(
            p, v, R, np.zeros(3), p_WCm_ref=p_ref, R_WB_ref=R, v_WCm_ref=v_ref, **kw
        )
        g_H = to_heading @ np.array([0.0, 0.0, -G])
        a_yield, a_full = to_heading @ u_yield[:3], to_heading @ u_full[:3]
        weight = MASS * g_H  # the gravity bias in the heading frame (-M g)
        np.testing.assert_allclose(
            a_yield[0] + weight[0], (1 - f) * (a_full[0] + weight[0]), atol=1e-9
        )
        np.testing.assert_allclose(a_yield[1:], a_full[1:], atol=1e-9)
        np.testing.assert_array_equal(u_yield[3:], u_full[3:])
        if heading == 0.0:
            scaled = PostureGains([64.0 * (1 - f), 64.0, 225.0], [16.0 * (1 - f), 16.0, 30.0],
                                  [64.0] * 3, [12.0] * 3)  # fmt: skip
            kw["gains"] = scaled
            u_gain = posture_feedback(
                p, v, R, np.zeros(3), p_WCm_ref=p_ref, R_WB_ref=R, v_WCm_ref=v_ref, **kw
            )
            np.testing.assert_allclose(u_yield, u_gain, atol=1e-9)
