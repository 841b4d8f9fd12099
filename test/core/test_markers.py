"""The shapes of ~/markers (core.markers), without ROS."""

import numpy as np

from krpm_ros.core.kinematics import joint_positions
from krpm_ros.core.markers import ZONE_SEGMENTS, Trail, joint_colours, limit_zones, scene


def test_a_joint_turns_from_green_to_red_by_its_weight_or_its_margin():
    zone = 0.2
    # README: red at the paper's ABIG 100 (10: half way on the log scale)
    colours = joint_colours(np.array([1.0, 10.0, 100.0, 1.0, 1.0]),
                            np.array([1.0, 1.0, 1.0, 0.05, -0.1]), zone)
    np.testing.assert_allclose(colours[:, 0], [0.0, 0.5, 1.0, 0.75, 1.0])  # red
    np.testing.assert_allclose(colours[:, 1], 1.0 - colours[:, 0])  # green


def test_the_limit_zones_of_a_planar_arm_cover_the_angles_its_joints_cannot_reach(krpm4):
    q = np.radians([90.0, 0.0, -90.0, 0.0])
    corners = limit_zones(krpm4, q, 0.3)
    assert corners.shape == (3 * krpm4.n * ZONE_SEGMENTS, 3) and not corners[:, 1].any()
    triangles = corners.reshape(krpm4.n, ZONE_SEGMENTS, 3, 3)
    points, before = joint_positions(krpm4, q)[:-1], np.concatenate([[0.0], np.cumsum(q)[:-1]])
    for k in range(krpm4.n):
        np.testing.assert_allclose(triangles[k, :, 0], np.tile(points[k], (ZONE_SEGMENTS, 1)))
        rim = triangles[k, :, 1:].reshape(-1, 3) - points[k]
        np.testing.assert_allclose(np.linalg.norm(rim, axis=1), 0.3)
        joint_angle = np.arctan2(-rim[:, 2], rim[:, 0]) - before[k]  # the angle q_k that would point there
        joint_angle = (joint_angle + np.pi) % (2 * np.pi) - np.pi
        # Every rim point is at an angle joint k cannot take (its limits are +-160 deg): |q_k| >= 160 deg.
        assert np.all(np.abs(joint_angle) >= np.radians(160.0) - 1e-9)


def test_a_spatial_arm_has_no_limit_zones_drawn(panda):
    assert limit_zones(panda, panda.default_positions, 0.1).shape == (0, 3)


def test_the_trail_keeps_a_point_per_spacing_and_at_most_its_length():
    trail = Trail(length=3, spacing=0.01)
    for x in [0.0, 0.001, 0.02, 0.021, 0.04, 0.06]:
        trail.add(np.array([x, 0.0, 0.0]))
    np.testing.assert_allclose(np.array(trail.points)[:, 0], [0.02, 0.04, 0.06])


def test_the_scene_draws_the_chain_the_joints_the_target_and_the_plan(krpm4):
    q = krpm4.default_positions
    plan = np.array([[2.0, 0.0, -2.0], [2.5, 0.0, -1.0], [3.0, 0.0, 0.0]])
    shapes = {s.name: s for s in scene(krpm4, q, np.ones(4), np.ones(4), 0.17, target=plan[-1], plan=plan)}
    assert list(shapes) == ['links', 'joints', 'trail', 'plan', 'target', 'limit_zones']
    np.testing.assert_allclose(shapes['links'].points, joint_positions(krpm4, q))
    assert shapes['joints'].points.shape == (4, 3) and shapes['joints'].colors.shape == (4, 4)
    np.testing.assert_allclose(shapes['target'].points, [[3.0, 0.0, 0.0]])
    np.testing.assert_allclose(shapes['plan'].points, plan)
    assert shapes['trail'].points.shape == (0, 3)
    assert scene(krpm4, q, np.ones(4), np.ones(4), 0.17)[4].points.shape == (0, 3)  # no target yet
