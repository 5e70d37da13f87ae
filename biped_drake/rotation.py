"""Rotations: skew matrices, cross products, Rodrigues' formula (Eq 49), the log map of SO(3).

One home for the rotation arithmetic of the package (floor 2: it imports only numpy, math,
Drake's math and `biped_drake._jit`):

- `skew`, `cross`: [a x] and a x b over the last axis of numpy arrays;
- `axis_angle_rotations`, `rodrigues`: Rot(axis, angle) and T(w) = exp([w x]) (Eq 49);
- `rotation_log` (validated) and `rotation_log_into` (its compiled kernel): the rotation
  vector theta * axis of R, accurate over the whole range including theta -> 0 and
  theta -> pi (the axis comes from sin(theta) * axis for theta < pi/2, from the symmetric
  part R + R^T for larger angles; tested against Drake's `RotationMatrix.ToAngleAxis`);
- `is_rotation` (kernel) and `check_rotation`: orthonormal with det +1 to a tolerance;
- `quaternion_from_rotation`, `rotation_from_quaternion`: [w x y z] conversions through
  Drake's `RotationMatrix` / `Quaternion` (w >= 0).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix

from biped_drake._jit import kernel

__all__ = [
    "ROTATION_TOL",
    "axis_angle_rotations",
    "check_rotation",
    "cross",
    "is_rotation",
    "quaternion_from_rotation",
    "rodrigues",
    "rotation_from_quaternion",
    "rotation_log",
    "rotation_log_into",
    "skew",
    "turn_xy",
    "yaw_matrix",
]

ROTATION_TOL = 1e-6  # max |R^T R - I| accepted as a rotation matrix (float32-ish inputs)


def yaw_matrix(psi: float) -> np.ndarray:
    """Return R_z(psi) (3, 3): a rotation by psi [rad] about z."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def turn_xy(a, psi: float) -> np.ndarray:
    """Return the horizontal vectors a (2,) or (2, n) (rows x, y) turned by psi [rad] about z:
    R_z(psi)'s upper block times a (psi < 0 turns W coordinates into a frame at -psi)."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([c * a[0] - s * a[1], s * a[0] + c * a[1]])


def skew(a: np.ndarray) -> np.ndarray:
    """Return [a x], the cross-product matrices of a (..., 3) -> (..., 3, 3)."""
    a = np.asarray(a, dtype=float)
    out = np.zeros(a.shape[:-1] + (3, 3))
    out[..., 0, 1] = -a[..., 2]
    out[..., 0, 2] = a[..., 1]
    out[..., 1, 0] = a[..., 2]
    out[..., 1, 2] = -a[..., 0]
    out[..., 2, 0] = -a[..., 1]
    out[..., 2, 1] = a[..., 0]
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return a x b over the last axis (..., 3); several times faster than np.cross here."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def axis_angle_rotations(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Return rotation matrices (n,3,3) about unit axes (n,3) by angles (n,) [rad] (Rodrigues)."""
    c = np.cos(angles)[:, None, None]
    s = np.sin(angles)[:, None, None]
    aaT = axes[:, :, None] * axes[:, None, :]
    return c * np.eye(3) + s * skew(axes) + (1.0 - c) * aaT


def rodrigues(w: np.ndarray) -> np.ndarray:
    """Return T(w) = exp([w x]) (3,3), the rotation by |w| [rad] about w (Eq 49)."""
    w = np.asarray(w, dtype=float)
    psi = float(np.sqrt(w @ w))
    if psi < 1e-300:
        return np.eye(3)
    r = w / psi
    return axis_angle_rotations(r[None, :], np.array([psi]))[0]


@kernel
def is_rotation(R, tol) -> bool:  # pragma: no cover - compiled
    """Return True if R (3, 3) is finite, |R^T R - I| <= tol entrywise and det R > 0."""
    for i in range(3):
        for j in range(3):
            if not math.isfinite(R[i, j]):
                return False
    for i in range(3):
        for j in range(3):
            e = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            if i == j:
                e -= 1.0
            if abs(e) > tol:
                return False
    c0 = R[1, 0] * R[2, 1] - R[2, 0] * R[1, 1]  # (R[:, 0] x R[:, 1]) . R[:, 2]
    c1 = R[2, 0] * R[0, 1] - R[0, 0] * R[2, 1]
    c2 = R[0, 0] * R[1, 1] - R[1, 0] * R[0, 1]
    return c0 * R[0, 2] + c1 * R[1, 2] + c2 * R[2, 2] >= 0.0


def check_rotation(name: str, value, tol: float = ROTATION_TOL) -> np.ndarray:
    """Return value as a (3, 3) float rotation matrix, or raise ValueError naming it."""
    R = np.asarray(value, dtype=float)
    if R.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {R.shape}")
    if not is_rotation(np.ascontiguousarray(R), tol):
        if not np.all(np.isfinite(R)):
            raise ValueError(f"{name} must be finite, got {R.tolist()}")
        err = float(np.abs(R.T @ R - np.eye(3)).max())
        raise ValueError(
            f"{name} is not a rotation matrix (|R^T R - I| = {err:.2e}, det = "
            f"{np.linalg.det(R):.6g})"
        )
    return R


@kernel
def rotation_log_into(R, out) -> None:  # pragma: no cover - compiled
    """Write the rotation vector theta * axis (3,) [rad] of the rotation R (3, 3) into out.

    No input check (callers pass rotations). For theta < pi/2 from w = sin(theta) * axis
    (the skew part) and theta = atan2(|w|, cos theta), well conditioned there; for larger
    angles the axis from the symmetric part R_sym = c I + (1 - c) a a^T (its largest
    diagonal column), its sign from w: accurate to rounding up to theta = pi.
    """
    w0 = 0.5 * (R[2, 1] - R[1, 2])  # sin(theta) * axis
    w1 = 0.5 * (R[0, 2] - R[2, 0])
    w2 = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = math.atan2(s, min(max(c, -1.0), 1.0))
    if c > 0.0:  # theta < pi/2: theta / sin(theta) is well conditioned
        k = theta / s if s > 1e-300 else 1.0
        out[0], out[1], out[2] = w0 * k, w1 * k, w2 * k
        return
    # theta >= pi/2: axis from the symmetric part, R_sym = c I + (1 - c) a a^T, sign from w.
    k = 0
    for i in range(1, 3):
        if R[i, i] > R[k, k]:  # argmax of diag(S), S = R_sym - c I (same order as R's diagonal)
            k = i
    d = math.sqrt((R[k, k] - c) * (1.0 - c))
    for i in range(3):
        out[i] = (0.5 * (R[i, k] + R[k, i]) - (c if i == k else 0.0)) / d
    n = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    sign = 1.0 if out[0] * w0 + out[1] * w1 + out[2] * w2 >= 0.0 else -1.0
    for i in range(3):
        out[i] = sign * theta * (out[i] / n)


def rotation_log(R) -> np.ndarray:
    """Return the rotation vector theta * axis (3,) [rad] of a rotation matrix (log map, SO(3))."""
    R = np.ascontiguousarray(check_rotation("R", R))
    out = np.empty(3)
    rotation_log_into(R, out)
    return out


def quaternion_from_rotation(R) -> np.ndarray:
    """Return the unit quaternion [w, x, y, z] (w >= 0) of a rotation matrix (Drake's)."""
    R = np.asarray(R, dtype=float)
    # Drake checks orthonormality to ~128 eps; the callers' tolerance is ROTATION_TOL, so
    # the nearest rotation (a projection that changes a valid R only by rounding) is used.
    q = RotationMatrix.ProjectToRotationMatrix(R).ToQuaternion().wxyz()
    return -q if q[0] < 0.0 else q


def rotation_from_quaternion(q) -> np.ndarray:
    """Return the rotation matrix (3, 3) of a quaternion [w, x, y, z] (normalized first)."""
    q = np.asarray(q, dtype=float)
    return RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()
