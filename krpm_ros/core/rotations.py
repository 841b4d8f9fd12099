"""Rotation helpers: URDF rpy, axis-angle, rotation vectors, quaternions.

Quaternions are (x, y, z, w), the order of geometry_msgs/Quaternion.  The two
used on every RRL step (axis-angle, rotation vector) are compiled with numba;
they take and return float arrays.
"""

import numpy as np

from krpm_ros.core.kernels import as_floats, compiled


def rpy_matrix(rpy):
    """Rotation of a URDF origin: fixed-axis roll, pitch, yaw, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


@compiled
def axis_angle_matrix(axis, angle):
    """Rotation by `angle` about the unit vector `axis` (3,) (Rodrigues)."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * t, x * y * t - z * s, x * z * t + y * s
    R[1, 0], R[1, 1], R[1, 2] = y * x * t + z * s, c + y * y * t, y * z * t - x * s
    R[2, 0], R[2, 1], R[2, 2] = z * x * t - y * s, z * y * t + x * s, c + z * z * t
    return R


@compiled
def rotation_vector(R):
    """The rotation vector (axis * angle, angle in [0, pi]) of the rotation matrix R (3, 3)."""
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


def quaternion_matrix(q):
    """Rotation matrix of the quaternion (x, y, z, w); it need not be unit length."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_quaternion(R):
    """Unit quaternion (x, y, z, w), w >= 0, of the rotation matrix R."""
    rv = rotation_vector(*as_floats(R))
    angle = np.linalg.norm(rv)
    if angle < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    xyz = np.sin(angle / 2.0) * rv / angle
    return np.array([xyz[0], xyz[1], xyz[2], np.cos(angle / 2.0)])


def matrix_quaternions(R):
    """Unit quaternions (k, 4) as (x, y, z, w), w >= 0, of k rotation matrices (k, 3, 3) at once.

    Shepperd's method, vectorised: each row from the largest of the trace and the diagonal,
    so never a division by a small number.  Equal to matrix_quaternion row by row (a move_to
    response's hand path has s + 1 rotations: a few numpy calls instead of s + 1 of them).
    """
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    d = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    anti = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1)  # 4 w (x, y, z)
    sym = {(0, 1): R[:, 0, 1] + R[:, 1, 0], (0, 2): R[:, 0, 2] + R[:, 2, 0], (1, 2): R[:, 1, 2] + R[:, 2, 1]}
    trace = d.sum(axis=1)
    pick = np.argmax(np.column_stack([trace, d]), axis=1)  # 0: w largest, 1..3: x, y, z largest
    q = np.empty((len(R), 4))
    k = pick == 0
    s = 2.0 * np.sqrt(1.0 + trace[k])  # 4 w
    q[k, 3] = 0.25 * s
    q[k, :3] = anti[k] / s[:, None]
    for i in range(3):
        k = pick == i + 1
        s = 2.0 * np.sqrt(np.maximum(1.0 + 2.0 * d[k, i] - trace[k], 1e-300))  # 4 |q_i|
        q[k, i] = 0.25 * s
        q[k, 3] = anti[k, i] / s
        for j in range(3):
            if j != i:
                q[k, j] = sym[(min(i, j), max(i, j))][k] / s
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q
