"""The goal move's contract: statuses, checks before moving, the figures it reports."""

import dataclasses

import numpy as np
import pytest

from conftest import deg
from krpm_ros.core.goal_move import MAX_STEPS, REACH_ROUNDING, goal_move, limit_margins, path_deviation, reach_problem
from krpm_ros.core.ik import limited_ik
from krpm_ros.core.kinematics import Pose, forward_kinematics, planar_pose, task_vector
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import ABIG, make_weighting


def test_result_carries_trajectory_path_and_figures(krpm4):
    result = goal_move(krpm4, deg(90, 0, -90, 0), planar_pose(3, 0, 0), 10)
    assert result.code == Code.OK and result.steps == 10
    assert len(result.positions) == 1 + 10 + result.nr_iterations
    assert len(result.hand_path) == len(result.positions) and len(result.weights) == len(result.positions) - 1
    for q, p in zip(result.positions, result.hand_path):
        np.testing.assert_allclose(forward_kinematics(krpm4, q).position, p, atol=1e-12)
    np.testing.assert_allclose(result.hand_path[-1], [3, 0, 0], atol=1e-9)
    assert 0 < result.nr_iterations <= 50
    assert result.position_error < 1e-9 and result.orientation_error < 1e-9
    np.testing.assert_allclose(result.limit_margins, limit_margins(krpm4, result.positions))


def test_limit_margins_of_a_known_path(krpm4):
    # krpm4's limits are +-160 deg; each joint's margin is its closest approach to either limit,
    # worked out by hand row by row: joint 1 nears +160 in row 2 (150: 10), joint 2 nears -160 in
    # row 3 (-150: 10), joint 3 nears -160 in row 2 (-155: 5), joint 4 keeps 130 (row 3, 30).
    path = np.array([deg(90, 0, -90, 0), deg(150, -10, -155, 20), deg(100, -150, 0, 30)])
    np.testing.assert_allclose(limit_margins(krpm4, path), deg(10, 10, 5, 130), atol=1e-12)
    # a joint past its limit has a negative margin: 165 deg is 5 deg beyond +160
    np.testing.assert_allclose(limit_margins(krpm4, deg(165, 0, 0, 0)), deg(-5, 160, 160, 160), atol=1e-12)


def test_each_step_keeps_the_same_length(krpm4):
    result = goal_move(krpm4, deg(90, 0, -90, 0), planar_pose(3, 0, np.radians(30)), 80)
    x = np.array([task_vector(krpm4, forward_kinematics(krpm4, q)) for q in result.positions[:81]])
    lengths = np.linalg.norm(np.diff(x[:, :2], axis=0), axis=1)
    rotations = np.abs(np.diff(x[:, 2]))
    # the RRL step is linear: the realised lengths agree with |dx|/s to first order
    np.testing.assert_allclose(lengths, np.sqrt(5) / 80, rtol=0.01)
    np.testing.assert_allclose(rotations, np.radians(30) / 80, rtol=0.01)


def test_out_of_reach_is_refused_before_moving(krpm4):
    start = deg(90, 0, -90, 0)
    for target, words in ((planar_pose(4.5, 0, 0), 'outside the reach'),
                          (planar_pose(3.5, 0, np.pi), 'outside the reach'),  # hand in reach, wrist 4.5 m out
                          (Pose(np.array([1.0, 0.5, 0.0]), np.eye(3)), 'X-Z plane')):
        result = goal_move(krpm4, start, target, 80)
        assert result.code == Code.OUT_OF_REACH and words in result.message
        assert len(result.positions) == 1 and np.all(result.positions[0] == start)  # nothing moved


def test_spatial_out_of_reach(panda):
    result = goal_move(panda, panda.default_positions, Pose(np.array([1.5, 0, 0.3]), np.eye(3)), 80)
    assert result.code == Code.OUT_OF_REACH and 'outside the reach of the arm' in result.message


def test_spatial_reach_tolerates_rounding_and_says_by_how_much(panda):
    base, reach = panda.origins[0, :3, 3], panda.reach()
    at = {name: Pose(base + [0.0, 0.0, r], np.eye(3)) for name, r in
          (('rounded out', np.nextafter(reach, np.inf)), ('tiny in', reach - 1e-15), ('out', reach + 1e-9))}
    overshoot = np.linalg.norm(at['rounded out'].position - base) - reach
    assert 0.0 < overshoot < 1e-15  # one ulp of ~1 m: what FK at full stretch rounds to
    assert reach_problem(panda, at['rounded out']) is None and reach_problem(panda, at['tiny in']) is None
    message = reach_problem(panda, at['out'])
    # the numbers visibly disagree: 15 digits each, and the gap
    assert f'{reach + 1e-9:.15g} m, 1e-09 m outside the reach of the arm [0, {reach:.15g}] m' in message
    assert f'{reach + 1e-9:.15g}' != f'{reach:.15g}'


def test_planar_reach_message_says_by_how_much(krpm4):
    # 4 + 1e-9 m straight out: the wrist (less the 1 m last link) is 1e-9 m past the inner links' 3 m
    message = reach_problem(krpm4, planar_pose(4 + 1e-9, 0, 0))
    assert '3.000000001 m, 1e-09 m outside the reach of the inner links [0, 3] m' in message
    assert reach_problem(krpm4, planar_pose(4 + REACH_ROUNDING / 2, 0, 0)) is None


def test_nan_target_is_out_of_reach_with_a_reason(krpm4):
    result = goal_move(krpm4, deg(90, 0, -90, 0), planar_pose(np.nan, 0, 0), 80)
    assert result.code == Code.OUT_OF_REACH and 'NaN' in result.message


@pytest.mark.parametrize('kwargs, message', [
    (dict(steps=0), 'steps must be an integer in 1..'),
    (dict(steps=MAX_STEPS + 1), 'steps must be an integer in 1..'),
    (dict(steps=2.5), 'steps must be an integer'),
    (dict(q_start=[0.0, 0.0, 0.0]), 'start must be 4 finite joint angles'),
    (dict(q_start=[0.0, np.nan, 0.0, 0.0]), 'start must be 4 finite joint angles'),
    (dict(tolerance=0.0), 'tolerance must be > 0'),
    (dict(fallback='rrt'), "unknown fallback 'rrt': use one of none, joint_space"),
])
def test_bad_arguments_raise_with_a_message(krpm4, kwargs, message):
    args = dict(q_start=deg(90, 0, -90, 0), target=planar_pose(3, 0, 0), steps=10)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message.replace('.', r'\.')):
        goal_move(krpm4, **args)


def test_not_converged_when_the_trim_has_too_few_iterations(krpm4):
    result = goal_move(krpm4, deg(90, 0, -90, 0), planar_pose(3, 0, 0), 1, max_nr_iterations=1)
    assert result.code == Code.NOT_CONVERGED and not result.reached
    assert 'did not converge in 1 iterations' in result.message
    assert result.position_error > 1e-9


def test_hard_limits_report_the_violated_joint(krpm4):
    # Figure 5 without avoidance takes joint 3 past -160 deg
    target = planar_pose(-0.1, -2, np.radians(90))
    result = goal_move(krpm4, deg(90, 0, -135, 90), target, 80, hard_limits=True)
    assert result.code == Code.LIMIT_VIOLATED and 'joint3 passes its reach limit' in result.message
    assert result.limit_margins[2] < 0
    assert goal_move(krpm4, deg(90, 0, -135, 90), target, 80, make_weighting('graded'), hard_limits=True).reached


def test_joint_space_fallback_reaches_what_the_straight_line_cannot(krpm4):
    # The straight line to this target forces joint 1 past +160 deg even with graded avoidance.
    start, target = deg(90, 0, -90, 0), forward_kinematics(krpm4, deg(90, 90, 0, -60))
    line = goal_move(krpm4, start, target, 80, make_weighting('graded'), hard_limits=True)
    assert line.code == Code.LIMIT_VIOLATED and 'joint1 passes its reach limit' in line.message
    moved = goal_move(krpm4, start, target, 80, make_weighting('graded'), hard_limits=True, fallback='joint_space')
    assert moved.reached and moved.strategy == 'joint_space' and len(moved.positions) == 81
    assert 'passes its reach limit' in moved.message and 'moved in joint space' in moved.message
    assert np.all(moved.limit_margins >= 0.0)  # every row inside the limits, not only the end
    final = forward_kinematics(krpm4, moved.final_positions)
    assert np.abs(task_vector(krpm4, final) - task_vector(krpm4, target)).max() <= 1e-9
    # a straight line that works is kept: the fallback changes nothing then
    easy = goal_move(krpm4, start, planar_pose(3, 0, 0), 80, make_weighting('graded'), fallback='joint_space')
    assert easy.strategy == 'straight_line' and easy.reached


def test_fallback_gives_up_with_the_reason_when_no_joint_angles_fit(krpm4):
    # Hand turned back on itself: within the links' reach, not with every joint within +-10 deg.
    tight = dataclasses.replace(krpm4, lower=deg(-10, -10, -10, -10), upper=deg(10, 10, 10, 10))
    moved = goal_move(tight, np.zeros(4) + 0.01, planar_pose(0.5, 0.0, np.pi), 20, make_weighting('graded'),
                      hard_limits=True, fallback='joint_space')
    assert not moved.reached and 'no joint angles inside the limits found' in moved.message
    assert moved.code == Code.LIMIT_VIOLATED  # README: "or no joint angles inside the limits reach the target"


def test_singular_start_is_reported(krpm4):
    result = goal_move(krpm4, np.zeros(4), planar_pose(3.5, 0.5, 0), 10)
    assert result.code == Code.SINGULAR and 'singular at step 1' in result.message
    # damped least squares moves out of it
    assert goal_move(krpm4, np.zeros(4), planar_pose(3.5, 0.5, 0), 10, damping=0.01).reached


def test_path_deviation_of_points_off_a_line():
    path = np.array([[0, 0, 0], [1, 0.2, 0], [2, 0, -0.1], [3, 0, 0]], dtype=float)
    assert path_deviation(path, path[0], path[-1]) == pytest.approx(0.2)
    assert path_deviation(np.array([[-1.0, 0, 0]]), np.zeros(3), np.array([1.0, 0, 0])) == pytest.approx(1.0)


def test_spatial_arm_reaches_random_targets(panda, capsys):
    """Issue: 200 random reachable targets from the default pose with graded avoidance."""
    rng = np.random.default_rng(2026)
    weighting = make_weighting('graded', ABIG)
    reached = kept = 0
    codes = {}
    for _ in range(200):
        target = forward_kinematics(panda, rng.uniform(panda.lower, panda.upper))
        for fallback in ('none', 'joint_space'):
            result = goal_move(panda, panda.default_positions, target, 80, weighting, hard_limits=True,
                               fallback=fallback)
            assert np.all(np.isfinite(result.positions))
            final = forward_kinematics(panda, result.final_positions)
            if result.reached:  # a success claim must be true: at the target, every row inside the limits
                assert np.linalg.norm(final.position - target.position) <= 1e-9
                assert result.position_error <= 1e-9 and result.orientation_error <= 1e-9
                assert np.all(result.limit_margins >= 0)
            if fallback == 'none':
                reached += result.reached
                codes[result.code.name] = codes.get(result.code.name, 0) + 1
            else:
                kept += result.reached
    with capsys.disabled():
        print(f'\n[panda, 200 random targets, graded, hard limits] straight line: {reached} reached inside the '
              f'limits, codes {codes}; with the joint-space fallback: {kept}')
    assert reached >= 100 and kept >= 195


def test_full_stretch_target_is_reached_from_any_start(krpm4):
    """(4, 0, 0) is the one pose q = 0, a singular solution; from other starts the paper's trim
    stopped SINGULAR ~2e-7 m short and a fixed damping stalled NOT_CONVERGED. rrl_node's defaults
    (graded, hard limits, joint-space fallback) and a damped plan reach it to 1e-9 inside the limits."""
    graded = make_weighting('graded')
    for start in (deg(90, 0, -90, 0), deg(10, -20, 30, -10), deg(45, -45, 45, -45), deg(-120, 60, 30, 20)):
        for damping in (0.0, 0.01, 0.1):
            result = goal_move(krpm4, start, planar_pose(4, 0, 0), 80, graded, hard_limits=True, damping=damping,
                               fallback='joint_space')
            assert result.reached, (np.degrees(start), damping, result.message)
            assert result.strategy == 'straight_line'  # the trim reaches it, no fallback needed
            assert result.position_error <= 1e-9 and result.orientation_error <= 1e-9
            assert np.all(result.limit_margins >= 0.0)
            np.testing.assert_allclose(result.final_positions, 0.0, atol=1e-4)  # the one solution


# Joint angles of two of bench/core_bench.py's random Panda targets (seed 2026, numbers 480 and 530)
# near singular configurations (smallest singular value of J 3e-3 and 1.8e-3): the fixed-damping
# search (damping 1e-3, 42 seeds) found no joint angles for them.
NEAR_SINGULAR_PANDA = ([-0.2412, -1.5138, 1.9625, -0.446, -0.0621, 1.1861, -2.4915],
                       [2.8787, -1.2864, 1.0392, -0.4534, 0.2141, 1.8407, -1.0213])


def test_near_singular_panda_targets_are_reached(panda):
    graded = make_weighting('graded')
    for q_target in NEAR_SINGULAR_PANDA:
        target = forward_kinematics(panda, np.array(q_target))
        result = goal_move(panda, panda.default_positions, target, 80, graded, hard_limits=True,
                           fallback='joint_space')
        assert result.reached and result.position_error <= 1e-9 and result.orientation_error <= 1e-9
        assert np.all(result.limit_margins >= 0.0)
        # and the search alone, from a seed 1e-2 rad away, without random restarts
        seed = np.clip(np.array(q_target) + 1e-2 * np.array([1, -1, 1, -1, 1, -1, 1]), panda.lower, panda.upper)
        q, attempts, _ = limited_ik(panda, target, [seed], graded, restarts=0)
        assert q is not None and attempts == 1
        assert np.all((panda.lower <= q) & (q <= panda.upper))
        hand = forward_kinematics(panda, q)
        assert np.linalg.norm(hand.position - target.position) <= 1e-9


def test_the_fallback_finds_joint_angles_next_to_the_limits_that_the_weights_keep_it_from(panda):
    # Three joints 3 mrad from their limits: graded's weights hold its search off every solution (they
    # are all that close to a limit), and the fallback searches again with A = I
    q = np.array([2.8943, 1.3853, -1.9919, -3.0688, -1.6108, 2.0117, 2.8943])
    target = forward_kinematics(panda, q)
    graded = make_weighting('graded')
    assert limited_ik(panda, target, [panda.default_positions], graded, 1e-9)[0] is None
    result = goal_move(panda, panda.default_positions, target, 80, graded, hard_limits=True, fallback='joint_space')
    assert result.reached and result.strategy == 'joint_space', result.message
    assert np.all(result.limit_margins >= 0.0) and max(result.position_error, result.orientation_error) <= 1e-9
