"""rrl_node configured as users configure it: a params file, a robot_description (parameter or
topic), a bad arm file, sim time from a bag; the arm nodes on sim time."""

import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CONFIG, MAKER_PANDA
from ros_support import NodeProcess, RosClient, executable, positions, stamps, stream, twist, wait_for

from control_msgs.msg import JointJog  # noqa: E402 (ros_support sets the environment)
from geometry_msgs.msg import PoseStamped, TwistStamped
from krpm_interfaces.msg import Status
from krpm_ros.core.controller import Mode
from rcl_interfaces.srv import GetParameters
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from krpm_ros.harness.processes import subscribed
from krpm_ros.nodes.support import ROBOT_DESCRIPTION_QOS


@pytest.fixture
def client():
    ros = RosClient('krpm_config_test')
    ros.status = ros.record(Status, '/rrl_node/status')
    yield ros
    ros.close()


def test_params_file_is_loaded(client, tmp_path):
    params = yaml.safe_load((CONFIG / 'rrl_node.yaml').read_text())
    params['rrl_node']['ros__parameters'].update(algorithm='tolerance_release', abig=50.0)
    path = tmp_path / 'rrl_node.yaml'
    path.write_text(yaml.safe_dump(params))
    node = NodeProcess('rrl_node', tmp_path, cli=['--ros-args', '--params-file', str(path)])
    try:
        wait_for(lambda: client.status.last() is not None, 30, 'rrl_node did not start')
        assert client.status.last().algorithm == 'tolerance_release'
        got = client.call(GetParameters, '/rrl_node/get_parameters',
                          GetParameters.Request(names=['abig', 'rate', 'arm_file'])).values
        assert (got[0].double_value, got[1].double_value, got[2].string_value) == (50.0, 100.0, 'krpm4.yaml')
    finally:
        assert node.stop() == 0


def test_arm_from_robot_description(client, tmp_path, example_robot_data):
    # The makers' URDF, its collision meshes in an installed package (package://example-robot-data/...)
    params = {'rrl_node': {'ros__parameters': {
        'robot_description': MAKER_PANDA.read_text(), 'base_link': 'panda_link0', 'tip_link': 'panda_link8'}}}
    path = tmp_path / 'panda.yaml'
    path.write_text(yaml.safe_dump(params))
    node = NodeProcess('rrl_node', tmp_path, cli=['--ros-args', '--params-file', str(path)], env=example_robot_data)
    try:
        wait_for(lambda: client.status.last() is not None, 30, 'rrl_node did not start')
        assert client.status.last().joint_names == [f'panda_joint{i}' for i in range(1, 8)]
        assert 'collision geometry' not in node.output()  # every mesh found and read
        pub = client.node.create_publisher(PoseStamped, '/rrl_node/pose_cmd', 10)
        wait_for(lambda: pub.get_subscription_count() > 0, 10, 'pose_cmd not subscribed')
        before = client.status.last().bad_messages
        bad = PoseStamped()
        bad.header.frame_id = 'world'  # not the base frame panda_link0
        bad.pose.orientation.w = 1.0
        pub.publish(bad)
        nan = PoseStamped()
        nan.header.frame_id = 'panda_link0'
        nan.pose.position.x = float('nan')
        pub.publish(nan)
        wait_for(lambda: client.status.last().bad_messages >= before + 2, 5, 'bad poses not refused')
    finally:
        assert node.stop() == 0


@pytest.mark.parametrize('args, message', [
    (['-p', 'arm_file:=/nonexistent/arm.yaml'], 'cannot read the arm file'),
    (['-p', 'algorithm:=fastest'], "unknown weighting algorithm 'fastest'"),
    (['-p', 'rate:=100000.0'], 'rate'),
    (['-p', 'rate:=100000'], 'rate'),  # an integer, converted: the range still holds
    (['-p', 'rate:=fast'], "rate must be a number (double), got 'fast'"),
])
def test_bad_configuration_stops_the_node_with_a_reason(args, message):
    run = subprocess.run([str(executable('rrl_node')), '--ros-args', *args], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 1
    assert message in run.stderr and 'Traceback' not in run.stderr, run.stderr


def test_controller_modes_are_the_status_messages():
    assert {f'MODE_{mode.name}': int(mode) for mode in Mode} == {
        name: getattr(Status, name) for name in dir(Status) if name.startswith('MODE_')}


def test_arm_from_the_robot_description_topic(client, tmp_path):
    panda = {'robot_description_topic': True, 'base_link': 'panda_link0', 'tip_link': 'panda_link8'}
    rrl = NodeProcess('rrl_node', tmp_path, **panda)
    mock = None
    try:
        wait_for(lambda: client.status.last() is not None, 30, 'rrl_node did not start')
        assert client.status.last().message.startswith('waiting for robot_description')
        stop = client.call(Trigger, '/rrl_node/stop', Trigger.Request())
        assert not stop.success and stop.message.startswith('not ready: waiting for robot_description'), stop.message
        # README: reliable, transient local (as robot_state_publisher publishes it: a late subscriber gets it)
        wait_for(lambda: subscribed(client.node, '/robot_description', 'rrl_node'), 10, 'no robot_description sub')
        (qos,) = [i.qos_profile for i in client.node.get_subscriptions_info_by_topic('/robot_description')
                  if i.node_name == 'rrl_node']
        assert (qos.reliability, qos.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
        # As robot_state_publisher: transient local, published before mock_arm_node starts; the makers' URDF, whose
        # mesh package is not installed here
        publisher = client.node.create_publisher(String, '/robot_description', ROBOT_DESCRIPTION_QOS)
        publisher.publish(String(data=MAKER_PANDA.read_text()))
        mock = NodeProcess('mock_arm_node', tmp_path, **panda)
        wait_for(lambda: client.status.last().joint_names == [f'panda_joint{i}' for i in range(1, 8)]
                 and client.status.last().code == Status.OK, 30,
                 lambda: f'no Panda driven from the topic: {client.status.last().message}\n{rrl.output()}')
        assert client.call(Trigger, '/rrl_node/stop', Trigger.Request()).success
        # Each link whose mesh is missing is named, as MoveIt names a mesh it cannot load
        for link in range(8):
            assert (f"robot_description: link 'panda_link{link}' has no collision geometry from "
                    f'package://example-robot-data/robots/panda_description/meshes/collision/link{link}.stl: package '
                    "'example-robot-data' is not installed") in rrl.output()
        assert 'collisions of that link are not checked' in rrl.output()
        assert "link 'panda_link3' has no collision geometry" in mock.output()  # the arm node says so too
    finally:
        assert (rrl.stop(), mock.stop() if mock else 0) == (0, 0), rrl.output()


def test_a_bag_replayed_on_clock_is_sim_time(client, tmp_path):
    # The bag's joint_states are stamped days ago: on the wall clock they are stale and refused.
    bag = Path(__file__).resolve().parents[2] / 'bags' / 'figure4'
    start = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    first = start['starting_time']['nanoseconds_since_epoch'] * 1e-9
    last = first + start['duration']['nanoseconds'] * 1e-9
    node = NodeProcess('rrl_node', tmp_path, use_sim_time=True)
    hand_pose = client.record(PoseStamped, '/rrl_node/hand_pose')
    play = None
    try:
        wait_for(lambda: client.status.last() is not None, 30, 'rrl_node did not start')
        play = subprocess.Popen([str(executable('bag_play')), str(bag), '--topics', '/joint_states', '--clock', '100'],
                                stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        wait_for(lambda: client.status.last().code == Status.OK and hand_pose.last() is not None, 30,
                 lambda: f'joint_states on /clock not taken: {client.status.last().message}')
        status = client.status.last()
        assert status.bad_messages == 0
        assert first <= stamps([status])[0] <= last and first <= stamps([hand_pose.last()])[0] <= last
    finally:
        if play is not None:
            play.terminate()
            play.wait(10)
        assert node.stop() == 0, node.output()


def test_a_moveit_servo_jog_client_drives_rrl_node_through_the_readmes_remap(client, tmp_path):
    # README: `ros2 run krpm_ros rrl_node --ros-args -r /rrl_node/joint_jog:=/servo_node/delta_joint_cmds`
    # takes the jogs a MoveIt Servo client (a joystick node) publishes there
    mock = NodeProcess('mock_arm_node', tmp_path)
    rrl = NodeProcess('rrl_node', tmp_path,
                      cli=['--ros-args', '-r', '/rrl_node/joint_jog:=/servo_node/delta_joint_cmds'])
    try:
        joint_states = client.record_sensor(JointState, '/joint_states')
        jog = client.node.create_publisher(JointJog, '/servo_node/delta_joint_cmds', 10)
        # this client's own joint_states subscription may match after rrl_node's: wait for its first message too
        wait_for(lambda: jog.get_subscription_count() > 0 and client.status.last() is not None
                 and client.status.last().code == Status.OK and joint_states.last() is not None, 30,
                 lambda: f'rrl_node not up on the remapped topic:\n{rrl.output()}')
        start = positions([joint_states.last()], ['joint1', 'joint2', 'joint3', 'joint4'])[0]
        stream(jog, JointJog(joint_names=['joint2'], velocities=[0.2]), 1.0)
        wait_for(lambda: not any(joint_states.last().velocity), 5, 'the arm did not stop after the jogs')
        moved = positions([joint_states.last()], ['joint1', 'joint2', 'joint3', 'joint4'])[0] - start
        # 0.2 rad/s for the 1 s of jogs and the command_timeout (0.25 s) after the last, ramped: about 0.25 rad
        assert 0.1 < moved[1] < 0.2 * (1.0 + 0.25) + 0.02 and np.abs(np.delete(moved, 1)).max() < 1e-9, moved
    finally:
        assert (rrl.stop(), mock.stop()) == (0, 0), rrl.output()


@pytest.mark.parametrize('arm_node', ['mock_arm_node', 'sim_arm_node'])
def test_an_arm_node_on_sim_time_stamps_and_moves_by_the_clock(client, tmp_path, arm_node):
    # README: with use_sim_time:=true both nodes run on /clock; the simulated arm's physics is locked to the
    # node's clock.  /clock runs at half the wall clock's speed from 5000 s, and joint2 is commanded 0.2 rad/s:
    # the joint_states are stamped on /clock, and the joint turns 0.2 rad per second of it (0.1 per wall second).
    node = NodeProcess(arm_node, tmp_path, use_sim_time=True)
    clock = client.node.create_publisher(Clock, '/clock', 10)
    command = client.node.create_publisher(Float64MultiArray, '/velocity_controller/commands', 10)
    joint_states = client.record_sensor(JointState, '/joint_states')
    published, done = [5000.0], threading.Event()

    def run_clock():  # a command each 10 ms of wall time, the clock 5 ms on (command_timeout is sim time too)
        while not done.is_set():
            published[0] += 0.005
            sec, nanosec = divmod(round(published[0] * 1e9), 1_000_000_000)
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = sec, nanosec
            clock.publish(msg)
            command.publish(Float64MultiArray(data=[0.0, 0.2, 0.0, 0.0]))
            time.sleep(0.01)

    ticking = threading.Thread(target=run_clock, daemon=True)
    try:
        wait_for(lambda: command.get_subscription_count() > 0 and clock.get_subscription_count() > 0, 30,
                 lambda: f'{arm_node} did not subscribe:\n{node.output()}')
        ticking.start()
        wait_for(lambda: (last := joint_states.last()) is not None and stamps([last])[0] >= 5001.5, 60,
                 lambda: f'no joint_states stamped on /clock past 5001.5 s:\n{node.output()}')
        done.set()
        ticking.join()
        msgs, arrived = joint_states.timed()
        t = stamps(msgs)
        steady = t >= 5000.5  # the simulated arm's velocity servo has settled by then
        assert steady.sum() > 20 and t.max() <= published[0] + 1e-9, (t.min(), t.max(), published[0])
        q2 = positions(msgs, ['joint1', 'joint2', 'joint3', 'joint4'])[:, 1]
        per_clock_second = np.polyfit(t[steady], q2[steady], 1)[0]
        per_wall_second = np.polyfit(np.array(arrived)[steady], q2[steady], 1)[0]
        print(f'{arm_node}: joint2 at {per_clock_second:.6f} rad per /clock s, {per_wall_second:.4f} per wall s')
        assert per_clock_second == pytest.approx(0.2, rel=1e-6 if arm_node == 'mock_arm_node' else 0.02)
        assert per_wall_second < 0.15
    finally:
        done.set()
        assert node.stop() == 0, node.output()


@pytest.mark.parametrize('interface, remap, msg_type', [
    ('velocity', 'velocity_controller/commands:=/forward_velocity_controller/commands', Float64MultiArray),
    ('trajectory', 'joint_trajectory_controller/joint_trajectory:=/scaled_joint_trajectory_controller/joint_trajectory',
     JointTrajectory)])
def test_the_readmes_remaps_send_the_commands_to_the_controllers_other_names(client, tmp_path, interface, remap,
                                                                              msg_type):
    # README (Other names): the command topic remapped, as for UR's controllers
    mock = NodeProcess('mock_arm_node', tmp_path)
    rrl = NodeProcess('rrl_node', tmp_path, cli=['--ros-args', '-r', remap, '-p', f'command_interface:={interface}'])
    try:
        sent = client.record(msg_type, remap.split(':=')[1])
        twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        wait_for(lambda: twist_pub.get_subscription_count() > 0 and client.status.last() is not None
                 and client.status.last().code == Status.OK, 30, lambda: f'rrl_node not up:\n{rrl.output()}')
        stream(twist_pub, twist(x=0.1), 10.0, until=lambda: len(sent.snapshot()) > 10)
        moving = [m for m in sent.snapshot() if np.any(m.data if interface == 'velocity' else m.points[-1].velocities)]
        assert len(moving) > 5, f'{len(sent.snapshot())} commands on the remapped topic, {len(moving)} moving'
    finally:
        assert (rrl.stop(), mock.stop()) == (0, 0), rrl.output()
