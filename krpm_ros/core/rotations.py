"""Rotation helpers: URDF rpy, axis-angle, rotation vectors, quaternions.

Quaternions are (x, y, z, w), the order of geometry_msgs/Quaternion.  The two
used on every RRL step (axis-angle, rotation vector) and the quaternion of a
matrix (every pose a node publishes) are compiled with numba; the compiled
ones take and return float arrays.
"""

from typing import Sequence

import numpy as np

from krpm_ros.core.kernels import as_floats, compiled


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """Rotation of a URDF origin: fixed-axis roll, pitch, yaw, R = Rz(yaw) Ry(pitch) Rx(roll).

    Args:
        rpy: (roll, pitch, yaw), rad.

    Returns:
        (3, 3) rotation matrix.
    """
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


@compiled
def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation by `angle` about a unit axis (Rodrigues): R = I + sin(a) K + (1 - cos(a)) K^2, K = [axis]x.

    Args:
        axis: (3,) unit vector, float.
        angle: rad.

    Returns:
        (3, 3) rotation matrix.
    """
    x, y, z = axis[0], axis[1], axis[2]
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    R[1, 0], R[1, 1], R[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    R[2, 0], R[2, 1], R[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t
    return R


@compiled
def rotation_vector(R: np.ndarray) -> np.ndarray:
    """The rotation vector (the log map) of a rotation matrix.

    Args:
        R: (3, 3) rotation matrix, float.

    Returns:
        (3,) axis * angle, angle in [0, pi].
    """
    cos_angle = min(max((R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0, -1.0), 1.0)
    angle = np.arccos(cos_angle)
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-6:
        return 0.5 * skew  # sin(angle) ~ angle: the first-order log map
    if np.pi - angle > 1e-6:
        return angle / (2.0 * np.sin(angle)) * skew
    # Near pi the skew part vanishes: R ~ 2 a a^T - I gives the axis, the skew part its sign.
    B = (R + np.eye(3)) / 2.0
    k = np.argmax(np.diag(B))
    axis = B[:, k] / np.sqrt(B[k, k])
    sign = 1.0 if axis[0] * skew[0] + axis[1] * skew[1] + axis[2] * skew[2] >= 0 else -1.0
    return angle * sign * axis


def quaternion_matrix(q: Sequence[float]) -> np.ndarray:
    """Rotation matrix of a quaternion.

    Args:
        q: (x, y, z, w); it need not be unit length.

    Returns:
        (3, 3) rotation matrix.
    """
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


@compiled
def _shepperd_quaternion(R):
    """The unit quaternion (x, y, z, w), w >= 0, of R (3, 3) by Shepperd's method: from the largest of
    4 w^2 and 4 q_i^2 (= 1 + trace, 1 + 2 R_ii - trace), so never a division by a small number."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)
    if trace >= R[0, 0] and trace >= R[1, 1] and trace >= R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + trace)  # 4 w
        q[3] = 0.25 * s
        q[0], q[1], q[2] = (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    else:
        i = 0 if R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2] else (1 if R[1, 1] >= R[2, 2] else 2)
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + 2.0 * R[i, i] - trace, 1e-300))  # 4 |q_i|
        q[i] = 0.25 * s
        q[3] = (R[k, j] - R[j, k]) / s
        q[j], q[k] = (R[i, j] + R[j, i]) / s, (R[i, k] + R[k, i]) / s
    q /= np.sqrt((q * q).sum())
    return -q if q[3] < 0.0 else q


@compiled
def _shepperd_quaternions(R):
    quaternions = np.empty((len(R), 4))
    for i in range(len(R)):
        quaternions[i] = _shepperd_quaternion(R[i])
    return quaternions


def matrix_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion of a rotation matrix (Shepperd's method).

    Args:
        R: (3, 3) rotation matrix.

    Returns:
        (4,) (x, y, z, w), w >= 0.

    Example: a quarter turn about +Y.

    >>> print(np.round(matrix_quaternion(axis_angle_matrix(np.array([0.0, 1.0, 0.0]), np.pi / 2)), 6) + 0.0)
    [0.       0.707107 0.       0.707107]
    """
    return _shepperd_quaternion(*as_floats(R))


def matrix_quaternions(R: np.ndarray) -> np.ndarray:
    """matrix_quaternion of k rotation matrices at once, in one compiled call (a move_to
    response's hand path has s + 1).

    Args:
        R: (k, 3, 3) rotation matrices.

    Returns:
        (k, 4) unit quaternions (x, y, z, w), w >= 0.
    """
    return _shepperd_quaternions(as_floats(R)[0].reshape(-1, 3, 3))
