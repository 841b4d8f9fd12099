"""An independent anchor for the Panda's kinematics: Franka's published Craig (modified DH) table.

Franka's documentation gives the Panda's kinematics as modified Denavit-Hartenberg parameters
(a, d, alpha per joint, theta = the joint angle) with the flange 0.107 m along joint 7's axis.
The chain of config/panda.yaml comes from the franka_description URDF instead; the two are
separate sources, and config/panda.yaml's hand frame is that flange (panda_link8).
"""

import numpy as np
import pytest

from krpm_ros.core.kinematics import forward_kinematics

# (a m, d m, alpha rad) of joints 1..7, then the flange (theta = 0), from Franka's documentation
CRAIG = [(0.0, 0.333, 0.0), (0.0, 0.0, -np.pi / 2), (0.0, 0.316, np.pi / 2), (0.0825, 0.0, np.pi / 2),
         (-0.0825, 0.384, -np.pi / 2), (0.0, 0.0, np.pi / 2), (0.088, 0.0, np.pi / 2)]
FLANGE = (0.0, 0.107, 0.0)


def craig_transform(a, d, alpha, theta):
    """Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d), the modified DH link transform."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([[ct, -st, 0.0, a],
                     [st * ca, ct * ca, -sa, -d * sa],
                     [st * sa, ct * sa, ca, d * ca],
                     [0.0, 0.0, 0.0, 1.0]])


def flange_pose(q):
    T = np.eye(4)
    for (a, d, alpha), theta in zip(CRAIG, q):
        T = T @ craig_transform(a, d, alpha, theta)
    return T @ craig_transform(*FLANGE, 0.0)


def test_zero_pose_flange_by_hand():
    # all joints at zero: the links stack up, x = 0.0825 - 0.0825 + 0.088, z = 0.333 + 0.316 + 0.384 - 0.107
    np.testing.assert_allclose(flange_pose(np.zeros(7))[:3, 3], [0.088, 0.0, 0.926], atol=1e-15)


@pytest.mark.parametrize('seed', range(6))
def test_panda_forward_kinematics_matches_franka_dh(panda, seed):
    rng = np.random.default_rng(seed)
    q = {0: np.zeros(7), 1: panda.default_positions}.get(seed, rng.uniform(panda.lower, panda.upper))
    T = flange_pose(q)
    pose = forward_kinematics(panda, q)
    np.testing.assert_allclose(pose.position, T[:3, 3], atol=1e-9)
    np.testing.assert_allclose(pose.rotation, T[:3, :3], atol=1e-9)
