"""Forward kinematics, the Jacobian (recursive vector form) and task-space errors.

A hand state is a `Pose` (position, rotation matrix) in the base frame.  The
task vector of a planar arm is x = (X, Z, P); of a spatial arm, the position
and a rotation vector.  Task errors and Jacobian rows use the same components,
so J dq approximates the task error of a small joint step dq (eq. 2).
"""

from typing import NamedTuple

import numpy as np

from krpm_ros.core.arm import PLANAR, Arm
from krpm_ros.core.kernels import AXES, ORIGINS, ROWS, TIP, as_floats, compiled
from krpm_ros.core.rotations import axis_angle_matrix, rotation_vector


class Pose(NamedTuple):
    """Hand position (3,) in m and rotation (3, 3), both in the base frame."""

    position: np.ndarray
    rotation: np.ndarray


@compiled
def mul3_kernel(A, B, out):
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
        mul3_kernel(R, T, fixed)
        mul3_kernel(fixed, axis_angle_matrix(axes[i], q[i]), R)
        rotations[i], points[i] = R, p
    return rotations, points


@compiled
def pose_and_jacobian_kernel(arm: tuple, q: np.ndarray) -> tuple:
    """pose_and_jacobian (eqs. 1-2) for other kernels.

    Args:
        arm: the arm's layout (Arm.layout).
        q: (n,) joint angles, rad.

    Returns:
        (position (3,), rotation (3, 3), J (m, n)).
    """
    return pose_and_jacobian_arrays(arm[ORIGINS], arm[AXES], arm[TIP], arm[ROWS], q)


@compiled
def pose_and_jacobian_arrays(origins, axes, tip, rows, q):
    """pose_and_jacobian_kernel of the arm's arrays, each an argument: for Python's calls too (the servo's every
    period), as numba's dispatcher types positional arrays faster than a tuple of them."""
    rotations, points = _joint_frames(origins, axes, q)
    R = rotations[-1]
    position = points[-1] + R[:, 0] * tip[0, 3] + R[:, 1] * tip[1, 3] + R[:, 2] * tip[2, 3]
    rotation = np.empty((3, 3))
    mul3_kernel(R, tip, rotation)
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


def joint_positions(arm: Arm, q: np.ndarray) -> np.ndarray:
    """The points of the chain, for drawing the arm.

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.

    Returns:
        (n + 1, 3): the point on each joint axis, then the hand, in the base frame (m).
    """
    rotations, points = _joint_frames(arm.origins, arm.axes, *as_floats(q))
    return np.vstack([points, points[-1] + rotations[-1] @ arm.tip[:3, 3]])


def chain_frames(arm: Arm, q: np.ndarray) -> tuple:
    """The frames of the chain (Arm.frames) at joint angles q, in the base frame: the base, the link
    each joint moves (its frame after the joint's motion, eq. 1's product of transforms up to it), the tip.

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.

    Returns:
        (rotations (n + 2, 3, 3), origins (n + 2, 3) in m), in the order of arm.frames.
    """
    return chain_frames_kernel(arm.origins, arm.axes, arm.tip, *as_floats(q))


@compiled
def chain_frames_kernel(origins, axes, tip, q):
    """chain_frames, compiled (for kernels that start from the joint angles)."""
    n = len(q)
    rotations, origins_out = np.empty((n + 2, 3, 3)), np.zeros((n + 2, 3))
    rotations[0] = np.eye(3)
    rotations[1:n + 1], origins_out[1:n + 1] = _joint_frames(origins, axes, q)
    R = rotations[n]
    mul3_kernel(R, tip, rotations[n + 1])
    for r in range(3):
        origins_out[n + 1, r] = origins_out[n, r] + R[r, 0] * tip[0, 3] + R[r, 1] * tip[1, 3] + R[r, 2] * tip[2, 3]
    return rotations, origins_out


def forward_kinematics(arm: Arm, q: np.ndarray) -> Pose:
    """The hand pose for joint angles q (eq. 1, x = f(theta)).

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.

    Returns:
        The hand Pose in the base frame.

    Example: Figure 4's start (90, 0, -90, 0) deg of the paper's arm (unit links)
    puts the hand at X = 2, Z = -2 with pitch P = 0.

    >>> from krpm_ros.core.arm import planar_arm
    >>> arm = planar_arm([1.0] * 4, [-np.pi] * 4, [np.pi] * 4, [1.0] * 4, [0.0] * 4)
    >>> hand = forward_kinematics(arm, np.radians([90.0, 0.0, -90.0, 0.0]))
    >>> print(np.round(task_vector(arm, hand), 12) + 0.0)
    [ 2. -2.  0.]
    """
    return pose_and_jacobian(arm, q)[0]


def jacobian(arm: Arm, q: np.ndarray) -> np.ndarray:
    """The task Jacobian J (m x n) of eq. 2, dx = J dtheta, by the recursive vector form.

    For revolute joint i with unit axis z_i through the point p_i (world
    frame), column i is [z_i x (p_hand - p_i); z_i]; the rows of the task
    space are kept (planar: X, Z and pitch).

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.

    Returns:
        J, (m, n).

    Example: the paper's arm stretched out along X; joint k moves the hand in -Z by
    its distance 4 - (k - 1) to the hand, and every joint turns the pitch.

    >>> from krpm_ros.core.arm import planar_arm
    >>> arm = planar_arm([1.0] * 4, [-np.pi] * 4, [np.pi] * 4, [1.0] * 4, [0.0] * 4)
    >>> print(jacobian(arm, np.zeros(4)) + 0.0)
    [[ 0.  0.  0.  0.]
     [-4. -3. -2. -1.]
     [ 1.  1.  1.  1.]]
    """
    return pose_and_jacobian(arm, q)[1]


def pose_and_jacobian(arm: Arm, q: np.ndarray) -> tuple:
    """Hand pose and task Jacobian at q, from one pass down the chain (eqs. 1-2).

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.

    Returns:
        (Pose, J): as forward_kinematics and jacobian.
    """
    position, rotation, J = pose_and_jacobian_arrays(arm.origins, arm.axes, arm.tip, arm.rows, *as_floats(q))
    return Pose(position, rotation), J


def task_vector(arm: Arm, pose: Pose) -> np.ndarray:
    """The task coordinates x of a pose (eq. 1).

    Args:
        arm: the arm (its kind selects the coordinates).
        pose: a hand pose in the base frame.

    Returns:
        (m,): planar (X, Z, P); spatial (x, y, z, rotation vector).
    """
    if arm.kind == PLANAR:
        R = pose.rotation
        return np.array([pose.position[0], pose.position[2], np.arctan2(-R[2, 0], R[0, 0])])
    return np.concatenate([pose.position, rotation_vector(pose.rotation)])


@compiled
def task_error_kernel(position: np.ndarray, rotation: np.ndarray, target_position: np.ndarray,
                      target_rotation: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """task_error from hand (position, rotation) to the target, for the task rows `rows` (Arm.rows)."""
    dx = np.empty(6)
    dx[:3] = target_position - position
    difference = np.empty((3, 3))
    mul3_kernel(target_rotation, rotation.T, difference)
    dx[3:] = rotation_vector(difference)
    return dx[rows]


def task_error(arm: Arm, current: Pose, target: Pose) -> np.ndarray:
    """The task displacement from pose `current` to pose `target` (Delta x of eq. 12).

    Translation is the position difference; rotation is the rotation vector of
    R_target R_current^T (in the base frame, the frame of the Jacobian's
    angular rows), which for a planar arm is the pitch difference wrapped to
    (-pi, pi].

    Args:
        arm: the arm (its task rows).
        current, target: hand poses in the base frame.

    Returns:
        Delta x, (m,), in the components of the Jacobian's rows.
    """
    return task_error_kernel(*as_floats(*current, *target), arm.rows)


@compiled
def _norm(x):
    return np.sqrt((x * x).sum())  # np.linalg.norm needs SciPy's BLAS under numba


@compiled
def part_norms_kernel(dx: np.ndarray, k: int) -> tuple:
    """part_norms of dx whose first k components are translation (Arm.translation_dim)."""
    return _norm(dx[:k]), _norm(dx[k:])


@compiled
def clamp_parts_kernel(dx: np.ndarray, k: int, linear: float, angular: float) -> np.ndarray:
    """clamp_parts of dx whose first k components are translation (Arm.translation_dim)."""
    out = dx.copy()
    for part, limit in ((out[:k], linear), (out[k:], angular)):
        norm = _norm(part)
        if norm > limit:
            part *= limit / norm
    return out


def hand_errors(arm: Arm, current: Pose, target: Pose) -> tuple:
    """The distance and rotation angle from pose `current` to pose `target`: the lengths of
    the parts of their task error (eq. 12).

    Args:
        arm: the arm.
        current, target: hand poses in the base frame.

    Returns:
        (distance m, angle rad).
    """
    return part_norms(arm, task_error(arm, current, target))


def part_norms(arm: Arm, dx: np.ndarray) -> tuple:
    """The lengths of the translational and rotational parts of a task vector.

    Args:
        arm: the arm (planar: the first 2 components are translation, spatial: 3).
        dx: (m,) task vector.

    Returns:
        (translation norm m, rotation norm rad).
    """
    return part_norms_kernel(*as_floats(dx), arm.translation_dim)


def clamp_parts(arm: Arm, dx: np.ndarray, linear: float, angular: float) -> np.ndarray:
    """The task vector dx with each part cut to a length, keeping its direction (eq. 13's step
    lengths, the hand speed limits).

    Args:
        arm: the arm.
        dx: (m,) task vector.
        linear: largest norm of the translational part (m, or m/s).
        angular: largest norm of the rotational part (rad, or rad/s).

    Returns:
        (m,) the clamped copy of dx.
    """
    # (not as_floats: the servo calls this every period)
    return clamp_parts_kernel(np.ascontiguousarray(dx, dtype=float), arm.translation_dim, float(linear), float(angular))


def planar_pose(X: float, Z: float, P: float) -> Pose:
    """The pose of a planar hand state (X, Z, P).

    Args:
        X, Z: hand position in the X-Z plane, m.
        P: pitch, rad (rotation about +Y).

    Returns:
        The Pose: position (X, 0, Z), rotation P about +Y.
    """
    c, s = np.cos(P), np.sin(P)
    return Pose(np.array([X, 0.0, Z]), np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]))
