"""Forward kinematics, the Jacobian (recursive vector form) and task-space errors.

A hand state is a `Pose` (position, rotation matrix) in the base frame.  The
task vector of a planar arm is x = (X, Z, P); of a spatial arm, the position
and a rotation vector.  Task errors and Jacobian rows use the same components,
so J dq approximates the task error of a small joint step dq (eq. 2).
"""

from typing import NamedTuple

import numpy as np

from krpm_ros.arm import PLANAR
from krpm_ros.rotations import rotation_vector


class Pose(NamedTuple):
    """Hand position (3,) in m and rotation (3, 3), both in the base frame."""

    position: np.ndarray
    rotation: np.ndarray


def _skew_powers(axes):
    K = np.zeros((len(axes), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axes[:, 2], axes[:, 1], -axes[:, 0]
    K -= K.transpose(0, 2, 1)
    return K, K @ K


def _joint_frames(arm, q):
    """World rotation of each joint after its motion, and the point on each axis."""
    K, K2 = _skew_powers(arm.axes)  # small; cached per arm would save ~1 us
    s, c = np.sin(q), np.cos(q)
    motion = np.eye(3) + s[:, None, None] * K + (1.0 - c)[:, None, None] * K2  # Rodrigues
    local = arm.origins[:, :3, :3] @ motion
    rotations = np.empty((arm.n, 3, 3))
    points = np.empty((arm.n, 3))
    R, p = np.eye(3), np.zeros(3)
    for i in range(arm.n):
        p = p + R @ arm.origins[i, :3, 3]
        R = R @ local[i]
        rotations[i], points[i] = R, p
    return rotations, points


def joint_positions(arm, q):
    """The points (n + 1, 3) of the chain: each joint axis point, then the hand (for drawing the arm)."""
    rotations, points = _joint_frames(arm, np.asarray(q, dtype=float))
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
    q = np.asarray(q, dtype=float)
    rotations, points = _joint_frames(arm, q)
    R_last = rotations[-1]
    hand = Pose(points[-1] + R_last @ arm.tip[:3, 3], R_last @ arm.tip[:3, :3])
    z = np.einsum('nij,nj->ni', rotations, arm.axes)
    J6 = np.concatenate([np.cross(z, hand.position - points), z], axis=1).T
    return hand, J6[list(arm.task_rows)]


def task_vector(arm, pose):
    """The task coordinates of a pose: planar (X, Z, P); spatial (x, y, z, rotation vector)."""
    if arm.kind == PLANAR:
        R = pose.rotation
        return np.array([pose.position[0], pose.position[2], np.arctan2(-R[2, 0], R[0, 0])])
    return np.concatenate([pose.position, rotation_vector(pose.rotation)])


def task_error(arm, current, target):
    """The task displacement from pose `current` to pose `target` (Delta x of eq. 12).

    Translation is the position difference; rotation is the rotation vector of
    R_target R_current^T (in the base frame, the frame of the Jacobian's
    angular rows), which for a planar arm is the pitch difference wrapped to
    (-pi, pi].
    """
    dp = target.position - current.position
    dr = rotation_vector(target.rotation @ current.rotation.T)
    return np.concatenate([dp, dr])[list(arm.task_rows)]


def split_task(arm, dx):
    """The translational and rotational parts of a task vector."""
    k = 2 if arm.kind == PLANAR else 3
    return dx[:k], dx[k:]


def part_norms(arm, dx):
    """The lengths (m, rad) of the translational and rotational parts of a task vector."""
    return tuple(float(np.linalg.norm(part)) for part in split_task(arm, dx))


def clamp_parts(arm, dx, linear, angular):
    """The task vector dx with its translational part cut to norm `linear` and its rotational
    part to norm `angular`, each keeping its direction (step lengths, hand speed limits)."""
    parts = []
    for part, limit in zip(split_task(arm, dx), (linear, angular)):
        norm = np.linalg.norm(part)
        parts.append(part * (limit / norm) if norm > limit else part)
    return np.concatenate(parts)


def planar_pose(X, Z, P):
    """The pose of a planar hand state (X, Z, P): position (X, 0, Z), rotation P about +Y."""
    c, s = np.cos(P), np.sin(P)
    return Pose(np.array([X, 0.0, Z]), np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))
