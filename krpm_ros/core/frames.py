"""Commands in a frame of the arm's own chain, expressed in the base frame.

There is no tf2 in the wheels, but the node knows every frame of its chain (Arm.frames: the base,
the link each joint moves, the tip) from its own forward kinematics (kinematics.chain_frames), as
MoveIt Servo transforms a command from its frame into the planning frame before solving.  A twist
in a moving frame (the tool) is transformed at the joint angles of each period, so it turns with
the tool; a pose at the joint angles when it arrives.
"""

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.kinematics import Pose, chain_frames

BASE = 0  # the index of the base frame in Arm.frames


def frame_index(arm: Arm, frame_id: str) -> tuple[int | None, str | None]:
    """The index in arm.frames of a header's frame_id ('' is the base frame).

    Args:
        arm: the arm.
        frame_id: the frame a command is expressed in.
    Returns:
        (index, None), or (None, why it is refused: the frames accepted).
    """
    if frame_id in ('', arm.base_frame):
        return BASE, None
    if frame_id in arm.frames:
        return arm.frames.index(frame_id), None
    return None, (f"frame '{frame_id}' is not a frame of the arm's chain (no tf here); accepted: "
                  f"{', '.join(dict.fromkeys(arm.frames))}")


def twist_to_base(arm: Arm, q: np.ndarray, frame: int, v: np.ndarray) -> np.ndarray:
    """A task velocity given in frame `frame` of the chain, in the base frame, at joint angles q.

    With R_F the rotation of frame F in the base frame at q (kinematics.chain_frames), the linear
    and angular parts are rotated, v_base = R_F v_F and omega_base = R_F omega_F; the linear
    velocity stays that of the tip origin (the reference point of MoveIt Servo's ee_frame), not
    of F's origin.  A planar arm's (dX, dZ, dP) is rotated as the 6-D twist it is part of (its
    frames turn about +Y, so it stays in the plane).

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.
        frame: the index of F in arm.frames (BASE: v is returned as it is).
        v: (m,) task velocity in F, m/s and rad/s.
    Returns:
        (m,) the task velocity in the base frame.
    """
    if frame == BASE:
        return v
    R = chain_frames(arm, q)[0][frame]
    twist = np.zeros(6)
    twist[arm.rows] = v
    twist = np.concatenate([R @ twist[:3], R @ twist[3:]])
    return twist[arm.rows]


def pose_to_base(arm: Arm, q: np.ndarray, frame: int, pose: Pose) -> Pose:
    """A pose given in frame `frame` of the chain, in the base frame, at joint angles q.

    T_base = T_F(q) T_F,pose: position o_F + R_F p, rotation R_F R, with (R_F, o_F) frame F in
    the base frame at q (kinematics.chain_frames).

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.
        frame: the index of F in arm.frames.
        pose: the pose in F.
    Returns:
        The Pose in the base frame.
    """
    if frame == BASE:
        return pose
    rotations, origins = chain_frames(arm, q)
    R, o = rotations[frame], origins[frame]
    return Pose(o + R @ pose.position, R @ pose.rotation)
