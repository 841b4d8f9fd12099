"""The teleoperation decisions of core.controller.Controller without processes: command frames, joint jog,
the latched pose goal."""

import numpy as np
import pytest

from test_controller import TWIST, Clock, fed, still_path
from krpm_ros.core.controller import Controller, Mode
from krpm_ros.core.joint_commands import POSITION
from krpm_ros.core.kinematics import forward_kinematics, jacobian, planar_pose, task_vector
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.status import Code


@pytest.fixture
def clock():
    return Clock()


def make(arm, clock, **values):
    return Controller(arm, {**defaults(RRL_NODE, arm), **values}, clock, clock)


@pytest.fixture
def controller(krpm4, clock):
    # No acceleration bound: these tests are about frames, jog and latching; the ramp is
    # test_a_joint_jog_is_ramped_by_the_acceleration_limits' and test_acceleration's.
    return make(krpm4, clock, acceleration_limits=[np.inf] * krpm4.n)


# --- frames ------------------------------------------------------------------------------------
def test_a_twist_in_a_frame_outside_the_chain_is_refused_naming_the_frames(controller):
    warning = controller.twist(np.array([0.1, 0.0, 0.0]), None, 'world')
    assert warning == ("twist_cmd ignored: frame 'world' is not a frame of the arm's chain (no tf here); "
                       "accepted: base_link, link1, link2, link3, link4, hand")
    assert controller.command is None and controller.refusals.count == 1


def test_a_tool_frame_twist_is_turned_with_the_tool_each_tick(controller, clock):
    fed(controller, clock)  # the defaults (90, 0, -90, 0) deg: the hand's x along base +X
    assert controller.twist(np.array([0.1, 0.0, 0.0]), None, 'hand') is None
    out = controller.tick(clock())
    np.testing.assert_allclose(jacobian(controller.arm, controller.q) @ out.rates, [0.1, 0.0, 0.0], atol=1e-9)
    # The hand pitched by 90 deg (joint 4): the same command now moves the hand along base -Z.
    controller.joint_state(controller.arm.default_positions + np.radians([0, 0, 0, 90]), None, 0.0)
    clock.t += 0.01
    out = controller.tick(clock())
    np.testing.assert_allclose(jacobian(controller.arm, controller.q) @ out.rates, [0.0, -0.1, 0.0], atol=1e-9)


def test_a_pose_in_the_tool_frame_is_placed_where_the_tool_is_when_it_comes(controller, clock):
    assert controller.pose(planar_pose(0.5, 0.0, 0.0), None, 'hand') == (
        "pose_cmd ignored: no joint_states yet to place frame 'hand'")
    fed(controller, clock)
    assert controller.pose(planar_pose(0.5, 0.0, 0.0), None, 'hand') is None
    np.testing.assert_allclose(task_vector(controller.arm, controller.command.value), [2.5, -2.0, 0.0], atol=1e-12)
    controller.pose(planar_pose(0.5, 0.0, 0.0), None, 'base')  # its warning throttled: the text is kept
    assert controller.refusals.last[1].startswith("pose_cmd ignored: frame 'base' is not a frame of the arm's chain")


# --- joint jog ---------------------------------------------------------------------------------
@pytest.mark.parametrize('names, velocities, words', [
    (['joint9'], [0.1], "unknown joints ['joint9'] (the arm's: joint1, joint2, joint3, joint4)"),
    (['joint1', 'joint1'], [0.1, 0.1], "repeated joint names ['joint1']"),
    (['joint1', 'joint2'], [0.1], '2 names but 1 velocities'),
    (['joint1'], [np.nan], 'NaN or infinite velocities'),
])
def test_a_bad_joint_jog_is_refused_in_words(controller, clock, names, velocities, words):
    fed(controller, clock)
    assert controller.joint_jog(names, np.array(velocities)) == f'joint_jog ignored: {words}'
    assert controller.command is None and controller.refusals.count == 1
    controller.tick(clock())
    assert controller.status().code == Code.BAD_INPUT


def test_a_joint_jog_moves_the_named_joints_the_others_hold_until_it_goes_stale(controller, clock):
    fed(controller, clock)
    assert controller.joint_jog(['joint3', 'joint1'], np.array([0.2, -0.1])) is None
    out = controller.tick(clock())
    assert controller.mode == Mode.JOINT_JOG and out.code == Code.OK
    np.testing.assert_allclose(out.rates, [-0.1, 0.0, 0.2, 0.0])
    fed(controller, clock, 0.26)  # older than command_timeout 0.25
    out = controller.tick(clock())
    assert not out.rates.any() and controller.mode == Mode.IDLE
    assert controller.status().message == 'stopped: joint_jog stale for 0.260 s > command_timeout 0.25 s'


@pytest.mark.parametrize('velocities, displacements, duration, words', [
    ([0.1], [0.1], 1.0, 'both velocities and displacements: give one of them'),
    ([], [0.1], 0.0, 'displacements need a duration > 0 s to move them in, not 0.0'),
    ([], [0.1], np.inf, 'displacements need a duration > 0 s to move them in, not inf'),
    ([], [np.nan], 1.0, 'NaN or infinite displacements'),
    ([], [0.1, 0.2], 1.0, '1 names but 2 displacements'),
])
def test_a_bad_displacement_jog_is_refused_in_words(controller, clock, velocities, displacements, duration, words):
    fed(controller, clock)
    assert controller.joint_jog(['joint1'], velocities, displacements, duration) == f'joint_jog ignored: {words}'
    assert controller.command is None


def test_a_displacement_jog_moves_at_displacement_over_duration_for_its_duration_then_ends_ok(controller, clock):
    fed(controller, clock)
    assert controller.joint_jog(['joint2'], [], [0.3], 1.5) is None  # one message: longer than command_timeout
    np.testing.assert_allclose(controller.tick(clock()).rates, [0.0, 0.2, 0.0, 0.0])
    fed(controller, clock, 1.4)
    np.testing.assert_allclose(controller.tick(clock()).rates, [0.0, 0.2, 0.0, 0.0])
    fed(controller, clock, 0.11)
    assert not controller.tick(clock()).rates.any() and controller.mode == Mode.IDLE
    report = controller.status()
    assert (report.code, report.message) == (Code.OK, 'joint_jog displacements done: their duration 1.5 s is over')


def test_a_joint_jog_is_ramped_by_the_acceleration_limits(krpm4, clock):
    controller = fed(make(krpm4, clock), clock)  # the arm file's acceleration limits
    period = 1.0 / controller.parameters['rate']
    controller.joint_jog(['joint1', 'joint3'], np.array([-0.5, 1.0]))
    rates = []
    for _ in range(15):
        fed(controller, clock, period)
        rates.append(controller.tick(clock()).rates)
    change = np.abs(np.diff([np.zeros(krpm4.n), *rates], axis=0)) / period
    assert (change <= krpm4.acceleration_limits * (1 + 1e-9)).all()
    assert change[0, 2] == pytest.approx(krpm4.acceleration_limits[2])  # the bound is met, not undershot
    np.testing.assert_allclose(rates[0][0] / rates[0][2], -0.5)  # the jog's direction kept while ramping
    np.testing.assert_allclose(rates[-1], [-0.5, 0.0, 1.0, 0.0])


def test_a_joint_jog_drives_the_position_interface(krpm4, clock):
    controller = make(krpm4, clock, acceleration_limits=[np.inf] * krpm4.n, command_interface=POSITION)
    fed(controller, clock)
    q = controller.arm.default_positions
    controller.joint_jog(['joint1'], np.array([0.5]))
    for _ in range(3):
        clock.t += 0.01
        command = controller.next_command(clock()).command
    np.testing.assert_allclose(command.values, q + [0.5 * 0.03, 0.0, 0.0, 0.0])  # integrated, not held


def test_a_joint_jog_is_scaled_to_the_velocity_limits_direction_kept(controller, clock):
    fed(controller, clock)
    limit = controller.arm.velocity_limits[0]
    controller.joint_jog(['joint1', 'joint2'], np.array([4 * limit, 2 * limit]))
    out = controller.tick(clock())
    np.testing.assert_allclose(out.rates, [limit, limit / 2, 0.0, 0.0])
    assert out.code == Code.VELOCITY_LIMITED


def test_jogging_into_a_reach_limit_stops_on_it_and_away_is_free(controller, clock):
    arm, period = controller.arm, 1.0 / controller.parameters['rate']
    q = arm.default_positions.copy()
    q[1] = arm.upper[1] - 0.001  # 1 mrad below joint 2's upper limit
    controller.joint_state(q, None, 0.0)
    controller.joint_jog(['joint2'], np.array([1.0]))
    out = controller.tick(clock())
    assert out.rates[1] == pytest.approx(0.0005 / period)  # half the gap a period (a period's lag allowed for)
    assert out.message == 'joint_jog: joint2 held at the reach limit'
    q[1] = arm.upper[1]
    controller.joint_state(q, None, 0.0)
    assert controller.tick(clock()).rates[1] == 0.0
    controller.joint_jog(['joint2'], np.array([-1.0]))
    out = controller.tick(clock())
    assert out.rates[1] == -1.0 and out.message == ''


def test_a_joint_jog_while_a_move_to_executes_is_ignored_in_words(controller, clock):
    fed(controller, clock)
    q = controller.arm.default_positions
    controller.execute(still_path(q, 1.0), forward_kinematics(controller.arm, q), lambda: None)
    assert controller.joint_jog(['joint1'], np.array([0.1])) == (
        'executing move_to: command ignored (joint_jog; call ~/stop to abort)')
    assert controller.command is None and controller.mode != Mode.JOINT_JOG


def test_a_joint_jog_while_paused_is_ignored(controller, clock):
    fed(controller, clock)
    controller.pause(True)
    assert controller.joint_jog(['joint1'], np.array([0.1])).startswith('paused: command ignored')
    assert controller.tick(clock()) is None


# --- the latched pose goal -------------------------------------------------------------------
def servo_to(controller, clock, seconds, dt=0.01):
    """Integrate the controller's rates (a perfect arm) for `seconds`; the statuses and largest joint rates
    each tick."""
    q, reports, speeds = controller.q.copy(), [], []
    for _ in range(int(round(seconds / dt))):
        clock.t += dt
        controller.joint_state(q, None, 0.0)
        rates = controller.tick(clock()).rates
        q = q + rates * dt
        reports.append(controller.status())
        speeds.append(np.abs(rates).max())
    return q, reports, speeds


def test_a_latched_pose_is_servoed_to_without_a_stream_and_the_status_says_reached_once(krpm4, clock):
    controller = fed(make(krpm4, clock, latch_pose=True), clock)
    target = planar_pose(2.2, -1.8, 0.1)
    assert controller.pose(target, None) is None
    q, reports, _ = servo_to(controller, clock, 10.0)  # 40 x command_timeout, one message
    linear, angular = controller.hand_errors(target)
    assert linear <= controller.parameters['goal_position_tolerance']
    reached = [i for i, r in enumerate(reports) if r.message.startswith('pose goal reached in ')]
    assert len(reached) == 1 and (reports[reached[0]].code, reports[reached[0]].mode) == (Code.OK, Mode.IDLE)
    assert reports[-1].message == 'idle' and controller.command is None
    assert reached[0] > 100 and all(r.mode == Mode.POSE for r in reports[:reached[0]])


def test_a_latched_pose_goal_ends_only_once_the_arm_has_stopped_at_the_target(krpm4, clock):
    """Within the tolerances is not reached while the joints still move (as joint_trajectory_controller's
    stopped_velocity_tolerance): the goal stays latched while the acceleration limits ramp the rates down,
    and the hand stays within the tolerances after it ends."""
    controller = fed(make(krpm4, clock, latch_pose=True, goal_position_tolerance=0.1,
                          goal_orientation_tolerance=0.1), clock)
    target = planar_pose(2.2, -1.8, 0.1)
    controller.pose(target, None)
    q, reports, speeds = servo_to(controller, clock, 10.0)
    reached = next(i for i, r in enumerate(reports) if r.message.startswith('pose goal reached in '))
    stopped = controller.parameters['goal_stopped_velocity']
    assert speeds[reached - 1] <= stopped < max(speeds[reached - 20:reached]), speeds[reached - 20:reached + 1]
    assert controller.hand_errors(target)[0] <= 0.1 and max(speeds[reached:]) <= stopped


def test_stop_drops_a_latched_pose_goal(krpm4, clock):
    """README: a latched pose is a goal until reached "or another command replaces it; `~/stop` drops it"."""
    controller = fed(make(krpm4, clock, latch_pose=True), clock)
    controller.pose(planar_pose(2.2, -1.8, 0.1), None)
    _, reports, _ = servo_to(controller, clock, 0.5)
    assert reports[-1].mode == Mode.POSE  # on its way
    assert controller.stop() is False  # no move_to was aborted
    q, reports, _ = servo_to(controller, clock, 2.0)
    assert controller.command is None and all(r.mode == Mode.IDLE for r in reports[50:])
    assert np.all(controller.tick(clock()).rates == 0.0)  # ramped down to standing still


def test_a_twist_replaces_a_latched_pose_goal(krpm4, clock):
    """README: a latched pose is a goal until reached "or another command replaces it": a twist drives the hand
    instead, and goes stale as a twist does; the goal is not taken up again."""
    controller = fed(make(krpm4, clock, latch_pose=True, acceleration_limits=[np.inf] * krpm4.n), clock)
    controller.pose(planar_pose(2.2, -1.8, 0.1), None)
    _, reports, _ = servo_to(controller, clock, 0.5)
    assert reports[-1].mode == Mode.POSE  # on its way
    controller.twist(TWIST, None)
    np.testing.assert_allclose(hand_velocity(controller, clock), TWIST, atol=1e-12)
    _, reports, speeds = servo_to(controller, clock, 1.0)  # 4 x command_timeout without a twist
    assert any(r.message.startswith('stopped: twist stale for') for r in reports)
    assert reports[-1].mode == Mode.IDLE and controller.command is None and speeds[-1] == 0.0


def test_without_latch_a_single_pose_goes_stale(controller, clock):
    fed(controller, clock)
    controller.pose(planar_pose(2.2, -1.8, 0.1), None)
    _, reports, _ = servo_to(controller, clock, 1.0)
    assert reports[-1].mode == Mode.IDLE
    assert any(r.message.startswith('stopped: pose stale for') for r in reports)


# --- joystick input and the speed override ------------------------------------------------------
def hand_velocity(controller, clock):
    """The task velocity J w of this tick's rates, at the defaults (fed)."""
    out = fed(controller, clock).tick(clock())
    return jacobian(controller.arm, controller.arm.default_positions) @ out.rates


def test_unitless_twists_and_jogs_are_times_their_scales(krpm4, clock):
    controller = make(krpm4, clock, acceleration_limits=[np.inf] * krpm4.n, command_in_type='unitless',
                      scale_linear=0.05, scale_rotational=0.2, scale_joint=0.3)
    assert controller.twist(np.array([0.5, -1.0, 0.25]), None) is None
    np.testing.assert_allclose(hand_velocity(controller, clock), [0.025, -0.05, 0.05], atol=1e-12)
    assert controller.joint_jog(['joint2'], np.array([-0.5])) is None
    np.testing.assert_allclose(fed(controller, clock).tick(clock()).rates, [0.0, -0.15, 0.0, 0.0])


def test_a_unitless_component_outside_minus_one_to_one_is_refused(krpm4, clock):
    controller = make(krpm4, clock, command_in_type='unitless')
    assert controller.twist(np.array([0.0, 1.5, 0.0]), None) == (
        'twist_cmd ignored: unitless components must be within [-1, 1] (command_in_type unitless; '
        'got [0.0, 1.5, 0.0])')
    assert 'unitless components must be within [-1, 1]' in controller.joint_jog(['joint1'], np.array([2.0]))
    assert controller.command is None and controller.refusals.count == 2
    speed = make(krpm4, clock)  # speed_units: the same numbers are m/s and rad/s
    assert speed.twist(np.array([0.0, 1.5, 0.0]), None) is None


@pytest.mark.parametrize('override', [0.25, 0.0])
def test_the_speed_override_scales_twists_poses_and_jogs_live(krpm4, clock, override):
    controller = make(krpm4, clock, acceleration_limits=[np.inf] * krpm4.n)
    twist = np.array([0.05, 0.02, 0.1])
    controller.twist(twist, None)
    np.testing.assert_allclose(hand_velocity(controller, clock), twist, atol=1e-12)
    controller.configure({**controller.parameters, 'speed_override': override})  # ros2 param set, live
    np.testing.assert_allclose(hand_velocity(controller, clock), override * twist, atol=1e-12)
    controller.joint_jog(['joint3'], np.array([0.4]))
    assert fed(controller, clock).tick(clock()).rates[2] == pytest.approx(override * 0.4)
    target = planar_pose(*(task_vector(krpm4, forward_kinematics(krpm4, krpm4.default_positions)) + [0.01, 0, 0]))
    controller.pose(target, None)
    full = make(krpm4, clock, acceleration_limits=[np.inf] * krpm4.n)
    full.pose(target, None)
    np.testing.assert_allclose(hand_velocity(controller, clock), override * hand_velocity(full, clock), atol=1e-12)


def test_the_speed_override_leaves_an_executing_plan_as_timed(krpm4, clock):
    controller = make(krpm4, clock, acceleration_limits=[np.inf] * krpm4.n, speed_override=0.0)
    q = fed(controller, clock).q
    path = still_path(q, 1.0)
    path.positions[1] = q + 0.1
    controller.execute(path, forward_kinematics(krpm4, q + 0.1), lambda: None)
    clock.t += 0.5
    assert np.all(fed(controller, clock).tick(clock()).rates > 0.0)
