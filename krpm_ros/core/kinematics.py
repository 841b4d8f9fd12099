"""Forward kinematics, the Jacobian (recursive vector form) and task-space errors.

A hand state is a `Pose` (position, rotation matrix) in the base frame.  The
task vector of a planar arm is x = (X, Z, P); of a spatial arm, the position
and a rotation vector.  Task errors and Jacobian rows use the same components,
so J dq approximates the task error of a small joint step dq (eq. 2).
"""

from typing import NamedTuple

import numpy as np

from krpm_ros.core.arm import PLANAR
from krpm_ros.core.kernels import AXES, ORIGINS, ROWS, TIP, TRANSLATION_DIM, as_floats, compiled
from krpm_ros.core.rotations import axis_angle_matrix, rotation_vector


class Pose(NamedTuple):
    """Hand position (3,) in m and rotation (3, 3), both in the base frame."""

    position: np.ndarray
    rotation: np.ndarray


@compiled
def _mul3(A, B, out):
    """out = A @ B for 3x3 blocks, as loops: numba's @ goes through BLAS, slow at this size."""
    for r in range(3):
        for c in range(3):
            out[r, c] = A[r, 0] * B[0, c] + A[r, 1] * B[1, c] + A[r, 2] * B[2, c]


@compiled
def _joint_frames(origins, axes, q):
    """World rotation of each joint after its motion, and the point on each axis."""
    n = len(q)
    rotations = np.empty((n, 3, 3))
    points = np.empty((n, 3))
    R, p, fixed = np.eye(3), np.zeros(3), np.empty((3, 3))
    for i in range(n):
        T = origins[i]
        for r in range(3):
            p[r] += R[r, 0] * T[0, 3] + R[r, 1] * T[1, 3] + R[r, 2] * T[2, 3]
        _mul3(R, T, fixed)
        _mul3(fixed, axis_angle_matrix(axes[i], q[i]), R)
        rotations[i], points[i] = R, p
    return rotations, points


@compiled
def pose_and_jacobian_kernel(arm, q):
    """Hand position, rotation and the task rows of [z_i x (p_hand - p_i); z_i] (eqs. 1-2) of the
    arm layout `arm` (Arm.layout) at q."""
    axes, tip, rows = arm[AXES], arm[TIP], arm[ROWS]
    rotations, points = _joint_frames(arm[ORIGINS], axes, q)
    R = rotations[-1]
    position = points[-1] + R[:, 0] * tip[0, 3] + R[:, 1] * tip[1, 3] + R[:, 2] * tip[2, 3]
    rotation = np.empty((3, 3))
    _mul3(R, tip, rotation)
    J = np.empty((len(rows), len(q)))
    for i in range(len(q)):
        a, R, p = axes[i], rotations[i], points[i]
        z0, z1, z2 = (R[0, 0] * a[0] + R[0, 1] * a[1] + R[0, 2] * a[2], R[1, 0] * a[0] + R[1, 1] * a[1] + R[1, 2] * a[2],
                      R[2, 0] * a[0] + R[2, 1] * a[1] + R[2, 2] * a[2])
        d0, d1, d2 = position[0] - p[0], position[1] - p[1], position[2] - p[2]
        column = (z1 * d2 - z2 * d1, z2 * d0 - z0 * d2, z0 * d1 - z1 * d0, z0, z1, z2)
        for r in range(len(rows)):
            J[r, i] = column[rows[r]]
    return position, rotation, J


def joint_positions(arm, q):
    """The points (n + 1, 3) of the chain: each joint axis point, then the hand (for drawing the arm)."""
    rotations, points = _joint_frames(arm.origins, arm.axes, *as_floats(q))
    return np.vstack([points, points[-1] + rotations[-1] @ arm.tip[:3, 3]])


def forward_kinematics(arm, q):
    """The hand pose for joint angles q (eq. 1, x = f(theta))."""
    return pose_and_jacobian(arm, q)[0]


def jacobian(arm, q):
    """The task Jacobian J (m x n) of eq. 2, by the recursive vector form.

    For revolute joint i with unit axis z_i through the point p_i (world
    frame), column i is [z_i x (p_hand - p_i); z_i]; the rows of the task
    space are kept (planar: X, Z and pitch).
    """
    return pose_and_jacobian(arm, q)[1]


def pose_and_jacobian(arm, q):
    """Hand pose and task Jacobian at q, from one pass down the chain (eqs. 1-2)."""
    position, rotation, J = pose_and_jacobian_kernel(arm.layout, *as_floats(q))
    return Pose(position, rotation), J


def task_vector(arm, pose):
    """The task coordinates of a pose: planar (X, Z, P); spatial (x, y, z, rotation vector)."""
    if arm.kind == PLANAR:
        R = pose.rotation
        return np.array([pose.position[0], pose.position[2], np.arctan2(-R[2, 0], R[0, 0])])
    return np.concatenate([pose.position, rotation_vector(pose.rotation)])


@compiled
def task_error_kernel(arm, position, rotation, target_position, target_rotation):
    """The task error of task_error from hand (position, rotation) to the target, for the arm layout `arm`."""
    dx = np.empty(6)
    dx[:3] = target_position - position
    difference = np.empty((3, 3))
    _mul3(target_rotation, rotation.T, difference)
    dx[3:] = rotation_vector(difference)
    return dx[arm[ROWS]]


def task_error(arm, current, target):
    """The task displacement from pose `current` to pose `target` (Delta x of eq. 12).

    Translation is the position difference; rotation is the rotation vector of
    R_target R_current^T (in the base frame, the frame of the Jacobian's
    angular rows), which for a planar arm is the pitch difference wrapped to
    (-pi, pi].
    """
    return task_error_kernel(arm.layout, *as_floats(*current, *target))


@compiled
def _norm(x):
    return np.sqrt((x * x).sum())  # np.linalg.norm needs SciPy's BLAS under numba


@compiled
def part_norms_kernel(arm, dx):
    """part_norms for the arm layout `arm`."""
    k = arm[TRANSLATION_DIM]
    return _norm(dx[:k]), _norm(dx[k:])


@compiled
def clamp_parts_kernel(arm, dx, linear, angular):
    """clamp_parts for the arm layout `arm`."""
    k = arm[TRANSLATION_DIM]
    out = dx.copy()
    for part, limit in ((out[:k], linear), (out[k:], angular)):
        norm = _norm(part)
        if norm > limit:
            part *= limit / norm
    return out


def hand_errors(arm, current, target):
    """The distance (m) and rotation angle (rad) from pose `current` to pose `target`:
    the lengths of the parts of their task error (eq. 12)."""
    return part_norms(arm, task_error(arm, current, target))


def part_norms(arm, dx):
    """The lengths (m, rad) of the translational and rotational parts of a task vector
    (the first 2 planar / 3 spatial components, then the rest)."""
    return part_norms_kernel(arm.layout, *as_floats(dx))


def clamp_parts(arm, dx, linear, angular):
    """The task vector dx with its translational part cut to norm `linear` and its rotational
    part to norm `angular`, each keeping its direction (step lengths, hand speed limits)."""
    return clamp_parts_kernel(arm.layout, *as_floats(dx), float(linear), float(angular))


def planar_pose(X, Z, P):
    """The pose of a planar hand state (X, Z, P): position (X, 0, Z), rotation P about +Y."""
    c, s = np.cos(P), np.sin(P)
    return Pose(np.array([X, 0.0, Z]), np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))
