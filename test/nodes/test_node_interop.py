"""The nodes with what ROS users bring: a default subscriber, parameters typed as integers, the hand pose.

One session of both nodes for the module: rrl_node started with `rate:=50` and
`velocity_limits:=[2,2,2,2]` and mock_arm_node with `initial_positions:=[1,0,-1,0]`, integers
where the parameters are doubles (NodeProcess writes `-p rate:=50`, which rclpy reads as an INTEGER).
"""

import time

import numpy as np
import pytest

from ros_support import arm_and_rrl_node, set_parameter, wait_for

from geometry_msgs.msg import PoseStamped  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.srv import ResetJoints
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from krpm_ros.core.kinematics import forward_kinematics
from krpm_ros.nodes.conversions import pose_from_msg

KEEP_ALIVE = 0.1  # s, `ros2 topic pub --keep-alive`'s default: how long the CLI stays after its last message


@pytest.fixture(scope='module')
def ros(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('interop'), 'krpm4.yaml',
                          mock_params={'initial_positions': [1, 0, -1, 0]},
                          rrl_params={'rate': 50, 'velocity_limits': [2, 2, 2, 2]}) as client:
        client.hand_pose = client.record(PoseStamped, '/rrl_node/hand_pose')
        yield client


def get_parameters(ros, names, node='/rrl_node'):
    return ros.call(GetParameters, f'{node}/get_parameters', GetParameters.Request(names=names)).values


def discovered_qos(ros, endpoints, node_name):
    """The QoS of node_name's endpoints on /joint_states, waiting until the graph shows them (it can lag
    the first message on a busy machine)."""
    def qos():
        return [i.qos_profile for i in endpoints('/joint_states') if i.node_name == node_name]
    wait_for(qos, 10, f'{node_name} on /joint_states not discovered')
    return qos()


def test_a_default_subscriber_hears_the_mock_arm(ros):
    # ros.joint_states subscribes reliable, depth 10, as rclpy's default
    offered = discovered_qos(ros, ros.node.get_publishers_info_by_topic, 'mock_arm_node')
    assert [(q.reliability, q.durability) for q in offered] == [(ReliabilityPolicy.RELIABLE,
                                                                 DurabilityPolicy.VOLATILE)]
    heard = len(ros.joint_states.snapshot())
    wait_for(lambda: len(ros.joint_states.snapshot()) > heard + 50, 10, 'the mock arm is not heard')
    # rrl_node takes joint_states best effort: it hears best-effort publishers too
    taken = discovered_qos(ros, ros.node.get_subscriptions_info_by_topic, 'rrl_node')
    assert [q.reliability for q in taken] == [ReliabilityPolicy.BEST_EFFORT]


def test_integers_given_at_start_up_are_doubles(ros):
    rate, limits = get_parameters(ros, ['rate', 'velocity_limits'])
    assert (rate.type, rate.double_value) == (ParameterType.PARAMETER_DOUBLE, 50.0)
    assert (limits.type, list(limits.double_array_value)) == (ParameterType.PARAMETER_DOUBLE_ARRAY, [2.0] * 4)
    (positions,) = get_parameters(ros, ['initial_positions'], '/mock_arm_node')
    assert list(positions.double_array_value) == [1.0, 0.0, -1.0, 0.0]
    wait_for(lambda: abs(ros.status.last().loop_rate - 50.0) < 5.0, 15,
             lambda: f'loop not at 50 Hz: {ros.status.last().loop_rate:.1f} Hz')


def test_integers_set_at_run_time_are_doubles(ros):
    assert set_parameter(ros, 'status_rate', 20).successful
    assert set_parameter(ros, 'fixed_weights', [1, 2, 3, 4]).successful
    assert set_parameter(ros, 'initial_positions', [0, 1, 0, -1], node='/mock_arm_node').successful
    rate, weights = get_parameters(ros, ['status_rate', 'fixed_weights'])
    assert (rate.type, rate.double_value) == (ParameterType.PARAMETER_DOUBLE, 20.0)
    assert (weights.type, list(weights.double_array_value)) == (ParameterType.PARAMETER_DOUBLE_ARRAY,
                                                                [1.0, 2.0, 3.0, 4.0])


@pytest.mark.parametrize('name, value, reason', [
    ('rate', 'fast', "rate must be a number (double), got 'fast'"),
    ('hard_limits', 1, 'hard_limits must be true or false, got 1'),
    ('velocity_limits', '2', "velocity_limits must be a list of numbers, got '2'"),
])
def test_a_wrong_type_is_refused_in_words(ros, name, value, reason):
    result = set_parameter(ros, name, value)
    assert (result.successful, result.reason) == (False, reason)


def test_a_wrong_type_is_refused_by_the_mock_arm(ros):
    result = set_parameter(ros, 'command_timeout', 'soon', node='/mock_arm_node')
    assert (result.successful, result.reason) == (False, "command_timeout must be a number (double), got 'soon'")


def test_hand_pose_is_the_forward_kinematics_of_the_joint_states(ros, krpm4):
    def matched():  # a hand pose and the joint_states it was computed from (same stamp)
        by_stamp = {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in ros.joint_states.snapshot()}
        for pose in reversed(ros.hand_pose.snapshot()):
            joints = by_stamp.get((pose.header.stamp.sec, pose.header.stamp.nanosec))
            if joints is not None:
                return pose, joints
        return None
    wait_for(lambda: matched() is not None, 10, 'no hand_pose stamped as a joint_states heard')
    pose, joints = matched()
    assert pose.header.frame_id == krpm4.base_frame
    q = np.asarray(joints.position)[[list(joints.name).index(n) for n in krpm4.joint_names]]
    expected = forward_kinematics(krpm4, q)
    got, problem = pose_from_msg(pose.pose)
    assert problem is None
    np.testing.assert_allclose(got.position, expected.position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.rotation, expected.rotation, rtol=0, atol=1e-9)


def test_hand_pose_comes_each_status_period(ros):
    # One ~/hand_pose per ~/status: both reliable, depth 10, published together, so this client hears as many
    # of each over 30 status periods (give or take the few on their way at either end)
    def heard():
        return len(ros.status.snapshot()), len(ros.hand_pose.snapshot())
    wait_for(lambda: min(heard()) > 0, 10, 'no ~/status or ~/hand_pose')
    statuses, poses = heard()
    wait_for(lambda: heard()[0] >= statuses + 30, 15, 'no ~/status')
    more_statuses, more_poses = (now - before for now, before in zip(heard(), (statuses, poses)))
    assert abs(more_poses - more_statuses) <= 4, (more_statuses, more_poses)


def test_a_command_from_a_publisher_that_is_gone_still_moves_the_arm(ros):
    # As `ros2 topic pub --once` does (ros2topic's pub verb): wait for a matched subscription, publish one
    # message, keep the node alive for --keep-alive (0.1 s by default) and exit.  The arm node takes only
    # from topics with publishers, and from all of them each MessageLoop.POLL_ALL_PERIOD, so the message
    # is still taken after its publisher is gone.
    target = [0.5, 0.25, -0.5, 0.25]
    publisher = ros.node.create_publisher(Float64MultiArray, '/position_controller/commands', 10)
    try:
        wait_for(publisher.get_subscription_count, 10, 'mock_arm_node not discovered on position_controller/commands')
        ros.joint_states.clear()
        publisher.publish(Float64MultiArray(data=target))
        time.sleep(KEEP_ALIVE)  # the CLI's own fixed wait, not a wait for a condition
    finally:
        ros.node.destroy_publisher(publisher)
    try:
        wait_for(lambda: (last := ros.joint_states.last()) is not None and np.allclose(last.position, target),
                 5, 'the arm did not go to the angles of the one position command')
    finally:
        assert ros.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request()).success
