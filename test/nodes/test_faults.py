"""Faults: the mock arm or rrl_node killed (SIGKILL) in the middle of the executed Figure 4 move, then restarted.

Each test starts its own pair of processes.  Timeouts wider than the defaults (a loaded 2-core
machine pauses a process 0.2-0.7 s): rrl_node joint_state_timeout 1.0 s, the mock's
command_timeout 0.3 s.  The times printed are measured from the kill, in this process.
"""

import signal
import time

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import (KILLABLE, NodeProcess, RosClient, more_joint_states, move_to, positions, start_move_to,
                         wait_for)

from krpm_interfaces.msg import Status  # noqa: E402 (ros_support sets the environment)
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import forward_kinematics, planar_pose, task_vector
from krpm_ros.core.parameters import RRL_NODE
from krpm_ros.core.status import Code

ARM_FILE = str(CONFIG / 'krpm4_fig4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)
TARGET = planar_pose(3, 0, 0)
JOINT_STATE_TIMEOUT = 1.0  # wider than test_nodes: a move must survive the 0.7 s pauses seen here
COMMAND_TIMEOUT = 0.3
LOAD_PAUSE = 1.0  # s: the slack for a loaded machine's scheduling pauses (0.5-0.7 s seen with others busy)


def start_mock(logs):
    return NodeProcess('mock_arm_node', logs, env=KILLABLE, arm_file=ARM_FILE, command_timeout=COMMAND_TIMEOUT)


def start_rrl(logs):
    return NodeProcess('rrl_node', logs, env=KILLABLE, arm_file=ARM_FILE, joint_state_timeout=JOINT_STATE_TIMEOUT)


@pytest.fixture
def pair(tmp_path):
    """A mock arm and an rrl_node (replaceable: pair['mock'], pair['rrl']), and a client recording them."""
    procs = {'mock': start_mock(tmp_path), 'rrl': start_rrl(tmp_path), 'logs': tmp_path}
    client = RosClient()
    client.joint_states = client.record_sensor(JointState, '/joint_states')
    client.commands = client.record(Float64MultiArray, '/velocity_controller/commands')
    client.status = client.record(Status, '/rrl_node/status')
    procs['ros'] = client
    try:
        wait_up(procs)
        yield procs
    finally:
        client.close()
        for name in ('rrl', 'mock'):
            procs[name].stop()


def wait_up(procs):
    ros = procs['ros']
    wait_for(lambda: ros.status.last() is not None and ros.status.last().code == Code.OK
             and ros.joint_states.last() is not None, 30,
             lambda: f"nodes did not come up: {describe(ros.status.last())}; this client heard "
                     f"{len(ros.joint_states.snapshot())} joint_states; the graph's /joint_states "
                     f"{graph(ros, '/joint_states')}\n{procs['rrl'].output()}\n{procs['mock'].output()}")


def graph(ros, topic):
    """Who publishes and subscribes `topic` as this client's graph sees them, with their QoS reliability (a
    restarted node that hears nothing: is its subscription discovered at all?)."""
    def who(infos):
        return [f'{i.node_namespace.rstrip("/")}/{i.node_name} ({i.qos_profile.reliability.name.lower()})'
                for i in infos]
    return (f'publishers {who(ros.node.get_publishers_info_by_topic(topic))}, '
            f'subscribers {who(ros.node.get_subscriptions_info_by_topic(topic))}')


def describe(status):
    """The last ~/status heard, in words (a timeout message says what the node said last)."""
    if status is None:
        return 'no ~/status heard'
    return f'last ~/status {Code(status.code).name}, mode {status.mode}: {status.message!r}'


def hand(q):
    return task_vector(ARM, forward_kinematics(ARM, q))


def assert_hand_arrives(ros, timeout=10.0):
    """The arm's joint_states put the hand at the target (3, 0, 0) within 1e-5: heard on a subscription made
    now, as a user's default one (reliable, depth 10), for the arm that runs now (the recorder of the
    fixture matched the arm killed, then the one started after it), and waited for, since this process
    may lag the arm by a few hundred ms on a busy machine."""
    joint_states = ros.record(JointState, '/joint_states')

    def error():
        last = joint_states.last()
        return np.inf if last is None else np.abs(hand(positions([last], ARM.joint_names)[0]) - [3, 0, 0]).max()
    wait_for(lambda: error() <= 1e-5, timeout, lambda: f'the hand did not arrive at (3, 0, 0): error {error():.3g} '
             f'({len(joint_states.snapshot())} joint_states heard)')


def wait_until_moving(ros):
    """Until rrl_node commands a rate over 0.05 rad/s: well into the move_to (about 2 s long)."""
    wait_for(lambda: ros.commands.last() is not None and np.abs(ros.commands.last().data).max() > 0.05, 10,
             'the move_to did not start moving the arm')


def test_mock_arm_killed_mid_move_then_restarted(pair):
    ros = pair['ros']
    client, future = start_move_to(ros, TARGET)
    wait_until_moving(ros)
    pair['mock'].process.send_signal(signal.SIGKILL)
    killed = time.monotonic()
    wait_for(future.done, JOINT_STATE_TIMEOUT + 5, 'the running move_to did not answer when the arm was lost')
    answered = time.monotonic() - killed
    response = future.result()
    ros.node.destroy_client(client)

    # rrl_node sends its halt_messages zeros and says why (this process, loaded, may hear them later than sent)
    def heard():
        zeros = sum(t > killed and not np.any(m.data) for m, t in zip(*ros.commands.timed()))
        return zeros, any(s.code == Code.STALE_JOINT_STATE for s in ros.status.snapshot())
    wait_for(lambda: heard() == (RRL_NODE['halt_messages'].default, True), 10,
             lambda: f'(zero commands, a stale status) heard after the arm was lost: {heard()}; '
                     f'{describe(ros.status.last())}')
    commands, times = ros.commands.timed()
    first_zero = next(t for m, t in zip(commands, times) if t > killed and not np.any(m.data)) - killed
    stale = [s for s in ros.status.snapshot() if s.code == Code.STALE_JOINT_STATE]
    print(f'\nmock killed: zero commands after {first_zero:.3f} s, move_to answered after {answered:.3f} s '
          f'(joint_state_timeout {JOINT_STATE_TIMEOUT} s): {response.message}')
    assert not response.success and response.code == Code.EXECUTION_FAILED and 'arm lost' in response.message
    assert first_zero <= JOINT_STATE_TIMEOUT + LOAD_PAUSE
    nonzero = [t - killed for m, t in zip(commands, times) if t > killed and np.any(m.data)]
    assert not nonzero or max(nonzero) < first_zero  # ...and nothing but zero after that
    assert 'stale' in stale[-1].message
    # The arm comes back (at its initial joints): rrl_node, never restarted, controls it again.
    rrl_pid = pair['rrl'].process.pid
    pair['mock'].stop()
    pair['mock'] = start_mock(pair['logs'])
    restarted = time.monotonic()
    wait_for(lambda: ros.status.last().code != Code.STALE_JOINT_STATE, 30, 'rrl_node did not see the new arm')
    print(f'control back {time.monotonic() - restarted:.2f} s after the restart')
    done = move_to(ros, TARGET)
    assert done.success, done.message
    assert pair['rrl'].process.poll() is None and pair['rrl'].process.pid == rrl_pid
    assert_hand_arrives(ros)


def test_rrl_node_killed_mid_move_the_arm_holds_and_a_new_one_takes_over(pair):
    ros = pair['ros']
    client, future = start_move_to(ros, TARGET)
    wait_until_moving(ros)
    pair['rrl'].process.send_signal(signal.SIGKILL)  # no zero command on the way out
    killed = time.monotonic()
    settled = killed + COMMAND_TIMEOUT + LOAD_PAUSE
    wait_for(lambda: sum(t > settled for t in ros.joint_states.timed()[1]) > 100, 30,
             'the mock arm published too few joint_states after rrl_node was killed')
    ros.node.destroy_client(client)
    msgs, times = ros.joint_states.timed()
    q = positions(msgs, ARM.joint_names)
    times = np.array(times)
    moving = np.flatnonzero(np.abs(np.diff(q, axis=0)).max(axis=1) > 1e-12)
    held_after = times[moving[-1] + 1] - killed
    late = times > settled
    drift = np.abs(q[moving[-1] + 1] - q[np.searchsorted(times, killed)]).max()
    print(f'\nrrl_node killed: the arm held still {held_after:.3f} s later (command_timeout {COMMAND_TIMEOUT} s), '
          f'having moved {np.degrees(drift):.2f} deg on the last command')
    assert held_after <= COMMAND_TIMEOUT + LOAD_PAUSE
    assert late.sum() > 100 and np.ptp(q[late], axis=0).max() == 0.0  # held exactly still
    held = q[-1]
    assert np.abs(held - START).max() > np.radians(1.0)  # mid-move, not back at the start
    # A new rrl_node plans from where the arm is, and drives it to the target.
    pair['rrl'].stop()
    pair['rrl'] = start_rrl(pair['logs'])
    ros.status.clear()
    wait_up(pair)
    plan = move_to(ros, TARGET, execute=False)
    assert plan.success, plan.message
    np.testing.assert_allclose(plan.trajectory.points[0].positions, held, atol=1e-9)
    done = move_to(ros, TARGET)
    assert done.success, done.message
    assert_hand_arrives(ros)


def test_the_mock_arms_default_watchdog_stops_it_a_tenth_of_a_second_after_the_last_command(tmp_path):
    # README: mock_arm_node's command_timeout is 0.1 s by default: if rrl_node dies, the arm coasts on its
    # last velocity command that long.  The joint_states stamps (the mock's clock, one per step) bracket it:
    # the command is taken at the first moving step, integrated while it is at most command_timeout old,
    # so command_timeout is in [last moving - first moving, first still - the step before the first moving].
    timeout = 0.1  # s, the README's
    mock = NodeProcess('mock_arm_node', tmp_path)  # every parameter its default
    ros = RosClient()
    try:
        ros.joint_states = joint_states = ros.record(JointState, '/joint_states')
        command = ros.node.create_publisher(Float64MultiArray, '/velocity_controller/commands', 10)
        wait_for(lambda: command.get_subscription_count() > 0 and joint_states.last() is not None, 30,
                 lambda: f'the mock arm did not come up:\n{mock.output()}')
        for attempt in range(5):  # a loaded machine may pause a step: measure again, until two steps bracket it
            joint_states.clear()
            more_joint_states(ros, 5)  # still, before it
            command.publish(Float64MultiArray(data=[0.1, 0.0, 0.0, 0.0]))
            wait_for(lambda: moving_then_still(joint_states.snapshot()) is not None, 10,
                     'the mock arm did not move on the command, then stop')
            before, first, last, still = moving_then_still(joint_states.snapshot())
            low, high = last - first, still - before
            print(f'\nwatchdog: command_timeout in [{low:.4f}, {high:.4f}] s')
            if high - low < 0.02:
                break
        assert low <= timeout + 1e-9 and timeout <= high + 1e-9 and high - low < 0.02
    finally:
        ros.close()
        mock.stop()


def moving_then_still(msgs):
    """The stamps, s, of the step before the first moving one, the first and last moving ones, and the first
    still one after them; None until the arm has moved and stopped."""
    moving = [bool(np.any(m.velocity)) for m in msgs]
    if True not in moving:
        return None
    first = moving.index(True)
    last = next((i for i in range(first, len(moving)) if not moving[i]), None)
    if first == 0 or last is None:
        return None
    t = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in msgs]
    return t[first - 1], t[first], t[last - 1], t[last]
