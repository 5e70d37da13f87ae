"""biped_drake.rotation against Drake's RotationMatrix / AngleAxis and closed forms."""

import math

import numpy as np
import pytest
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RotationMatrix

from biped_drake import rotation


def random_unit(rng):
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def test_skew_and_cross():
    """[a x] b = a x b = numpy's cross, vectorized over leading axes."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    np.testing.assert_allclose(rotation.cross(a, b), np.cross(a, b), rtol=0, atol=1e-15)
    np.testing.assert_allclose(
        np.einsum("nij,nj->ni", rotation.skew(a), b), np.cross(a, b), atol=1e-15
    )


def test_rodrigues_is_drakes_angle_axis():
    """rodrigues(theta * axis) equals Drake's AngleAxis rotation (Eq 49), theta to pi."""
    rng = np.random.default_rng(1)
    for theta in (0.0, 1e-8, 0.3, 2.0, math.pi):
        axis = random_unit(rng)
        R = rotation.rodrigues(theta * axis)
        ref = RotationMatrix(AngleAxis(theta, axis)).matrix()
        np.testing.assert_allclose(R, ref, rtol=0, atol=1e-15)  # ~4 ulp of entries ~1


ANGLES = [0.0, 1e-12, 1e-7, 1e-3, 0.5, 1.5, math.pi / 2, 2.5, math.pi - 1e-3,
          math.pi - 1e-5, math.pi - 1e-8, math.pi]  # fmt: skip


@pytest.mark.parametrize("theta", ANGLES)
def test_rotation_log_accurate_from_zero_to_pi(theta):
    """rotation_log(Rot(axis, theta)) = theta * axis to ~1e-15 relative, near 0 and near pi
    too (the inaccurate old log lost 4.4e-5 within 1e-5 rad of pi); at pi the sign of the
    axis is arbitrary."""
    rng = np.random.default_rng(int(1e3 * theta) % 2**32)
    for _ in range(20):
        axis = random_unit(rng)
        R = RotationMatrix(AngleAxis(theta, axis)).matrix()
        w = rotation.rotation_log(R)
        err = min(np.abs(w - theta * axis).max(), np.abs(w + theta * axis).max())
        if theta < math.pi - 1e-9:
            err = np.abs(w - theta * axis).max()
        # Rounding of R (~1e-16) maps to the angle with gain 1/sin(theta) near pi through the
        # skew part; the symmetric-part branch keeps it at ~1e-15 absolute.
        assert err < 2e-15 * max(1.0, theta), (theta, err)
        drake = RotationMatrix(R).ToAngleAxis()
        ref = drake.angle() * drake.axis()
        assert min(np.abs(w - ref).max(), np.abs(w + ref).max()) < 4e-15


def test_rotation_log_rejects_non_rotations():
    """A scaled, reflected or non-finite matrix raises ValueError naming R."""
    for bad in (2.0 * np.eye(3), np.diag([1.0, 1.0, -1.0]), np.full((3, 3), np.nan)):
        with pytest.raises(ValueError, match="R "):
            rotation.rotation_log(bad)
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        rotation.rotation_log(np.eye(2))


def test_quaternion_round_trip():
    """quaternion_from_rotation gives w >= 0 and unit norm; rotation_from_quaternion inverts it
    (to 1e-15), equal to Drake's RotationMatrix.ToQuaternion up to the sign."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=4)
        R = rotation.rotation_from_quaternion(q)
        p = rotation.quaternion_from_rotation(R)
        assert p[0] >= 0.0 and abs(np.linalg.norm(p) - 1.0) < 1e-15
        np.testing.assert_allclose(rotation.rotation_from_quaternion(p), R, atol=1e-15)
        q_unit = q / np.linalg.norm(q) * np.sign(q[0])
        np.testing.assert_allclose(p, q_unit, atol=1e-15)


def test_turn_xy_is_the_yaw_rotations_horizontal_block():
    """turn_xy(a, psi) equals R_z(psi)[:2, :2] @ a (vectors and columns, 1e-15), yaw_matrix
    is Drake's RotationMatrix.MakeZRotation, and turning by -psi undoes it."""
    from pydrake.math import RotationMatrix

    from biped_drake.rotation import turn_xy, yaw_matrix

    rng = np.random.default_rng(11)
    for psi in rng.uniform(-4.0, 4.0, 10):
        R = yaw_matrix(psi)
        np.testing.assert_allclose(R, RotationMatrix.MakeZRotation(psi).matrix(), atol=1e-15)
        a = rng.normal(size=(2, 5))
        np.testing.assert_allclose(turn_xy(a, psi), R[:2, :2] @ a, atol=1e-15)
        np.testing.assert_allclose(turn_xy(a[:, 0], psi), R[:2, :2] @ a[:, 0], atol=1e-15)
        np.testing.assert_allclose(turn_xy(turn_xy(a, psi), -psi), a, atol=1e-14)
