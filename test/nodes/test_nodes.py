"""rrl_node and mock_arm_node as separate processes, driven through their ROS interface."""

import math
import signal
import time

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import (arm_and_rrl_node, holds, more_joint_states, move_to, positions, set_parameter, stamps,
                          start_move_to, stream, twist, wait_for)

from geometry_msgs.msg import PoseStamped, TwistStamped  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.msg import Status
from krpm_interfaces.srv import MoveTo, ResetJoints
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from rcl_interfaces.srv import GetParameters
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_srvs.srv import Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.harness.processes import process_state, subscribed
from krpm_ros.nodes.conversions import pose_to_msg
from krpm_ros.nodes.rrl_node import JOINT_STATES_QOS
from krpm_ros.core.kinematics import forward_kinematics, planar_pose, task_vector
from krpm_ros.core.status import Code

ARM_FILE = str(CONFIG / 'krpm4_fig4.yaml')  # joint 3 limited at -100 deg (Figure 4)
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)


@pytest.fixture(scope='module')
def ros(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('node_logs'), ARM_FILE,
                          rrl_params={'rate': 100.0, 'algorithm': 'graded', 'pose_gain': 5.0}) as client:
        client.every_command = client.record(Float64MultiArray, '/velocity_controller/commands')  # never cleared
        # the same commands with the time rrl_node sent each (its middleware's stamp), taken when asked
        client.sent_commands = client.tap(Float64MultiArray, '/velocity_controller/commands')
        client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        client.pose_pub = client.node.create_publisher(PoseStamped, '/rrl_node/pose_cmd', 10)
        client.js_pub = client.node.create_publisher(JointState, '/joint_states', 10)
        yield client
        every = np.array([m.data for m in client.every_command.snapshot()])
        assert len(every) > 100
        assert np.all(np.isfinite(every)), 'a command was NaN or inf'
        assert np.all(np.abs(every) <= ARM.velocity_limits * (1 + 1e-9)), 'a command exceeded a velocity limit'


@pytest.fixture
def fresh(ros):
    """Stop rrl_node, put the mock arm back at the Figure 4 start, forget old messages."""
    ros.call(Trigger, '/rrl_node/stop', Trigger.Request())
    assert ros.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request(positions=START.tolist())).success
    # joint_states come in order: once one is at the start, none from before the reset is still to come
    wait_for(lambda: holds(ros.joint_states.last(), ARM.joint_names, START), 5,
             'no joint_states at the start after reset')
    for recorder in (ros.joint_states, ros.commands, ros.status):
        recorder.clear()
    # no command to wait for: idle, rrl_node sends halt_messages zeros and then nothing
    wait_for(lambda: len(ros.joint_states.snapshot()) > 5 and ros.status.last() is not None, 5,
             'no joint_states or status after reset')
    return ros


def hand(msg):
    """Task vector (X, Z, P) of a JointState of the mock arm."""
    return task_vector(ARM, forward_kinematics(ARM, positions([msg], ARM.joint_names)[0]))


def test_figure4_move_to_keeps_the_limit_and_reaches_the_target(fresh):
    response = move_to(fresh, planar_pose(3, 0, 0))
    assert response.success, response.message
    assert response.code == Code.OK and response.nr_iterations > 0
    assert len(response.trajectory.points) == len(response.hand_path) >= 81
    assert response.limit_margins[2] > 0 and response.max_path_deviation < 0.02
    q = positions(fresh.joint_states.snapshot(), ARM.joint_names)
    assert np.degrees(q[:, 2]).min() >= -100.0  # the mock arm's joint 3 never passed the limit
    assert np.degrees(q[:, 2]).min() < -90.0  # ...and it did work inside the tolerance zone

    def error():  # of the hand in the last recorded joint_states (this process's recorder may lag the arm)
        x = hand(fresh.joint_states.last())
        return max(np.linalg.norm(x[:2] - [3, 0]), abs(x[2]))
    wait_for(lambda: error() < 1e-6, 10, lambda: f'the recorded hand did not arrive at (3, 0, 0): error {error():.3g}')
    assert response.position_error < 1e-6 and response.orientation_error < 1e-6


def test_move_to_without_the_trajectory_answers_the_same_plan_and_still_executes_it(fresh):
    full = move_to(fresh, planar_pose(3, 0, 0), execute=False)
    short = move_to(fresh, planar_pose(3, 0, 0), execute=False, omit_trajectory=True)
    assert full.success and short.success, (full.message, short.message)
    assert len(full.trajectory.points) == len(full.hand_path) >= 81
    assert not short.trajectory.points and not short.hand_path
    assert (short.nr_iterations, list(short.limit_margins), short.max_path_deviation) == (
        full.nr_iterations, list(full.limit_margins), full.max_path_deviation)
    executed = move_to(fresh, planar_pose(3, 0, 0), omit_trajectory=True)
    assert executed.success and not executed.trajectory.points, executed.message
    assert executed.position_error < 1e-6 and executed.orientation_error < 1e-6


def test_constant_twist_moves_the_hand_at_that_speed(fresh):
    t_end = time.monotonic() + 2.0
    while time.monotonic() < t_end:
        fresh.twist_pub.publish(twist(x=0.1))
        time.sleep(0.02)
    msgs = fresh.joint_states.snapshot()
    t = stamps(msgs)
    x = np.array([hand(m) for m in msgs])
    steady = t > t[0] + 0.5  # past the ramp up within acceleration_limits
    # The hand's velocity over each step of the arm while it moves: a busy machine may hold this process's
    # twist stream, or rrl_node, back past a command timeout (the arm then stops, as it must), which is no
    # fault of the speed it moves at.
    v = np.diff(x[steady], axis=0) / np.diff(t[steady])[:, None]
    moving = np.abs(v[:, 0]) > 0.01
    assert moving.mean() > 0.8, f'the hand moved in only {moving.mean():.0%} of the steps'
    vx, vz, vp = np.median(v[moving], axis=0)
    assert vx == pytest.approx(0.1, rel=0.02)
    assert abs(vz) < 0.002 and abs(vp) < 0.002


def test_a_unitless_twist_moves_at_its_scale_times_the_speed_override(fresh):
    # As a joystick teleop node drives it: axes in [-1, 1]; the scale and a live override set with ros2 param set
    for name, value in (('command_in_type', 'unitless'), ('scale_linear', 0.2), ('speed_override', 0.25)):
        assert set_parameter(fresh, name, value).successful
    try:
        stream(fresh.twist_pub, twist(x=1.0), 2.0)
    finally:
        for name, value in (('command_in_type', 'speed_units'), ('scale_linear', 0.2), ('speed_override', 1)):
            assert set_parameter(fresh, name, value).successful  # 1: an integer, as people type it
    msgs = fresh.joint_states.snapshot()
    t = stamps(msgs)
    x = np.array([hand(m) for m in msgs])
    steady = t > t[0] + 0.5
    v = np.diff(x[steady], axis=0) / np.diff(t[steady])[:, None]
    moving = np.abs(v[:, 0]) > 0.01
    assert moving.mean() > 0.6, f'the hand moved in only {moving.mean():.0%} of the steps'
    assert np.median(v[moving, 0]) == pytest.approx(0.2 * 0.25, rel=0.02)


def test_twist_stops_within_the_command_timeout(fresh):
    params = fresh.call(GetParameters, '/rrl_node/get_parameters',
                        GetParameters.Request(names=['command_timeout', 'rate'])).values
    timeout, rate = params[0].double_value, params[1].double_value
    fresh.sent_commands.clear()
    sent = time.time_ns()
    fresh.twist_pub.publish(twist(x=0.1))

    def idle_after_stale():  # the stale twist said, and a status after it (however long a loaded machine takes)
        said = [k for k, s in enumerate(fresh.status.snapshot()) if s.code == Code.STALE_COMMAND]
        return bool(said) and len(fresh.status.snapshot()) > said[-1] + 1
    wait_for(idle_after_stale, 10, 'the stale twist was not said in ~/status')

    def moved_and_stopped():
        """When rrl_node sent its first moving command and the first zero after it, s after the twist (when it
        sent them, not when this process, which a loaded machine may hold up, took them); None until both came
        (a topic's messages may come after another topic's later ones)."""
        fresh.sent_commands.take()
        timed = [(m, (when - sent) / 1e9) for m, when, _ in fresh.sent_commands.messages if when > sent]
        moving = [t for m, t in timed if np.any(m.data)]
        stopped = [t for m, t in timed if moving and t > moving[0] and not np.any(m.data)]
        return (moving[0], stopped[0]) if stopped else None
    wait_for(lambda: moved_and_stopped() is not None, 5, 'the twist was not followed, or not stopped')
    _, stopped = moved_and_stopped()
    # The command ends command_timeout after the twist's stamp, seen at the next control period;
    # 0.05 s more for the twist's trip through the transport and a tick that comes late.
    assert stopped <= timeout + 1.0 / rate + 0.05, f'stopped {stopped:.3f} s after the twist'
    assert stopped >= timeout - 0.05  # ...and not before its time
    said = [s.message for s in fresh.status.snapshot() if s.code == Code.STALE_COMMAND]
    assert len(said) == 1 and said[0].startswith('stopped: twist stale for ')  # once, then idle
    status = fresh.status.last()
    assert (status.mode, status.code, status.message) == (Status.MODE_IDLE, Code.OK, 'idle')
    assert np.all(np.array(fresh.commands.last().data) == 0.0)
    moving = positions(fresh.joint_states.snapshot()[-20:], ARM.joint_names)
    assert np.ptp(moving, axis=0).max() < 1e-9  # the arm holds still


def test_pose_target_is_reached(fresh):
    target = planar_pose(2.5, -1.5, 0.3)
    msg = PoseStamped(pose=pose_to_msg(*target))
    msg.header.frame_id = 'base_link'
    t_end = time.monotonic() + 6.0
    while time.monotonic() < t_end:
        fresh.pose_pub.publish(msg)
        time.sleep(0.05)
        status = fresh.status.last()
        if status is not None and status.message == 'at the pose target':
            break
    x = hand(fresh.joint_states.last())
    np.testing.assert_allclose(x, [2.5, -1.5, 0.3], atol=1e-5)


def test_bad_twists_are_refused_and_counted(fresh):
    before = fresh.status.last().bad_messages
    for bad in (twist(x=math.nan), twist(x=0.1, frame='world'), twist(x=math.inf)):
        fresh.twist_pub.publish(bad)
    off_plane = twist(x=0.1)
    off_plane.twist.linear.y = 0.1
    fresh.twist_pub.publish(off_plane)
    wait_for(lambda: fresh.status.last().bad_messages >= before + 4, 3, 'bad twists not counted')
    assert fresh.status.last().mode == Status.MODE_IDLE
    assert not any(np.any(m.data) for m in fresh.commands.snapshot())  # none moved the arm


def test_bad_joint_states_are_ignored(fresh):
    before = fresh.status.last().bad_messages
    names = list(ARM.joint_names)
    bad = [JointState(name=names[:3], position=[0.0] * 3),  # a joint missing
           JointState(name=names, position=[0.0, math.nan, 0.0, 0.0]),
           JointState(name=names, position=[0.0] * 3),  # lengths disagree
           JointState(name=names + [names[0]], position=[0.0] * 5)]  # duplicated
    for msg in bad:  # at once: rrl_node's queue holds a tick's worth (the mock's 5 and these), each one checked
        fresh.js_pub.publish(msg)
    wait_for(lambda: fresh.status.last().bad_messages >= before + 4, 3, 'bad joint states not counted')
    response = move_to(fresh, planar_pose(3, 0, 0), execute=False)  # it plans from the real state
    assert response.success
    np.testing.assert_allclose(response.trajectory.points[0].positions, START, atol=1e-6)


@pytest.mark.parametrize('fields, code, words', [
    (dict(target=planar_pose(5, 0, 0)), Code.OUT_OF_REACH, 'out of reach'),
    (dict(steps=0), Code.INVALID_REQUEST, 'steps must be 1..'),
    (dict(steps=10 ** 9), Code.INVALID_REQUEST, 'steps must be 1..'),
    (dict(algorithm='fastest'), Code.INVALID_REQUEST, "unknown weighting algorithm 'fastest'"),
    (dict(abig=math.nan), Code.INVALID_REQUEST, 'abig must be'),
    (dict(abig=0.5), Code.INVALID_REQUEST, 'abig must be a finite number >= 1'),
    (dict(tolerance=-1.0), Code.INVALID_REQUEST, 'tolerance must be'),
])
def test_bad_move_to_is_refused_and_nothing_moves(fresh, fields, code, words):
    args = dict(target=planar_pose(3, 0, 0), steps=80, algorithm='graded', execute=True)
    args.update(fields)
    response = move_to(fresh, **args)
    assert not response.success and response.code == code and words in response.message, response.message
    more_joint_states(fresh, 100)  # 0.2 s of the mock arm at its 500 Hz
    q = positions(fresh.joint_states.snapshot(), ARM.joint_names)
    assert np.abs(q - START).max() < 1e-9


def test_plan_past_a_limit_falls_back_to_joint_space_or_is_refused(fresh):
    # Figure 4 without avoidance takes joint 3 past its -100 deg limit.
    response = move_to(fresh, planar_pose(3, 0, 0), algorithm='none', execute=False)
    assert response.success and 'joint3 passes its reach limit' in response.message, response.message
    assert 'moved in joint space' in response.message
    planned = np.array([point.positions for point in response.trajectory.points])
    assert np.all(planned >= ARM.lower) and np.all(planned <= ARM.upper)
    assert set_parameter(fresh, 'fallback', 'none').successful
    try:
        response = move_to(fresh, planar_pose(3, 0, 0), algorithm='none', execute=True)
    finally:
        assert set_parameter(fresh, 'fallback', 'joint_space').successful
    assert not response.success and response.code == Code.LIMIT_VIOLATED
    assert 'joint3 passes its reach limit' in response.message
    more_joint_states(fresh, 100)  # 0.2 s of the mock arm at its 500 Hz
    assert np.abs(positions(fresh.joint_states.snapshot(), ARM.joint_names) - START).max() < 1e-9
    assert 'fallback must be one of none, joint_space' in set_parameter(fresh, 'fallback', 'rrt').reason


def test_nan_pose_in_move_to(fresh):
    bad = MoveTo.Request(steps=80, execute=True)
    bad.target.position.x = math.nan
    bad.target.orientation.w = 1.0
    response = fresh.call(MoveTo, '/rrl_node/move_to', bad)
    assert not response.success and response.code == Code.INVALID_REQUEST and 'NaN' in response.message


def start_figure4_move(ros):
    """Call move_to (Figure 4, executed) without waiting; returns the client and the future once it runs."""
    return start_move_to(ros, planar_pose(3, 0, 0))


def test_second_move_to_while_executing_is_busy(fresh):
    first, future = start_figure4_move(fresh)
    second = move_to(fresh, planar_pose(2.5, -1, 0))
    assert not second.success and second.code == Code.BUSY and 'busy' in second.message
    wait_for(future.done, 30, 'first move did not finish')
    assert future.result().success  # the first was not disturbed
    fresh.node.destroy_client(first)


def test_stop_aborts_an_executing_move(fresh):
    client, future = start_figure4_move(fresh)
    assert fresh.call(Trigger, '/rrl_node/stop', Trigger.Request()).success
    wait_for(future.done, 5, 'aborted move did not answer')
    assert not future.result().success and future.result().code == Code.ABORTED
    wait_for(lambda: np.all(np.array(fresh.commands.last().data) == 0.0), 5, 'the arm was not commanded to stop')
    fresh.node.destroy_client(client)


def test_parameters_are_checked_and_changeable_at_run_time(fresh):
    refused = set_parameter(fresh, 'algorithm', 'fastest')
    assert not refused.successful and "unknown weighting algorithm 'fastest'" in refused.reason
    assert not set_parameter(fresh, 'rate', 1e6).successful  # outside its range
    assert not set_parameter(fresh, 'abig', 'big').successful  # wrong type
    assert fresh.status.last().algorithm == 'graded'  # the old value kept
    assert set_parameter(fresh, 'algorithm', 'tolerance_release').successful
    wait_for(lambda: fresh.status.last().algorithm == 'tolerance_release', 2, 'algorithm not changed')
    assert set_parameter(fresh, 'rate', 200.0).successful
    wait_for(lambda: fresh.status.last().loop_rate > 150, 4, 'rate not changed')
    assert set_parameter(fresh, 'algorithm', 'graded').successful and set_parameter(fresh, 'rate', 100.0).successful


def test_the_mock_refuses_to_start_or_reset_outside_the_reach_limits_naming_the_joint(fresh):
    beyond = START.copy()
    beyond[2] = ARM.lower[2] - 0.1  # joint 3 below its -100 deg limit
    response = fresh.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request(positions=beyond.tolist()))
    assert not response.success
    assert response.message.startswith('reset refused, as initial_positions would be: initial_positions [')
    assert response.message.endswith(']: joint3 outside the reach limits')
    assert not set_parameter(fresh, 'initial_positions', beyond.tolist(), node='/mock_arm_node').successful


def test_stale_joint_states_stop_the_arm(fresh):
    stream(fresh.twist_pub, twist(x=0.05), 0.5)
    assert np.any(fresh.commands.last().data), 'the twist did not move the arm'
    fresh.mock.process.send_signal(signal.SIGSTOP)  # the arm goes silent
    try:  # the twist still fresh: only the silent arm stops it
        wait_for(lambda: process_state(fresh.mock.process.pid) == 'T', 5, 'the mock did not stop')
        heard, statuses = len(fresh.joint_states.snapshot()), len(fresh.status.snapshot())
        stream(fresh.twist_pub, twist(x=0.05), 5.0, until=lambda: fresh.status.last().code == Code.STALE_JOINT_STATE)

        def why():  # the codes rrl_node reported meanwhile, and whether joint_states came all the same
            codes = [Code(m.code).name for m in fresh.status.snapshot()[statuses:]]
            return (f'stale joint states not reported; statuses since the stop: {codes[:3]}...{codes[-3:]} '
                    f'({len(codes)}), joint_states heard since: {len(fresh.joint_states.snapshot()) - heard}')
        assert fresh.status.last().code == Code.STALE_JOINT_STATE, why()
        wait_for(lambda: not np.any(fresh.commands.last().data), 1, 'no zero command for the silent arm')
    finally:
        fresh.mock.process.send_signal(signal.SIGCONT)
    wait_for(lambda: fresh.status.last().code != Code.STALE_JOINT_STATE, 3, 'did not resume')


def test_the_arm_and_its_command_interface_are_read_only_at_run_time(fresh):
    # Fixed at start (README: "the read-only parameter command_interface"), as ros2 param set finds them
    for name, value in (('command_interface', 'position'), ('arm_file', 'panda.yaml'), ('base_link', 'world')):
        result = set_parameter(fresh, name, value)
        assert not result.successful and result.reason == f'Trying to set a read-only parameter: {name}.', name
    got = fresh.call(GetParameters, '/rrl_node/get_parameters', GetParameters.Request(names=['command_interface']))
    assert got.values[0].string_value == 'velocity'


@pytest.mark.parametrize('node, topic, reliability', [
    ('rrl_node', '/joint_states', ReliabilityPolicy.BEST_EFFORT),  # sensor data: hears reliable and best effort
    ('rrl_node', '/rrl_node/twist_cmd', ReliabilityPolicy.RELIABLE),
    ('rrl_node', '/rrl_node/pose_cmd', ReliabilityPolicy.RELIABLE),
    ('rrl_node', '/rrl_node/joint_jog', ReliabilityPolicy.RELIABLE),
    ('rrl_node', '/rrl_node/posture', ReliabilityPolicy.RELIABLE),
    ('rrl_node', '/collision_object', ReliabilityPolicy.RELIABLE),
    ('mock_arm_node', '/velocity_controller/commands', ReliabilityPolicy.RELIABLE),
    ('mock_arm_node', '/position_controller/commands', ReliabilityPolicy.RELIABLE),
    ('mock_arm_node', '/joint_trajectory_controller/joint_trajectory', ReliabilityPolicy.RELIABLE)])
def test_the_subscriptions_have_the_qos_the_readme_gives(ros, node, topic, reliability):
    # As the graph shows them to another node (ros2 topic info -v): depth is not discovered, reliability and
    # durability are
    def subscription():
        found = [i for i in ros.node.get_subscriptions_info_by_topic(topic) if i.node_name == node]
        return found[0] if found else None
    wait_for(subscription, 10, f'{node} on {topic} not discovered')
    qos = subscription().qos_profile
    assert (qos.reliability, qos.durability) == (reliability, DurabilityPolicy.VOLATILE)
    if topic == '/joint_states':
        assert JOINT_STATES_QOS.depth == 50  # deeper than sensor data's 5: a held-back loop reads each


def test_robot_description_is_subscribed_only_with_robot_description_topic(ros):
    # README: `robot_description` (sub) only with `robot_description_topic: true` (here false, the default).  A
    # node announces its endpoints in the order it makes them, and that subscription would come before the arm's
    # (it brings the arm): once the later twist_cmd subscription is seen, so would it be
    wait_for(lambda: subscribed(ros.node, '/rrl_node/twist_cmd', 'rrl_node'), 10,
             'rrl_node on /rrl_node/twist_cmd not discovered')
    assert not subscribed(ros.node, '/robot_description', 'rrl_node')


def test_the_command_topic_is_published_reliable_and_volatile(ros):
    # README: velocity_controller/commands, reliable, volatile (as a forward_command_controller takes it)
    def publisher():
        found = [i for i in ros.node.get_publishers_info_by_topic('/velocity_controller/commands')
                 if i.node_name == 'rrl_node']
        return found[0] if found else None
    wait_for(publisher, 10, 'rrl_node on /velocity_controller/commands not discovered')
    qos = publisher().qos_profile
    assert (qos.reliability, qos.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
