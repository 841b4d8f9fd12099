"""Teleoperation through rrl_node's ROS interface (processes): ~/pause, and the status once a stream stops."""

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import arm_and_rrl_node, in_mode, move_to, stamps, start_move_to, stream, twist, wait_for

from geometry_msgs.msg import TwistStamped  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.msg import Status
from krpm_interfaces.srv import ResetJoints
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import planar_pose
from krpm_ros.core.status import Code

ARM_FILE = str(CONFIG / 'krpm4_fig4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)


@pytest.fixture(scope='module')
def ros(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('node_logs'), ARM_FILE, rrl_params={'rate': 100.0}) as client:
        client.joint_commands = client.record(JointState, '/rrl_node/joint_command')  # a default subscriber
        client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        yield client


@pytest.fixture
def fresh(ros):
    """rrl_node resumed and stopped, the mock arm at START, old messages forgotten."""
    assert ros.call(SetBool, '/rrl_node/pause', SetBool.Request(data=False)).success
    ros.call(Trigger, '/rrl_node/stop', Trigger.Request())
    assert ros.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request(positions=START.tolist())).success
    wait_for(lambda: in_mode(ros, Status.MODE_IDLE), 5, 'rrl_node not idle')
    for recorder in (ros.joint_states, ros.commands, ros.joint_commands, ros.status):
        recorder.clear()
    wait_for(lambda: ros.status.last() is not None, 5, 'no status')
    return ros


def pause(ros, paused):
    response = ros.call(SetBool, '/rrl_node/pause', SetBool.Request(data=paused))
    assert response.success, response.message
    return response.message


def test_paused_nothing_is_published_for_a_second_of_joint_states_then_resume_commands_again(fresh):
    assert pause(fresh, True) == 'paused: publishing nothing'
    wait_for(lambda: fresh.status.last().code == Code.PAUSED, 5,
             'the status does not say paused')
    seen = len(fresh.joint_states.snapshot())  # commands computed before the pause may still be on their way
    wait_for(lambda: len(fresh.joint_states.snapshot()) > seen + 3, 5, 'no joint_states')
    for recorder in (fresh.joint_states, fresh.commands, fresh.joint_commands, fresh.status):
        recorder.clear()
    # Twists sent while paused are ignored; the loop keeps reading joint_states and publishing ~/status.
    stream(fresh.twist_pub, twist(x=0.1), 5.0, until=lambda: len(fresh.joint_states.snapshot()) > 1
           and np.ptp(stamps(fresh.joint_states.snapshot())) >= 1.0)
    assert np.ptp(stamps(fresh.joint_states.snapshot())) >= 1.0, 'not a second of joint_states'
    assert len(fresh.commands.snapshot()) == 0 and len(fresh.joint_commands.snapshot()) == 0
    statuses = fresh.status.snapshot()
    assert len(statuses) >= 5 and all((s.mode, s.code) == (Status.MODE_PAUSED, Code.PAUSED) for s in statuses)
    response = move_to(fresh, planar_pose(3, 0, 0))
    assert (response.success, response.code) == (False, Code.PAUSED), response.message

    assert pause(fresh, False) == 'resumed: a fresh command moves the arm'
    stream(fresh.twist_pub, twist(x=0.1), 5.0, until=lambda: any(np.any(m.data) for m in fresh.commands.snapshot()))
    assert any(np.any(m.data) for m in fresh.commands.snapshot()), 'no command after the resume'
    assert fresh.joint_commands.last() is not None


def test_pausing_aborts_an_executing_move_to(fresh):
    client, future = start_move_to(fresh, planar_pose(3, 0, 0))
    pause(fresh, True)
    wait_for(future.done, 5, 'move_to did not end')
    fresh.node.destroy_client(client)
    response = future.result()
    assert (response.success, response.code, response.message) == (False, Code.ABORTED, 'paused')


def test_after_a_twist_stream_stops_the_status_says_why_once_then_idle(fresh):
    stream(fresh.twist_pub, twist(x=0.05), 5.0, until=lambda: fresh.status.last().mode == Status.MODE_TWIST)
    wait_for(lambda: fresh.status.last().message == 'idle' and len(fresh.status.snapshot()) > 3
             and fresh.status.snapshot()[-3].message == 'idle', 5, 'not idle after the stream')
    said = [s for s in fresh.status.snapshot() if s.code == Code.STALE_COMMAND]
    assert len(said) == 1 and said[0].mode == Status.MODE_IDLE
    assert said[0].message.startswith('stopped: twist stale for ') and '> command_timeout 0.25 s' in said[0].message
    last = fresh.status.last()
    assert (last.mode, last.code, last.message) == (Status.MODE_IDLE, Code.OK, 'idle')
