"""The README's promises about rrl_node that need joint_states of the test's choosing: an rrl_node with no
arm, fed by this test (angles, names, stamps and rate; the Feeder) and recorded as a user would.

`puppet` (under /puppet, rate 50 Hz) serves most claims; its first test runs before it is fed.
A second one (/quitter) is stopped to see what it does on shutdown; it runs first, before the
puppet's 400 Hz feeder shares this process's interpreter with it.
"""

import re
import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import (NodeProcess, RosClient, move_to, parameters, stamp_key, stream, twist, wait_for)

from geometry_msgs.msg import TwistStamped  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.msg import Status
from rclpy.duration import Duration
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import planar_pose
from krpm_ros.core.status import Code

ARM_FILE = str(CONFIG / 'krpm4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)


class Feeder:
    """joint_states for an rrl_node without an arm: angles and names set by the test, stamped now, at `hz`."""

    def __init__(self, node, topic, names, q, hz):
        self.node, self.names, self.q, self.hz = node, list(names), list(q), hz
        self.pub = node.create_publisher(JointState, topic, qos_profile_sensor_data)
        self.stamps = set()
        self.since_set = set()  # the stamps of the messages with the angles last set
        self.count = 0
        self.lock = threading.Lock()
        self.closing = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def set(self, names, q, client=None):
        """Feed these names and angles from now on; with `client` (its joint_command recorded), wait
        until rrl_node has computed a command from one of their messages."""
        with self.lock:
            self.names, self.q = list(names), [float(v) for v in q]
            self.since_set = set()
        if client is not None:
            wait_for(lambda: any(stamp_key(m) in self.since_set for m in client.joint_command.snapshot()), 5,
                     'rrl_node did not take the new joint_states')

    def _run(self):
        while not self.closing.wait(1.0 / self.hz):
            with self.lock:
                msg = JointState(name=self.names, position=self.q)
                msg.header.stamp = self.node.get_clock().now().to_msg()
                self.since_set.add(stamp_key(msg))
            self.stamps.add(stamp_key(msg))
            self.pub.publish(msg)
            self.count += 1

    def close(self):
        self.closing.set()
        self.thread.join(2.0)


@contextmanager
def puppet_node(logs, namespace, commands='velocity_controller/commands', **params):
    """rrl_node under `namespace` with no arm (its `commands` topic remapped, as the README shows for
    ros2_control); a client recording its commands and status, and a Feeder (not started:
    client.feed(hz) starts it) for its joint_states."""
    remap = ['--ros-args', '-r', f'velocity_controller/commands:={commands}']
    rrl = NodeProcess('rrl_node', logs, namespace=namespace, cli=remap, arm_file=ARM_FILE, **params)
    client = RosClient(f'krpm_claims{namespace.replace("/", "_")}')
    client.rrl = rrl
    client.commands = client.record(Float64MultiArray, f'{namespace}/{commands}')
    client.joint_command = client.record(JointState, f'{namespace}/rrl_node/joint_command')
    client.status = client.record(Status, f'{namespace}/rrl_node/status')
    client.twist_pub = client.node.create_publisher(TwistStamped, f'{namespace}/rrl_node/twist_cmd', 10)
    client.feeder = None

    def feed(hz, names=ARM.joint_names, q=START):
        if client.feeder is None:
            client.feeder = Feeder(client.node, f'{namespace}/joint_states', names, q, hz)
        return client.feeder
    client.feed = feed
    try:
        wait_for(lambda: client.status.last() is not None, 30, lambda: f'rrl_node did not come up:\n{rrl.output()}')
        yield client
    finally:
        if client.feeder is not None:
            client.feeder.close()
        client.close()
        assert rrl.stop() == 0, rrl.output()


def test_on_shutdown_zero_is_sent_once_and_the_latency_logged(tmp_path):
    """README: "On shutdown it sends zero once"; "When it stops, the node logs its latency (p50, p99, max)",
    latency "one step": the median below one period.  The commands remapped (-r ...:=my_controller/commands)."""
    with puppet_node(tmp_path, '/quitter', commands='my_controller/commands', rate=100.0) as quitter:
        quitter.feed(200.0)
        wait_for(lambda: quitter.status.last().code == Code.OK, 10, 'the quitter does not take its joint_states')
        idle = len(quitter.status.snapshot())  # half a second idle first: ticks with no command to publish
        wait_for(lambda: len(quitter.status.snapshot()) >= idle + 5, 5, 'no status while idle')
        stream(quitter.twist_pub, twist(x=0.05), 1.0)
        assert np.any(quitter.commands.last().data), [(m.code, m.message) for m in quitter.status.snapshot()[-5:]]
        count = len(quitter.commands.snapshot())
        quitter.rrl.terminate()  # while the twist is fresh: the last command before it was moving the arm
        assert quitter.rrl.process.wait(10) == 0
        wait_for(lambda: not np.any(quitter.commands.last().data), 5, 'no zero command on shutdown')
        after = quitter.commands.snapshot()[count:]
        zeros = [m for m in after if not np.any(m.data)]
        assert len(zeros) == 1 and not np.any(after[-1].data) and np.any(after[-2].data if len(after) > 1
                                                                          else quitter.commands.snapshot()[-2].data)
    log = quitter.rrl.output()
    found = re.search(r'control loop: (\d+) commands published from new joint_states; received -> published '
                      r'over the last \d+: p50 ([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms', log)
    assert found, log
    computed, p50, p99, top = int(found[1]), *map(float, found.group(2, 3, 4))
    assert computed > 20 and 0 < p50 <= p99 <= top and p50 < 10.0  # one period at 100 Hz: 10 ms
    # a latency is of a command published: none of the idle ticks after the halt zeros (4, maybe sent before
    # this client was matched)
    assert computed <= len(quitter.commands.snapshot()) + 4, (computed, len(quitter.commands.snapshot()))


@pytest.fixture(scope='module')
def puppet(tmp_path_factory):
    with puppet_node(tmp_path_factory.mktemp('puppet_logs'), '/puppet', rate=50.0) as client:
        yield client


def puppet_plan(puppet, target=planar_pose(3, 0, 0), **fields):
    return move_to(puppet, target, execute=False, node='/puppet/rrl_node', **fields)


def test_no_joint_state_zero_velocity_then_nothing_and_no_plan(puppet):
    """README, NO_JOINT_STATE: no joint_states, zero velocity is sent; `halt_messages` (4) zero commands once
    the arm stops, then none until it moves ("0: zeros every period"); move_to has nothing to plan from.
    (Runs before the puppet is fed: the first test of its session.)"""
    assert puppet.feeder is None
    assert puppet.status.last().code == Code.NO_JOINT_STATE
    # ...saying whether anybody publishes them: here nobody (a driver not running, a topic not remapped)
    assert puppet.status.last().message.endswith('(0 publisher(s) of /puppet/joint_states matched)')
    # The first zeros went out as the node started, maybe before this client was matched: a pause and a
    # resume (the motion forgotten) start the count again, now that it is.
    seen = len(puppet.status.snapshot())
    assert puppet.call(SetBool, '/puppet/rrl_node/pause', SetBool.Request(data=True)).success
    # the loop publishes ~/status after its tick: the second one since the call comes after a paused tick
    wait_for(lambda: len(puppet.status.snapshot()) >= seen + 2, 5, 'no status after the pause')
    puppet.commands.clear()  # nothing is published while paused
    assert puppet.call(SetBool, '/puppet/rrl_node/pause', SetBool.Request(data=False)).success
    wait_for(lambda: len(puppet.commands.snapshot()) >= 4, 5, 'no zero commands after the resume')
    time.sleep(0.5)  # 25 periods at 50 Hz: nothing more may come
    commands = puppet.commands.snapshot()
    assert len(commands) == 4 and all(not np.any(m.data) for m in commands), [m.data for m in commands]
    with parameters(puppet, node='/puppet/rrl_node', halt_messages=0):  # an int, as `ros2 param set` types it
        wait_for(lambda: len(puppet.commands.snapshot()) >= 4 + 10, 5, 'halt_messages 0: no zero every period')
    assert all(not np.any(m.data) for m in puppet.commands.snapshot())
    response = puppet_plan(puppet)
    assert not response.success and response.code == Code.NO_JOINT_STATE, response.message
    # ...and a publisher matched whose messages do not come (a driver that is up but silent) is counted
    silent = puppet.node.create_publisher(JointState, '/puppet/joint_states', 10)
    try:
        wait_for(lambda: puppet.status.last().message.endswith('(1 publisher(s) of /puppet/joint_states matched)'),
                 10, lambda: f'the silent publisher is not counted: {puppet.status.last().message!r}')
        assert puppet.status.last().code == Code.NO_JOINT_STATE
    finally:
        puppet.node.destroy_publisher(silent)


def test_joint_states_are_matched_by_name(puppet):
    """README: joint_states "matched by name": reordered, with extra joints, they are the same joints."""
    names = list(reversed(ARM.joint_names)) + ['gripper']
    q = np.array([0.3, -0.4, 0.5, -0.6])  # not symmetric: an index match would give other angles
    feeder = puppet.feed(400.0)
    feeder.set(names, list(reversed(q)) + [0.9], puppet)
    plan = puppet_plan(puppet)
    assert plan.success, plan.message
    np.testing.assert_array_equal(plan.trajectory.points[0].positions, q)
    feeder.set(ARM.joint_names, START, puppet)


def test_thinned_to_rate_and_each_command_carries_its_joint_states_stamp(puppet):
    """README: "faster joint_states are thinned out to `rate`" (50 Hz here, joint_states at 400 Hz);
    ~/joint_command: "stamp = the joint_states they came from", the rates of velocity_controller/commands;
    ~/status at status_rate (10 Hz)."""
    feeder = puppet.feed(400.0)
    puppet.twist_pub.publish(twist(x=0.05))
    # velocity_controller/commands is not cleared: a command heard just before a clear, whose ~/joint_command
    # twin (the other topic) came just after it, would look like a ~/joint_command of rates never sent
    for recorder in (puppet.joint_command, puppet.status):
        recorder.clear()
    sent = feeder.count
    stream(puppet.twist_pub, twist(x=0.05), 2.0)
    sent = feeder.count - sent
    commands, times = puppet.joint_command.timed()
    rate = (len(times) - 1) / (times[-1] - times[0])
    print(f'\njoint_states sent at {sent / 2.0:.0f} Hz, commands at {rate:.1f} Hz (rate 50 Hz)')
    assert sent > 300  # well above rate: there is something to thin
    assert 25.0 <= rate <= 52.0  # not above rate; below it only on a loaded machine
    _, times = puppet.status.timed()
    assert (len(times) - 1) / (times[-1] - times[0]) == pytest.approx(10.0, rel=0.25)
    assert all(stamp_key(c) in feeder.stamps for c in commands)
    assert len({stamp_key(c) for c in commands}) == len(commands)  # a new joint_states for each
    # Each moving command on both topics (~/joint_command has every tick; velocity_controller/commands stops
    # after its halt_messages zeros while the arm is still, as before the twist took effect)
    data = {tuple(m.data) for m in puppet.commands.snapshot()}
    moving = [c for c in commands if np.any(c.velocity)]
    assert len(moving) > 0.5 * len(commands) and all(tuple(c.velocity) in data for c in moving)


def test_a_stamp_older_than_the_last_is_refused(puppet):
    """README, BAD_INPUT: joint_states are refused with "a stamp ... older than the last one"."""
    feeder = puppet.feed(400.0)
    puppet.call(Trigger, '/puppet/rrl_node/stop', Trigger.Request())  # idle: ~/status free to say BAD_INPUT
    late = JointState(name=list(ARM.joint_names), position=list(START + 0.1))
    before = puppet.status.last().bad_messages
    for _ in range(5):  # best effort: one may be dropped
        late.header.stamp = (puppet.node.get_clock().now() - Duration(seconds=0.1)).to_msg()  # within the timeout
        feeder.pub.publish(late)
        try:
            wait_for(lambda: puppet.status.last().bad_messages > before, 1, 'not counted')
            break
        except AssertionError:
            continue
    status = puppet.status.last()
    assert status.bad_messages == before + 1
    assert status.code == Code.BAD_INPUT and 'stamp older than the last joint_states' in status.message
    plan = puppet_plan(puppet)
    np.testing.assert_array_equal(plan.trajectory.points[0].positions, START)  # the late angles were not taken


def test_singular_through_the_node(puppet):
    """README, SINGULAR: J A^-1 J^T ill-conditioned: the arm stops; damping > 0 passes with damped least
    squares.  The stretched-out arm (all joints 0) has no X row in J: exactly singular."""
    feeder = puppet.feed(400.0)
    feeder.set(ARM.joint_names, np.zeros(ARM.n))
    try:
        stream(puppet.twist_pub, twist(x=-0.1), 10.0, until=lambda: puppet.status.last().code == Code.SINGULAR)
        status = puppet.status.last()
        assert status.code == Code.SINGULAR and 'singular: condition' in status.message and 'stopped' in status.message
        assert status.condition > 1e8  # singular_condition
        assert not np.any(puppet.commands.last().data)
        # Exactly singular, a twist straight back has no effect even damped: a sideways one (README, NEAR_SINGULAR).
        with parameters(puppet, node='/puppet/rrl_node', damping=0.05):
            stream(puppet.twist_pub, twist(z=-0.1), 10.0,
                   until=lambda: 'damped least squares' in puppet.status.last().message)
            status = puppet.status.last()
            assert status.code == Code.SINGULAR and 'damped least squares in use' in status.message
            rates = np.array(puppet.commands.last().data)
            assert np.any(rates) and np.all(np.abs(rates) <= ARM.velocity_limits)
    finally:
        feeder.set(ARM.joint_names, START, puppet)


def test_not_converged_through_the_node(puppet):
    """README, NOT_CONVERGED: the trim did not reach nr_tolerance in nr_max_iterations (0 here, one step);
    with iterations, it trims until within nr_tolerance, fewer of them for a looser one."""
    puppet.feed(400.0)
    with parameters(puppet, node='/puppet/rrl_node', nr_max_iterations=0, fallback='none'):
        response = puppet_plan(puppet, steps=1)
    assert not response.success and response.code == Code.NOT_CONVERGED, response.message
    assert 'did not converge in 0 iterations' in response.message
    with parameters(puppet, node='/puppet/rrl_node', nr_tolerance=1e-3, fallback='none'):
        loose = puppet_plan(puppet, steps=1)
    tight = puppet_plan(puppet, steps=1)  # nr_tolerance 1e-9
    assert loose.success and tight.success, (loose.message, tight.message)
    assert loose.position_error <= 1e-3 and tight.position_error <= 1e-9
    assert 0 < loose.nr_iterations < tight.nr_iterations
