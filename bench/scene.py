"""Obstacles for the benchmarks: primitives scattered about an arm's links, the scene core_bench times the
collision stages with and node_latency --obstacles publishes."""

import numpy as np

from krpm_ros.core.collision import BOX, CYLINDER, SPHERE
from krpm_ros.core.kinematics import chain_frames

SIZES = {BOX: (0.1, 0.1, 0.1), SPHERE: (0.05,), CYLINDER: (0.2, 0.04)}  # shape_msgs/SolidPrimitive dimensions, m


def scatter(arm, count=10, seed=5):
    """`count` boxes, spheres and cylinders in turn, each 0.3-0.6 m from the origin of a random link's frame at the
    arm's default angles, unrotated.

    Returns:
        (primitives [(type, dimensions)], poses [(position (3,), quaternion (x, y, z, w))]) in the base frame.
    """
    rng = np.random.default_rng(seed)
    _, origins = chain_frames(arm, arm.default_positions)
    primitives, poses = [], []
    for i in range(count):
        shape = (BOX, SPHERE, CYLINDER)[i % 3]
        primitives.append((shape, SIZES[shape]))
        direction = rng.normal(size=3)
        place = origins[rng.integers(1, arm.n + 1)] + rng.uniform(0.3, 0.6) * direction / np.linalg.norm(direction)
        poses.append((place, (0.0, 0.0, 0.0, 1.0)))
    return primitives, poses


def collision_object(arm, primitives, poses, object_id='bench'):
    """The krpm_interfaces/CollisionObject that ADDs them, in the arm's base frame."""
    from geometry_msgs.msg import Pose
    from krpm_interfaces.msg import CollisionObject
    from shape_msgs.msg import SolidPrimitive

    msg = CollisionObject(id=object_id, operation=CollisionObject.ADD)
    msg.header.frame_id = arm.base_frame
    for (shape, dimensions), (position, (x, y, z, w)) in zip(primitives, poses):
        msg.primitives.append(SolidPrimitive(type=shape, dimensions=list(dimensions)))
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in position)
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = x, y, z, w
        msg.primitive_poses.append(pose)
    return msg
