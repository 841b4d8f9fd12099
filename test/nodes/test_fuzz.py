"""Fuzzed input to the running rrl_node: thousands of bad (and some odd but valid) messages, requests and parameters.

A seeded generator (SEED; a failure names the case) mixes, while the mock arm runs:
joint states with missing, duplicated or renamed joints, NaN/inf, lengths that disagree,
stamps far in the past or the future, and valid ones with extra, reordered joints; twists and
poses with NaN/inf, huge values, unknown frames, off-plane parts; move_to requests with fields
at zero, negative, NaN or huge; parameters of the wrong type or out of range.  Then: the node
is up, every command it published is finite and within the velocity limits, each bad
request got a failure naming its problem, the bad messages were counted in ~/status, and the
warnings were throttled (log lines counted).
"""

import math
import re
import signal
import time

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import WARN_PERIOD, arm_and_rrl_node, move_to, parameter_msg, positions, twist, wait_for

from builtin_interfaces.msg import Time  # noqa: E402 (ros_support sets the environment)
from geometry_msgs.msg import PoseStamped, TwistStamped
from krpm_interfaces.srv import MoveTo, ResetJoints
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from krpm_ros.core.arm_file import load_arm
from krpm_ros.nodes.conversions import pose_to_msg
from krpm_ros.core.goal_move import reach_problem
from krpm_ros.core.kinematics import jacobian, planar_pose
from krpm_ros.core.status import Code

SEED = 20261213
ARM_FILE = str(CONFIG / 'krpm4_fig4.yaml')
ARM = load_arm(ARM_FILE)
NAMES = list(ARM.joint_names)
START = deg(90, 0, -90, 0)
TOPIC_MESSAGES = 2400
REQUESTS = 300
PARAMETER_SETS = 300
HUGE = (1e300, -1e300, 1e30, 1e9)
NONFINITE = (math.nan, math.inf, -math.inf)


def stamp(t):
    sec = math.floor(t)
    return Time(sec=int(sec), nanosec=int((t - sec) * 1e9))


def bad_joint_state(rng, now):
    """A JointState rrl_node must refuse, and what is wrong with it."""
    kind = rng.choice(['missing', 'duplicated', 'renamed', 'nonfinite', 'lengths', 'past', 'future'])
    names, values = list(NAMES), list(START + rng.normal(0, 0.01, len(NAMES)))
    msg_stamp = stamp(now)
    if kind == 'missing':
        i = rng.integers(len(names))
        del names[i], values[i]
    elif kind == 'duplicated':
        i, j = rng.choice(len(names), 2, replace=False)
        names[j] = names[i]
    elif kind == 'renamed':
        names[rng.integers(len(names))] = f'joint{rng.integers(5, 99)}'
    elif kind == 'nonfinite':
        values[rng.integers(len(values))] = float(rng.choice(NONFINITE))
    elif kind == 'lengths':
        values = values[:-1] if rng.random() < 0.5 else values + [0.0]
    elif kind == 'past':
        msg_stamp = stamp(now - float(rng.uniform(1.0, 1e6)))
    else:
        msg_stamp = stamp(now + float(rng.uniform(1.0, 1e4)))
    msg = JointState(name=names, position=[float(v) for v in values])
    msg.header.stamp = msg_stamp
    return msg, kind


def odd_joint_state(rng, latest):
    """A valid JointState: the mock's latest positions, reordered, with extra joints, unstamped."""
    q = positions([latest], NAMES)[0]
    names, values = list(NAMES) + ['gripper', 'wrist_camera'], list(q) + [0.1, -0.2]
    order = rng.permutation(len(names))
    return JointState(name=[names[i] for i in order], position=[float(values[i]) for i in order])


def bad_twist(rng):
    kind = rng.choice(['nonfinite', 'frame', 'off_plane'])
    values = list(rng.normal(0, 0.1, 3))
    frame = 'base_link'
    if kind == 'nonfinite':
        values[rng.integers(3)] = float(rng.choice(NONFINITE))
    elif kind == 'frame':
        frame = str(rng.choice(['world', 'map', 'tool0', 'base_link ', '/base_link']))
    msg = twist(*values, frame=frame)
    if kind == 'off_plane':  # a planar arm cannot follow linear.y, angular.x or angular.z
        part, axis = [(msg.twist.linear, 'y'), (msg.twist.angular, 'x'), (msg.twist.angular, 'z')][rng.integers(3)]
        setattr(part, axis, float(rng.choice([0.1, -1.0, *HUGE])))
    return msg, kind


def good_twist(rng):
    """Valid, some of them huge: rrl_node must clamp them to the hand and joint speed limits."""
    values = rng.normal(0, 0.3, 3)
    if rng.random() < 0.3:
        values[rng.integers(3)] = float(rng.choice(HUGE))
    return twist(*values, frame=str(rng.choice(['base_link', ''])))


def bad_pose(rng):
    kind = rng.choice(['nonfinite', 'huge', 'frame', 'quaternion', 'off_plane'])
    msg = PoseStamped(pose=pose_to_msg(*planar_pose(*rng.uniform([1.5, -2, -1], [3, 0, 1]))))
    msg.header.frame_id = 'base_link'
    if kind == 'nonfinite':
        setattr(msg.pose.position, str(rng.choice(['x', 'y', 'z'])), float(rng.choice(NONFINITE)))
    elif kind == 'huge':
        msg.pose.position.x = float(rng.choice(HUGE))
    elif kind == 'frame':
        msg.header.frame_id = 'world'
    elif kind == 'quaternion':
        o = msg.pose.orientation
        o.x = o.y = o.z = o.w = float(rng.choice([0.0, 1e-6, 1e9]))
    else:
        msg.pose.position.y = float(rng.uniform(0.1, 1.0))
    return msg, kind


def good_pose(rng):
    """A reachable hand target."""
    while True:
        target = planar_pose(*rng.uniform([1.5, -2, -1], [3, 0, 1]))
        if reach_problem(ARM, target) is None:
            break
    msg = PoseStamped(pose=pose_to_msg(*target))
    msg.header.frame_id = 'base_link'
    return msg


def bad_request(rng):
    """A MoveTo request with one bad field (or all fields zero), and words its answer must contain."""
    request = MoveTo.Request(target=pose_to_msg(*planar_pose(3, 0, 0)), steps=80, algorithm='graded',
                             execute=bool(rng.random() < 0.5))
    kind = rng.choice(['zero', 'steps', 'abig', 'tolerance', 'algorithm', 'position', 'huge_position',
                       'quaternion', 'off_plane', 'joint_goal'])
    if kind == 'zero':  # every field at its default, zero but the quaternion's w = 1, or that too
        request = MoveTo.Request()
        if rng.random() < 0.5:
            return request, kind, 'steps must be 1..'
        request.target.orientation.w = 0.0
        return request, kind, 'target: orientation quaternion of norm 0'
    if kind == 'steps':
        request.steps = int(rng.choice([0, 100001, 2 ** 32 - 1]))
        return request, kind, 'steps must be 1..'
    if kind in ('abig', 'tolerance'):
        setattr(request, kind, float(rng.choice([-1.0, -1e300, 1e300, *NONFINITE])))
        return request, kind, f'{kind} must be'
    if kind == 'algorithm':
        request.algorithm = str(rng.choice(['fastest', 'GRADED', ' graded', 'none;rm', '\u00e9']))
        return request, kind, 'unknown weighting algorithm'
    if kind == 'position':
        setattr(request.target.position, str(rng.choice(['x', 'y', 'z'])), float(rng.choice(NONFINITE)))
        return request, kind, 'target: NaN or infinite'
    if kind == 'huge_position':
        request.target.position.z = float(rng.choice(HUGE))
        return request, kind, 'out of reach'
    if kind == 'quaternion':
        request.target.orientation.w = float(rng.choice([0.0, 1e9]))
        return request, kind, 'not a rotation'
    if kind == 'joint_goal':  # the target ignored: a joint goal with an unknown joint, NaN, or out of reach
        request.joint_names, request.joint_positions, words = [
            (['joint9'], [0.1], "joint goal: unknown joints ['joint9']"),
            ([], [float(rng.choice(NONFINITE))] * 4, 'joint goal: NaN or infinite joint_positions'),
            (['joint2', 'joint3'], [0.1], 'joint goal: 2 names but 1 joint_positions'),
            ([], [0.0, 0.0, 3.0, 0.0], 'joint goal: goal [0.0, 0.0, 3.0, 0.0]: joint3 outside the reach limits'),
        ][rng.integers(4)]
        return request, kind, words
    request.target.orientation.x, request.target.orientation.w = 0.6, 0.8  # a rotation about +X
    return request, kind, 'X-Z plane'


def bad_parameter(rng):
    """A parameter rrl_node must refuse, and words the reason must contain."""
    kind = rng.choice(['range', 'type', 'array', 'string', 'read_only', 'undeclared', 'integer'])
    if kind == 'range':
        name = str(rng.choice(['rate', 'abig', 'tolerance', 'command_timeout', 'joint_state_timeout', 'damping',
                               'singular_condition', 'max_linear_speed', 'status_rate']))
        return parameter_msg(name, float(rng.choice([-1.0, -1e300, 1e300, *NONFINITE]))), 'out of range'
    if kind == 'type':
        name, value = [('rate', 'fast'), ('abig', True), ('algorithm', 2.0), ('hard_limits', 'yes'),
                       ('nr_max_iterations', 2.5), ('velocity_limits', 'all'), ('damping', 'x')][rng.integers(7)]
        return parameter_msg(name, value), f'{name} must be'  # (an integer for a double is accepted: test_node_interop)
    if kind == 'array':
        name = str(rng.choice(['velocity_limits', 'fixed_weights']))
        value = [[], [1.0] * 3, [1.0] * 5, [1.0, 1.0, math.nan, 1.0], [1.0, 0.0, 1.0, 1.0],
                 [-1.0, 1.0, 1.0, 1.0], [math.inf] * 4][rng.integers(7)]
        return parameter_msg(name, value), f'{name} must be 4 finite numbers > 0'
    if kind == 'string':
        name = str(rng.choice(['algorithm', 'service_introspection']))
        word = 'unknown weighting algorithm' if name == 'algorithm' else 'service_introspection must be one of'
        return parameter_msg(name, str(rng.choice(['', 'fastest', 'on', 'CONTENTS']))), word
    if kind == 'read_only':
        return parameter_msg(str(rng.choice(['arm_file', 'robot_description', 'base_link', 'tip_link'])),
                             'panda.yaml'), 'read-only'
    if kind == 'undeclared':
        return parameter_msg(f'no_such_parameter_{rng.integers(100)}', 1.0), 'undeclared parameter'
    return parameter_msg('nr_max_iterations', int(rng.choice([-1, 10001, 2 ** 62]))), 'out of range'


@pytest.fixture(scope='module')
def ros(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('fuzz_logs'), ARM_FILE) as client:
        yield client


def test_fuzzed_input_leaves_the_node_up_safe_and_counting(ros):
    rng = np.random.default_rng(SEED)
    node = ros.node
    pubs = {'joint_states': node.create_publisher(JointState, '/joint_states', qos_profile_sensor_data),
            'twist_cmd': node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10),
            'pose_cmd': node.create_publisher(PoseStamped, '/rrl_node/pose_cmd', 10)}
    move_client = node.create_client(MoveTo, '/rrl_node/move_to')
    param_client = node.create_client(SetParameters, '/rrl_node/set_parameters')
    assert move_client.wait_for_service(10) and param_client.wait_for_service(10)
    get = ros.call(GetParameters, '/rrl_node/get_parameters', GetParameters.Request(names=['rate', 'algorithm',
                                                                                          'velocity_limits']))
    mock_says = [None]  # the mock's latest joint state (it alone fills in velocities)

    def from_mock(msg):
        if len(msg.velocity):
            mock_says[0] = msg
    node.create_subscription(JointState, '/joint_states', from_mock, qos_profile_sensor_data)
    wait_for(lambda: mock_says[0] is not None, 5, 'no joint_states from the mock')
    log_start = len(ros.rrl.output().splitlines())
    before = ros.status.last().bad_messages
    sent = {topic: 0 for topic in pubs}
    bad_sent = 0
    requests, parameter_sets = [], []
    topics = ['joint_states'] * 10 + ['twist_cmd'] * 5 + ['pose_cmd'] * 3
    schedule = rng.permutation(['topic'] * TOPIC_MESSAGES + ['move_to'] * REQUESTS + ['parameters'] * PARAMETER_SETS)
    started = time.monotonic()
    for kind in schedule:
        if kind in ('move_to', 'parameters'):  # a few at a time: a client's history (depth 10) drops the rest
            wait_for(lambda: sum(not f.done() for *_, f in requests[-8:] + parameter_sets[-8:]) < 4, 30,
                     'rrl_node stopped answering')
        if kind == 'move_to':
            request, what, words = bad_request(rng)
            requests.append((what, words, move_client.call_async(request)))
            continue
        if kind == 'parameters':
            param, words = bad_parameter(rng)
            parameter_sets.append((param, words, param_client.call_async(SetParameters.Request(parameters=[param]))))
            continue
        kind = topics[rng.integers(len(topics))]
        if kind == 'joint_states':
            if rng.random() < 0.8:
                msg, _ = bad_joint_state(rng, time.time())
                bad_sent += 1
            else:
                msg = odd_joint_state(rng, mock_says[0])
        elif kind == 'twist_cmd':
            good = rng.random() < 0.4
            msg = good_twist(rng) if good else bad_twist(rng)[0]
            bad_sent += not good
        else:
            good = rng.random() < 0.2
            msg = good_pose(rng) if good else bad_pose(rng)[0]
            bad_sent += not good
        pubs[kind].publish(msg)
        sent[kind] += 1
        time.sleep(0.004)  # ~200 messages/s: a fast publisher, not a flood the transport drops
    fuzz_seconds = time.monotonic() - started
    wait_for(lambda: all(f.done() for *_, f in requests + parameter_sets), 60, 'requests not all answered')
    time.sleep(1.5)  # the last bad messages reach ~/status
    assert ros.rrl.process.poll() is None and ros.mock.process.poll() is None, ros.rrl.output()

    # Every answer is a failure that names the problem.
    for what, words, future in requests:
        r = future.result()
        assert not r.success and r.code != Code.OK and words in r.message, (SEED, what, r.message)
    for param, words, future in parameter_sets:
        result = future.result().results[0]
        assert not result.successful and words in result.reason, (SEED, param.name, result.reason)
    again = ros.call(GetParameters, '/rrl_node/get_parameters', GetParameters.Request(names=['rate', 'algorithm',
                                                                                            'velocity_limits']))
    assert again.values == get.values  # no bad value got in

    # Every command published meanwhile was finite and within the velocity limits, and some moved the arm.
    commands, times = ros.commands.timed()
    rates = np.array([m.data for m, t in zip(commands, times) if t >= started])
    print(f'\nfuzz (seed {SEED}): {sum(sent.values())} messages {sent} ({bad_sent} bad), {len(requests)} move_to, '
          f'{len(parameter_sets)} parameter sets in {fuzz_seconds:.1f} s; {len(rates)} commands, '
          f'largest |rate| / limit {np.abs(rates / ARM.velocity_limits).max():.3f}')
    assert len(rates) > 10 * fuzz_seconds  # it kept commanding (100 Hz; less when the machine is loaded)
    assert np.all(np.isfinite(rates)) and np.all(np.abs(rates) <= ARM.velocity_limits * (1 + 1e-9))
    assert np.abs(rates).max() > 0.5 * ARM.velocity_limits.min()  # the valid huge twists drove it hard

    # Counted in ~/status: no valid message counted, and most bad ones (joint_states is best effort with a
    # history of 50, and rrl_node shares 2 cores with the mock and this test: some do not arrive).
    statuses = ros.status.snapshot()
    counted = statuses[-1].bad_messages - before
    print(f'counted {counted} of {bad_sent} bad messages in ~/status')
    assert 0.5 * bad_sent <= counted <= bad_sent
    said = [s for s in statuses if s.code == Code.BAD_INPUT]
    assert said and re.search(r'(joint_states|twist_cmd|pose_cmd) ignored: ', said[-1].message)
    # Paced, every one arrives and bad ones alone are counted, exactly: batches of 2 bad and 2 valid,
    # under the history depth of rrl_node's subscriptions (50 for joint_states), with the mock paused
    # (its 500 Hz joint_states would push ours out of that history).
    valid = {'joint_states': lambda: odd_joint_state(rng, mock_says[0]), 'twist_cmd': lambda: good_twist(rng),
             'pose_cmd': lambda: good_pose(rng)}
    ros.mock.process.send_signal(signal.SIGSTOP)
    try:
        for topic, make in (('joint_states', lambda: bad_joint_state(rng, time.time())[0]),
                            ('twist_cmd', lambda: bad_twist(rng)[0]), ('pose_cmd', lambda: bad_pose(rng)[0])):
            time.sleep(0.3)
            first = ros.status.last().bad_messages
            for batch in range(1, 11):
                for msg in (make(), valid[topic](), make(), valid[topic]()):
                    pubs[topic].publish(msg)
                wait_for(lambda: ros.status.last().bad_messages >= first + 2 * batch, 5, f'bad {topic} not counted')
            time.sleep(0.3)
            assert ros.status.last().bad_messages == first + 20, f'{topic}: valid messages counted as bad'
    finally:
        ros.mock.process.send_signal(signal.SIGCONT)
    # The valid twists are followed: the hand velocity of the command, J(q) w, is the twist (small
    # enough to stay under every speed limit, so nothing scales it).
    v = np.array([0.05, -0.03, 0.1])
    commands_before = len(ros.commands.snapshot())
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        pubs['twist_cmd'].publish(twist(*v))
        time.sleep(0.02)
    command = ros.commands.snapshot()[-1].data
    assert len(ros.commands.snapshot()) > commands_before
    hand = jacobian(ARM, positions([mock_says[0]], NAMES)[0]) @ np.array(command)
    np.testing.assert_allclose(hand, v, atol=0.05 * np.linalg.norm(v))  # q moves between state and command

    # Warnings throttled: at most one per topic per WARN_PERIOD, each saying how many it left out.
    log = ros.rrl.output().splitlines()[log_start:]
    window = time.monotonic() - started
    assert not [line for line in log if 'refused to publish' in line]  # the servo never needed the last defence
    for topic in pubs:
        lines = [line for line in log if f'{topic} ignored:' in line]
        print(f'{topic}: {len(lines)} warning lines in {window:.1f} s')
        assert 1 <= len(lines) <= window / WARN_PERIOD + 1, lines
        assert any('more ignored since the last warning' in line for line in lines[1:]) or len(lines) == 1

    # ...and it still does its job.
    assert ros.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request(positions=START.tolist())).success
    time.sleep(0.6)  # the last fuzzed commands go stale
    done = move_to(ros, planar_pose(3, 0, 0))
    assert done.success, done.message
    node.destroy_client(move_client)
    node.destroy_client(param_client)
