"""Forward kinematics and the recursive-vector Jacobian against finite differences."""

import numpy as np
import pytest

from conftest import deg
from krpm_ros.core.arm import planar_arm
from krpm_ros.core.kinematics import (forward_kinematics, jacobian, planar_pose, task_error, task_vector)
from krpm_ros.core.rotations import (axis_angle_matrix, matrix_quaternion, matrix_quaternions, quaternion_matrix,
                                rotation_vector)
from test_arm_file import planar_file
from krpm_ros.core.arm_file import arm_from_dict


def finite_difference_jacobian(arm, q, h=1e-6):
    """Central differences of the task error, column by column."""
    pose = forward_kinematics(arm, q)
    columns = []
    for e in np.eye(arm.n):
        plus, minus = forward_kinematics(arm, q + h * e), forward_kinematics(arm, q - h * e)
        columns.append((task_error(arm, pose, plus) - task_error(arm, pose, minus)) / (2 * h))
    return np.array(columns).T


def arms():
    yield from (arm_from_dict(planar_file(n), f'planar{n}') for n in range(3, 11))


@pytest.mark.parametrize('arm', list(arms()), ids=lambda a: a.name)
def test_planar_jacobian_matches_finite_differences(arm):
    rng = np.random.default_rng(arm.n)
    for _ in range(20):
        q = rng.uniform(arm.lower, arm.upper)
        np.testing.assert_allclose(jacobian(arm, q), finite_difference_jacobian(arm, q), atol=1e-6)


def test_spatial_jacobian_matches_finite_differences(panda):
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(panda.lower, panda.upper)
        J = jacobian(panda, q)
        assert J.shape == (6, 7)
        np.testing.assert_allclose(J, finite_difference_jacobian(panda, q), atol=1e-6)


def test_planar_convention_figure4_start(krpm4):
    # DESIGN.md: (90, 0, -90, 0) deg puts the hand at X = 2, Z = -2, P = 0.
    np.testing.assert_allclose(task_vector(krpm4, forward_kinematics(krpm4, deg(90, 0, -90, 0))),
                               [2, -2, 0], atol=1e-12)


def test_planar_formula_on_uneven_links():
    arm = planar_arm([0.5, 1.5, 0.7], [-3] * 3, [3] * 3, [1] * 3, [0] * 3)
    q = np.array([0.3, -1.1, 2.0])
    phi = np.cumsum(q)
    X, Z = (np.array([0.5, 1.5, 0.7]) * [np.cos(phi), -np.sin(phi)]).sum(axis=1)
    np.testing.assert_allclose(task_vector(arm, forward_kinematics(arm, q)), [X, Z, phi[-1]], atol=1e-12)


def test_planar_pose_is_rotation_about_plus_y():
    pose = planar_pose(1.0, -2.0, np.pi / 2)
    np.testing.assert_allclose(pose.rotation, axis_angle_matrix(np.array([0.0, 1.0, 0.0]), np.pi / 2), atol=1e-15)
    np.testing.assert_allclose(pose.position, [1, 0, -2])


def test_task_error_wraps_pitch(krpm4):
    a, b = planar_pose(0, 0, np.radians(170)), planar_pose(0, 0, np.radians(-170))
    assert task_error(krpm4, a, b)[2] == pytest.approx(np.radians(20))


@pytest.mark.parametrize('angle', [0.0, 1e-8, 0.5, 3.0, np.pi - 1e-9, np.pi])
def test_rotation_vector_and_quaternions_round_trip(angle):
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    R = axis_angle_matrix(axis, angle)
    rv = rotation_vector(R)
    np.testing.assert_allclose(axis_angle_matrix(rv / max(np.linalg.norm(rv), 1e-300), np.linalg.norm(rv)), R,
                               atol=1e-9)
    np.testing.assert_allclose(quaternion_matrix(matrix_quaternion(R)), R, atol=1e-9)


def test_matrix_quaternions_agree_with_matrix_quaternion():
    rng = np.random.default_rng(6)
    axes = rng.normal(size=(500, 3))
    angles = np.concatenate([rng.uniform(0, np.pi - 1e-6, 496), [0.0, 1e-9, 2.0, np.pi - 1e-6]])
    R = np.array([axis_angle_matrix(a / np.linalg.norm(a), t) for a, t in zip(axes, angles)])
    q = matrix_quaternions(R)
    np.testing.assert_allclose([quaternion_matrix(x) for x in q], R, atol=1e-12)
    away = angles < np.pi - 1e-3  # nearer pi, matrix_quaternion (via the rotation vector) is the less exact
    np.testing.assert_allclose(q[away], [matrix_quaternion(r) for r in R[away]], atol=1e-9)
