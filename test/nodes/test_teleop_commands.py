"""Teleoperation commands through rrl_node's ROS interface (processes, on the 7-joint Panda): twists and poses
in the frames of the arm's chain, ~/joint_jog, the latched pose goal, and bad ones refused in words."""

import numpy as np
import pytest

from conftest import CONFIG
from ros_support import (arm_and_rrl_node, get_parameter, in_mode, matched, move_to, parameters, positions, stamp_key,
                         stamps, start_move_to, stream, wait_for)

from builtin_interfaces.msg import Time  # noqa: E402 (ros_support sets the environment)
from control_msgs.msg import JointJog
from geometry_msgs.msg import PoseStamped, TwistStamped
from krpm_interfaces.msg import Status
from krpm_interfaces.srv import ResetJoints
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import forward_kinematics
from krpm_ros.core.status import Code
from krpm_ros.nodes.conversions import pose_to_msg

ARM_FILE = str(CONFIG / 'panda.yaml')
ARM = load_arm(ARM_FILE)
# The tool tilted off every base axis (Franka's ready pose points it straight down).
TILTED = ARM.default_positions + np.array([0.3, 0.2, -0.3, 0.3, 0.4, -0.2, 0.5])
J4 = ARM.joint_names.index('panda_joint4')


@pytest.fixture(scope='module')
def ros(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('node_logs'), ARM_FILE) as client:
        client.joint_commands = client.record(JointState, '/rrl_node/joint_command')
        client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        client.pose_pub = client.node.create_publisher(PoseStamped, '/rrl_node/pose_cmd', 10)
        client.jog_pub = client.node.create_publisher(JointJog, '/rrl_node/joint_jog', 10)
        client.posture_pub = client.node.create_publisher(JointState, '/rrl_node/posture', 10)
        client.markers = client.record(MarkerArray, '/rrl_node/markers')
        wait_for(lambda: all(p.get_subscription_count() > 0 for p in (client.twist_pub, client.pose_pub,
                                                                      client.jog_pub, client.posture_pub)), 15,
                 'commands not subscribed')
        yield client


def at(ros, q):
    """rrl_node stopped, the mock arm at q, old messages forgotten; the joints once they are there."""
    ros.call(Trigger, '/rrl_node/stop', Trigger.Request())
    assert ros.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request(positions=list(q))).success
    wait_for(lambda: in_mode(ros, Status.MODE_IDLE), 5, 'rrl_node not idle')
    for recorder in (ros.joint_states, ros.commands, ros.joint_commands, ros.status, ros.markers):
        recorder.clear()
    wait_for(lambda: ros.joint_states.last() is not None and ros.status.last() is not None, 5, 'no joint_states')
    return joints(ros)


def joints(ros):
    return positions([ros.joint_states.last()], ARM.joint_names)[0]


def said(ros, text, publish, seconds=5.0):
    """Publish (publish()) until ~/status says `text`; the status that said it."""
    wait_for(lambda: publish() or (ros.status.last() is not None and text in ros.status.last().message), seconds,
             lambda: f'the status did not say {text!r}: {ros.status.last().message!r}')
    return ros.status.last()


def angle_deg(a, b):
    return np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0)))


def jog(names, velocities=(), displacements=(), duration=0.0):
    """A control_msgs/JointJog as MoveIt Servo's clients send it."""
    return JointJog(joint_names=names, velocities=[float(v) for v in velocities],
                    displacements=[float(d) for d in displacements], duration=float(duration))


def test_a_tool_frame_twist_along_tool_z_moves_the_hand_along_the_tools_z_axis(ros):
    q0 = at(ros, TILTED)
    start = forward_kinematics(ARM, q0)
    msg = TwistStamped()
    msg.header.frame_id = ARM.tip_frame
    msg.twist.linear.z = 0.05
    stream(ros.twist_pub, msg, 1.0)
    wait_for(lambda: ros.status.last().mode == Status.MODE_IDLE, 5, 'the twist did not stop')
    end = forward_kinematics(ARM, joints(ros))
    moved = end.position - start.position
    assert np.linalg.norm(moved) > 0.03  # about 1 s at 0.05 m/s
    assert angle_deg(moved, start.rotation[:, 2]) < 1.0
    assert angle_deg(end.rotation[:, 2], start.rotation[:, 2]) < 1.0  # no turn was asked


def test_a_frame_outside_the_chain_is_refused_with_the_frames_accepted(ros):
    at(ros, TILTED)
    msg = TwistStamped()
    msg.header.frame_id = 'world'
    msg.twist.linear.z = 0.05
    status = said(ros, "frame 'world' is not a frame of the arm's chain", lambda: ros.twist_pub.publish(msg))
    assert status.code == Code.BAD_INPUT
    assert 'accepted: panda_link0, panda_link1, panda_link2, panda_link3, panda_link4, panda_link5, panda_link6, ' \
           'panda_link7, panda_link8' in status.message
    assert not any(np.any(m.data) for m in ros.commands.snapshot())


def test_a_pose_in_the_tool_frame_is_reached_from_where_the_tool_was(ros):
    q0 = at(ros, TILTED)
    start = forward_kinematics(ARM, q0)
    msg = PoseStamped(pose=pose_to_msg(np.array([0.0, 0.0, 0.04]), np.eye(3)))  # 4 cm ahead of the tool
    msg.header.frame_id = ARM.tip_frame
    with parameters(ros, latch_pose=True):
        ros.pose_pub.publish(msg)  # once: latched
        wait_for(lambda: any(s.message.startswith('pose goal reached in ') for s in ros.status.snapshot()), 15,
                 lambda: f'not reached: {ros.status.last().message!r}')
        end = forward_kinematics(ARM, joints(ros))
    target = start.position + 0.04 * start.rotation[:, 2]
    assert np.linalg.norm(end.position - target) < 1e-3
    reached = [s for s in ros.status.snapshot() if s.message.startswith('pose goal reached in ')]
    assert len(reached) == 1 and (reached[0].mode, reached[0].code) == (Status.MODE_IDLE, Code.OK)


@pytest.mark.parametrize('header', [Header(), Header(frame_id='world', stamp=Time(sec=1))],
                         ids=['no header', 'a frame outside the chain, stamped in 1970'])
def test_a_joint_jog_moves_the_named_joint_and_the_others_hold(ros, header):
    # README (Joint jog): "The header is not used (as MoveIt Servo does not use it)"
    q0 = at(ros, TILTED)
    msg = jog(['panda_joint4'], [0.3])
    msg.header = header
    stream(ros.jog_pub, msg, 0.5)
    assert any(s.mode == Status.MODE_JOINT_JOG for s in ros.status.snapshot())
    wait_for(lambda: ros.status.last().mode == Status.MODE_IDLE, 5, 'the jog did not stop')
    q = joints(ros)
    assert q[J4] - q0[J4] > 0.1
    np.testing.assert_allclose(np.delete(q, J4), np.delete(q0, J4), atol=1e-9)


def test_a_displacement_jog_moves_the_joint_by_it_in_its_duration_once(ros):
    q0 = at(ros, TILTED)
    ros.jog_pub.publish(jog(['panda_joint4'], displacements=[0.2], duration=0.5))  # one message, no stream
    wait_for(lambda: any(s.message.startswith('joint_jog displacements done: their duration 0.5 s is over')
                         for s in ros.status.snapshot()), 5,
             lambda: f'the jog did not end: {ros.status.last().message!r}')
    wait_for(lambda: ros.status.last().mode == Status.MODE_IDLE and not ros.joint_states.last().velocity[J4], 5,
             'the arm did not stop')
    moved = joints(ros)[J4] - q0[J4]
    print(f'\nasked 0.2 rad in 0.5 s: moved {moved:.4f} rad (the acceleration ramps in and out shift it)')
    assert moved == pytest.approx(0.2, abs=0.01)
    np.testing.assert_allclose(np.delete(joints(ros), J4), np.delete(q0, J4), atol=1e-9)


def test_jogging_into_a_reach_limit_stops_on_it_and_jogging_away_is_free(ros):
    upper = ARM.upper[J4]
    q0 = TILTED.copy()
    q0[J4] = upper - 0.15
    at(ros, q0)
    stream(ros.jog_pub, jog(['panda_joint4'], [0.6]), 1.0)  # 0.6 rad in 1 s: four times the way to the limit
    commanded = [c.velocity[J4] for c in ros.joint_commands.snapshot()]
    assert max(commanded) == pytest.approx(0.6)
    assert commanded[-1] == pytest.approx(0.0, abs=1e-6)  # rrl_node itself stops the joint at the limit
    assert joints(ros)[J4] == pytest.approx(upper, abs=1e-3)
    stream(ros.jog_pub, jog(['panda_joint4'], [-0.6]), 0.5)
    wait_for(lambda: ros.status.last().mode == Status.MODE_IDLE, 5, 'the jog did not stop')
    assert joints(ros)[J4] < upper - 0.15


@pytest.mark.parametrize('algorithm', ['none', 'graded'])
def test_a_twist_that_needs_joints_past_their_limits_never_pushes_one_there(ros, algorithm):
    # The hand turned about its own z axis at 1 rad/s: joints reach their limits within seconds
    at(ros, ARM.default_positions)
    turn = TwistStamped()
    turn.header.frame_id, turn.twist.angular.z = 'panda_link8', 1.0
    with parameters(ros, algorithm=algorithm):
        stream(ros.twist_pub, turn, 6.0)
    pairs = matched(ros.joint_states.snapshot(), ros.joint_commands.snapshot(), ARM.joint_names)
    q, w = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    # On a limit: within a nanoradian (a joint braking onto it closes half the gap a period at the end)
    on_upper, on_lower = q >= ARM.upper - 1e-9, q <= ARM.lower + 1e-9
    assert len(pairs) > 200 and (on_upper | on_lower).any(), 'no joint reached a limit: the test tests nothing'
    # Pushing: a joint exactly on its limit driven out, or any command that would take one past it in a period
    step = w / 100.0  # a period of rrl_node's default rate
    bad = (((q >= ARM.upper) & (w > 0.0)) | ((q <= ARM.lower) & (w < 0.0)) | (q + step > ARM.upper + 1e-12)
           | (q + step < ARM.lower - 1e-12))
    pushing = bad.any(axis=1)
    named = {ARM.joint_names[i] for i in np.flatnonzero((on_upper | on_lower).any(axis=0))}
    print(f'{algorithm}: {pushing.sum()} of {len(pairs)} commands pushed a joint on its limit out or past it; '
          f'joints on a limit {sorted(named)}')
    which = [(k, i, q[k, i] - ARM.lower[i], ARM.upper[i] - q[k, i], w[k, i]) for k, i in zip(*np.nonzero(bad))]
    assert not pushing.any(), (f'{pushing.sum()} of {len(pairs)} commands pushed a joint on its limit out or past it; '
                               f'(command, joint, q - lower, upper - q, w): {which[:5]}')
    held = [s.message for s in ros.status.snapshot() if s.code == Code.JOINT_BOUND]
    assert held and all(any(name in m for m in held) for name in named), (named, held[-3:])


@pytest.mark.parametrize('msg, words', [
    (jog(['panda_joint9'], [0.1]), "joint_jog ignored: unknown joints ['panda_joint9'] (the arm's: panda_joint1, "),
    (jog(['panda_joint2'], [float('nan')]), 'joint_jog ignored: NaN or infinite velocities'),
    (jog(['panda_joint2', 'panda_joint3'], [0.1]), 'joint_jog ignored: 2 names but 1 velocities'),
    (jog(['panda_joint2'], [0.1], [0.1], 1.0), 'joint_jog ignored: both velocities and displacements'),
    (jog(['panda_joint2'], displacements=[0.1]), 'joint_jog ignored: displacements need a duration > 0 s'),
])
def test_a_bad_joint_jog_is_refused_in_words_and_nothing_moves(ros, msg, words):
    at(ros, TILTED)
    status = said(ros, words, lambda: ros.jog_pub.publish(msg))
    assert status.code == Code.BAD_INPUT
    assert not any(np.any(m.data) for m in ros.commands.snapshot())


def test_a_joint_jog_while_a_move_to_executes_is_ignored_in_words(ros):
    q0 = at(ros, TILTED)
    hand = forward_kinematics(ARM, q0)
    client, future = start_move_to(ros, (hand.position + [0.0, 0.0, 0.1], hand.rotation))
    wait_for(lambda: ros.jog_pub.publish(jog(['panda_joint1'], [0.5])) or future.done()
             or 'executing move_to: command ignored (joint_jog; call ~/stop to abort)' in ros.rrl.output(), 15,
             'the jog was not refused in the log')
    assert not future.done() or future.result().success
    wait_for(future.done, 30, 'move_to did not end')
    ros.node.destroy_client(client)
    assert future.result().success, future.result().message
    assert 'executing move_to: command ignored (joint_jog; call ~/stop to abort)' in ros.rrl.output()
    assert not any(s.mode == Status.MODE_JOINT_JOG for s in ros.status.snapshot())


def test_a_posture_sent_on_its_topic_turns_the_arm_toward_it_while_the_hand_holds(ros):
    q0 = at(ros, TILTED)
    posture = q0 + np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0])  # joint 3 on: the others follow to hold the hand
    hold = PoseStamped(pose=pose_to_msg(*forward_kinematics(ARM, q0)))
    with parameters(ros, posture_gain=2, posture=ARM.default_positions.tolist()):  # 2: an integer, as people type it
        ros.posture_pub.publish(JointState(name=list(ARM.joint_names), position=posture.tolist()))
        wait_for(lambda: np.allclose(get_parameter(ros, 'posture'), posture), 10, 'the posture parameter was not set')
        stream(ros.pose_pub, hold, 3.0)
        outside = 'posture ignored: posture ['
        wait_for(lambda: ros.posture_pub.publish(JointState(name=['panda_joint4'], position=[0.5])) or
                 outside in ros.rrl.output(), 10, 'a posture outside the reach limits was not refused')
        assert 'panda_joint4 outside the reach limits' in ros.rrl.output()
        np.testing.assert_allclose(get_parameter(ros, 'posture'), posture)  # the refused one changed nothing
    q = joints(ros)
    hand_moved = np.linalg.norm(forward_kinematics(ARM, q).position - forward_kinematics(ARM, q0).position)
    print(f'joint 3 turned {q[2] - q0[2]:.3f} rad toward the posture, the posture error from 0.5 to '
          f'{np.linalg.norm(q - posture):.3f} rad, the hand {hand_moved * 1e3:.2f} mm off')
    assert q[2] - q0[2] > 0.05 and np.linalg.norm(q - posture) < 0.47
    assert hand_moved < 1e-3


def test_a_position_only_move_to_reaches_the_position_and_leaves_the_orientation_free(ros):
    q0 = at(ros, TILTED)
    start = forward_kinematics(ARM, q0)
    target = (start.position + [0.05, -0.05, -0.1], np.eye(3))  # the tool pointing up: not asked for
    response = move_to(ros, target, task_axes='position')
    assert response.success and response.code == Code.OK, response.message
    assert response.position_error <= 1e-6 and response.orientation_error == 0.0  # over the axes controlled
    end = forward_kinematics(ARM, joints(ros))
    np.testing.assert_allclose(end.position, target[0], atol=1e-5)
    assert angle_deg(end.rotation[:, 2], start.rotation[:, 2]) < 30.0  # the tool turned little, not up
    refused = move_to(ros, target, task_axes='yaw')
    assert refused.code == Code.INVALID_REQUEST and refused.message.startswith("task_axes: unknown axis 'yaw'")


def marker_stamps(arrays):
    return stamps([a.markers[0] for a in arrays])


def marker(array, name):
    return next(m for m in array.markers if m.ns == name)


def test_markers_draw_the_arm_its_joints_by_limit_margin_and_the_move_to_plan_at_marker_rate(ros):
    q0 = TILTED.copy()
    q0[J4] = ARM.upper[J4] - 0.01  # 0.01 rad from its limit: red; the others are far from theirs
    at(ros, q0)
    hand = forward_kinematics(ARM, q0)
    target = hand.position + [0.0, 0.05, 0.0]
    assert move_to(ros, (target, hand.rotation), execute=False).success
    wait_for(lambda: len(ros.markers.snapshot()) > 1 and np.ptp(marker_stamps(ros.markers.snapshot())) > 2.0, 10,
             'not 2 s of markers')
    arrays = ros.markers.snapshot()
    rate = (len(arrays) - 1) / np.ptp(marker_stamps(arrays))
    assert 7.0 < rate < 12.0  # marker_rate 10 Hz
    last = arrays[-1]
    assert {m.header.frame_id for m in last.markers} == {ARM.base_frame}
    joints_marker = marker(last, 'joints')
    assert joints_marker.type == Marker.SPHERE_LIST and len(joints_marker.colors) == ARM.n
    red = np.array([c.r for c in joints_marker.colors])
    margins = np.minimum(q0 - ARM.lower, ARM.upper - q0)
    tolerance = np.radians(10.0)
    np.testing.assert_allclose(red, np.clip(1.0 - margins / tolerance, 0.0, 1.0), atol=1e-3)  # A = I: by margin
    assert red[J4] > 0.9
    chain = marker(last, 'links')
    np.testing.assert_allclose([chain.points[-1].x, chain.points[-1].y, chain.points[-1].z], hand.position, atol=1e-6)
    goal = marker(last, 'target').points[0]
    np.testing.assert_allclose([goal.x, goal.y, goal.z], target, atol=1e-9)
    plan = marker(last, 'plan').points
    np.testing.assert_allclose([plan[-1].x, plan[-1].y, plan[-1].z], target, atol=1e-6)
    assert marker(last, 'limit_zones').action == Marker.DELETE  # a spatial arm: none drawn


def test_joint_command_comes_every_tick_while_the_command_topic_is_silent(ros):
    # README: ~/joint_command carries every control tick's rates, also while the velocity topic is silent after
    # its halt_messages zeros; each stamped as the joint_states it came from
    at(ros, TILTED)
    wait_for(lambda: len(ros.joint_commands.snapshot()) >= 10, 10, 'no ~/joint_command')
    ros.commands.clear()
    ros.joint_commands.clear()
    ros.status.clear()
    wait_for(lambda: len(ros.status.snapshot()) >= 10, 10, 'no ~/status')  # 1 s of idle ticks at 100 Hz
    ticks = ros.joint_commands.snapshot()
    assert ros.commands.snapshot() == [] and len(ticks) >= 50, (len(ros.commands.snapshot()), len(ticks))
    assert all(tuple(t.name) == tuple(ARM.joint_names) and not np.any(t.velocity) for t in ticks)
    heard = {stamp_key(m) for m in ros.joint_states.snapshot()}
    assert sum(stamp_key(t) in heard for t in ticks) >= 0.5 * len(ticks)  # a joint_states stamp (some not heard here)


def test_marker_rate_0_publishes_no_markers_and_setting_it_back_resumes_them(ros):
    wait_for(lambda: ros.markers.last() is not None, 10, 'no markers at the default marker_rate')
    with parameters(ros, marker_rate=0):
        ros.markers.clear()
        ros.status.clear()
        wait_for(lambda: len(ros.status.snapshot()) >= 20, 10, 'no ~/status')  # 2 s: 20 marker periods
        assert ros.markers.snapshot() == []
    wait_for(lambda: ros.markers.last() is not None, 10, 'no markers once marker_rate is back at 10')
