"""The README's promises about the running nodes that no other test checks, each through the ROS interface.

Three sessions, each shared by the claims that need it (module fixtures):
- `pair`: mock_arm_node + rrl_node on the paper's 4-joint arm (config/krpm4.yaml), from Figure 4's start.
  Rates are judged against the joints they came from: ~/joint_command carries the stamp of its
  joint_states, so each command is matched with the exact joint angles it was computed from.
- a mock_arm_node under /stops that this test commands itself (hard stops).
- `panda`: mock_arm_node + rrl_node on the 7-joint Panda under /panda (spatial twist and pose).
test_readme_claims_fed.py has the claims that need joint_states of the test's choosing.
"""

import re
import time

import numpy as np
import pytest
import yaml

from conftest import CONFIG, deg
from ros_support import (NodeProcess, RosClient, arm_and_rrl_node, in_mode, matched, move_to, parameters, positions,
                         start_move_to, stream, twist, wait_for)

from geometry_msgs.msg import PoseStamped, TwistStamped  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.msg import Status
from krpm_interfaces.srv import MoveTo, ResetJoints
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import qos_profile_services_default
from sensor_msgs.msg import JointState
from service_msgs.msg import ServiceEventInfo
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import forward_kinematics, jacobian, planar_pose, task_vector
from krpm_ros.core.status import Code
from krpm_ros.nodes.conversions import pose_to_msg

ARM_FILE = str(CONFIG / 'krpm4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)  # Figure 4's start: hand at X = 2, Z = -2, P = 0
UNLIMITED = [np.inf] * ARM.n  # acceleration_limits: none (the ramp from rest is test_acceleration_action's)
MOCK_COMMAND_TIMEOUT = 0.05  # s: the mock arm holds still when rrl_node is silent this long (short: see the pose test)
PANDA_FILE = str(CONFIG / 'panda.yaml')
PANDA = load_arm(PANDA_FILE)
README = (CONFIG.parent / 'README.md').read_text()
PARAMS_FILE = (CONFIG / 'rrl_node.yaml').read_text()


# --- helpers ----------------------------------------------------------------------------------------
def commanded(ros, names):
    """(q, w) of the commands so far, each with the joints it was computed from (ros.tapped: every joint_states)."""
    ros.tapped.take()
    return matched([m for m, *_ in ros.tapped.messages], ros.joint_command.snapshot(), names)


def weighted_rrl(arm, q, v, weights):
    """Eq. 8 computed here with numpy: w = A^-1 J^T (J A^-1 J^T)^-1 v."""
    J = jacobian(arm, q)
    a_inv = np.diag(1.0 / np.asarray(weights))
    return a_inv @ J.T @ np.linalg.solve(J @ a_inv @ J.T, v)


def xzp(q):
    """The planar hand (X, Z, P) at joint angles q."""
    return task_vector(ARM, forward_kinematics(ARM, q))

def pose_cmd(target, frame='base_link'):
    msg = PoseStamped(pose=pose_to_msg(*target))
    msg.header.frame_id = frame
    return msg

def reset(ros, q=START, node=''):
    """Stop rrl_node, put the mock arm at q, forget what was recorded."""
    ros.call(Trigger, f'{node}/rrl_node/stop', Trigger.Request())
    assert ros.call(ResetJoints, f'{node}/mock_arm_node/reset', ResetJoints.Request(positions=list(q))).success
    wait_for(lambda: in_mode(ros, Status.MODE_IDLE), 5, 'rrl_node not idle')
    for recorder in (ros.joint_states, ros.joint_command, ros.commands, ros.status, ros.tapped):
        recorder.clear()
    wait_for(lambda: ros.joint_command.last() is not None and ros.status.last() is not None, 5, 'no commands')

# --- the mock arm + rrl_node pair on the 4-joint arm ------------------------------------------------

@pytest.fixture(scope='module')
def pair(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('claims_logs'), ARM_FILE,
                          mock_params={'initial_positions': START.tolist(), 'command_timeout': MOCK_COMMAND_TIMEOUT},
                          rrl_params={'joint_state_timeout': 1.0}) as client:  # as test_faults: moves outlast pauses
        client.joint_command = client.record(JointState, '/rrl_node/joint_command')
        client.tapped = client.tap(JointState, '/joint_states', reliable=False)
        client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        client.pose_pub = client.node.create_publisher(PoseStamped, '/rrl_node/pose_cmd', 10)
        yield client


def test_velocity_limited_scales_every_rate_by_one_factor(pair):
    """README, VELOCITY_LIMITED: "rates were scaled down (direction kept) to velocity_limits".

    A twist asking 5x the limits (computed here from eq. 8 at the start) must give rates with
    max_i |w_i| / limit_i = 1 and w parallel to eq. 8's unscaled solution at the same joint angles.
    Algorithm none with fixed_weights (1, 2, 1, 1) also checks that A is the parameter's.
    """
    limits = np.array([0.02, 0.016, 0.024, 0.02])
    weights = [1.0, 2.0, 1.0, 1.0]
    direction = np.array([0.1, 0.05, 0.0])
    v = direction * 5.0 / np.max(np.abs(weighted_rrl(ARM, START, direction, weights)) / limits)
    assert np.linalg.norm(v[:2]) < 0.5  # below max_linear_speed: only the joint limits bind
    with parameters(pair, algorithm='none', fixed_weights=weights, velocity_limits=limits.tolist()):
        reset(pair)
        streaming = time.monotonic()
        stream(pair.twist_pub, twist(*v), 0.8)
        streamed = time.monotonic()
        pairs = commanded(pair, ARM.joint_names)
        moving = [(q, w) for q, w in pairs if np.any(w)]
        assert len(moving) > 20, len(pairs)
        for q, w in moving:
            unscaled = weighted_rrl(ARM, q, v, weights)
            assert np.max(np.abs(w) / limits) == pytest.approx(1.0, abs=1e-9)
            cosine = w @ unscaled / (np.linalg.norm(w) * np.linalg.norm(unscaled))
            assert cosine > 1 - 1e-9, (w, unscaled)
            assert np.max(np.abs(unscaled) / limits) == pytest.approx(5.0, rel=0.1)  # asked 5x
        said = [s for s, t in zip(*pair.status.timed()) if streaming + 0.1 < t < streamed]  # the twist fresh
        assert said and all(s.code == Code.VELOCITY_LIMITED for s in said), [s.message for s in said]
        last = said[-1]
        assert 'scaled' in last.message and last.scale == pytest.approx(0.2, rel=0.1)
        assert list(last.weights) == weights  # ~/status: the weights A in use
        q = moving[-1][0]
        J = jacobian(ARM, q)
        assert last.condition == pytest.approx(np.linalg.cond(J @ np.diag(1 / np.array(weights)) @ J.T), rel=0.05)
        np.testing.assert_allclose(last.limit_margins, np.minimum(q - ARM.lower, ARM.upper - q), atol=0.01)


def test_abig_and_tolerance_parameters_set_the_weights(pair):
    """README: abig, tolerance (algorithm tolerance: A_ii = ABIG within `tolerance` of a limit, else 1).

    At Figure 4's start joints 1 and 3 are 70 deg (1.22 rad) from a limit of config/krpm4.yaml
    (+-160 deg), joints 2 and 4 are 160 deg: a zone of 1.3 rad holds joints 1 and 3, one of 1.2 rad none.
    """
    for tolerance, weights in ((1.3, [50.0, 1.0, 50.0, 1.0]), (1.2, [1.0] * 4)):
        with parameters(pair, algorithm='tolerance', abig=50.0, tolerance=tolerance):
            reset(pair)
            stream(pair.twist_pub, twist(x=0.01), 5.0, until=lambda: pair.status.last().mode == Status.MODE_TWIST)
            stream(pair.twist_pub, twist(x=0.01), 0.3)
            assert list(pair.status.last().weights) == weights, tolerance


def test_hand_speed_limits_and_the_planar_twist_components(pair):
    """README: max_linear_speed, max_angular_speed; planar twists in linear.x, linear.z, angular.y.

    Asked (3, -4) m/s and 5 rad/s, the hand must move at J w = (0.12, -0.16) m/s (0.2 m/s, the
    direction kept) and 0.3 rad/s, the limits set here, at the exact joint angles of each command.
    """
    with parameters(pair, max_linear_speed=0.2, max_angular_speed=0.3):
        reset(pair)
        stream(pair.twist_pub, twist(x=3.0, z=-4.0, pitch=5.0), 0.5)
        moving = [(q, w) for q, w in commanded(pair, ARM.joint_names) if np.any(w)]
        assert len(moving) > 10
        asked = np.array([0.12, -0.16, 0.3])
        hand = np.array([jacobian(ARM, q) @ w for q, w in moving])
        # From rest the rates ramp up within acceleration_limits, the hand on the asked direction.
        full = np.all(np.abs(hand - asked) <= 1e-9, axis=1)
        ramp = int(np.argmax(full))
        assert full[ramp:].all() and ramp <= 3, hand
        assert np.all(hand[:ramp] @ asked / np.linalg.norm(hand[:ramp], axis=1) > (1 - 1e-6) * np.linalg.norm(asked))


def servo_to(ros, msg, seconds):
    """Stream a pose target until rrl_node says it got there (after having been on its way)."""
    ros.status.clear()

    def arrived():
        said = [s.message for s in ros.status.snapshot()]
        return 'at the pose target' in said[1:] and any(m != 'at the pose target' for m in said)
    stream(ros.pose_pub, msg, seconds, until=arrived)
    assert arrived(), ros.status.last().message
    wait_for(lambda: not np.any(ros.commands.last().data), 2, 'no zero command at the target')


def pose_commands(ros, target, seconds):
    """Servo to a planar target; the (q, w) pairs meanwhile."""
    servo_to(ros, pose_cmd(target), seconds)
    return commanded(ros, ARM.joint_names)


def test_pose_servo_gain_speed_limit_and_goal_tolerances(pair):
    """README: ~/pose_cmd "gain, speed-limited"; pose_gain; goal_position_tolerance, goal_orientation_tolerance.

    Far from the target the hand moves at max_linear_speed toward it; near it at pose_gain times
    the error (J w = gain (x_target - x) at each command's joint angles); it stops once the error
    is within the goal tolerance, so it ends within the tolerance but short of the default 1e-6:
    after the last check the mock arm moves on at the last rate, gain * tolerance, for at most two
    of its command_timeouts (one step capped at it after a pause, then while the command is
    fresh), however loaded the machine: it ends beyond (1 - 2 gain command_timeout) * tolerance.
    """
    gain, linear_tol, angular_tol = 3.0, 4e-3, 8e-3
    short = 1 - 2 * gain * MOCK_COMMAND_TIMEOUT
    with parameters(pair, pose_gain=gain, max_linear_speed=0.2, goal_position_tolerance=linear_tol,
                    goal_orientation_tolerance=angular_tol, acceleration_limits=UNLIMITED):  # no ramp from rest
        reset(pair)
        target = np.array([2.0, -1.0, 0.0])  # 1 m above the start: gain * error = 3 m/s, clamped
        pairs = pose_commands(pair, planar_pose(*target), 15.0)
        far = [(q, w) for q, w in pairs if np.linalg.norm(target[:2] - xzp(q)[:2]) > 0.2 / gain + 0.01 and np.any(w)]
        near = [(q, w) for q, w in pairs if np.linalg.norm(target[:2] - xzp(q)[:2]) < 0.15 / gain and np.any(w)]
        assert len(far) > 10 and len(near) > 10
        for q, w in far:
            hand_velocity = jacobian(ARM, q) @ w
            assert np.linalg.norm(hand_velocity[:2]) == pytest.approx(0.2, rel=1e-9)
            error = target - xzp(q)
            assert hand_velocity[:2] @ error[:2] / (0.2 * np.linalg.norm(error[:2])) > 1 - 1e-9  # toward it
        for q, w in near:
            np.testing.assert_allclose(jacobian(ARM, q) @ w, gain * (target - xzp(q)), atol=1e-9)
        end = np.linalg.norm(target[:2] - xzp(positions([pair.joint_states.last()], ARM.joint_names)[0])[:2])
        assert short * linear_tol < end <= linear_tol
        # The hand pitch alone off by 0.2 rad: it stops within the orientation tolerance.
        turned = xzp(positions([pair.joint_states.last()], ARM.joint_names)[0]) + [0.0, 0.0, 0.2]
        pose_commands(pair, planar_pose(*turned), 10.0)
        end = abs(turned[2] - xzp(positions([pair.joint_states.last()], ARM.joint_names)[0])[2])
        assert short * angular_tol < end <= angular_tol


def test_trajectory_speed_scale_times_the_plan(pair):
    """README: trajectory_speed_scale ("share of the velocity limits a plan is timed at", config/rrl_node.yaml).

    Each segment of the planned trajectory takes as long as its slowest joint needs at that share:
    max_i |dq_i| / dt / limit_i = scale for every segment longer than the 1 ms floor, but for the first
    and last few, where the plan speeds up from rest and slows down within acceleration_limits.
    """
    for scale in (0.3, 0.8):
        with parameters(pair, trajectory_speed_scale=scale):
            reset(pair)
            plan = move_to(pair, planar_pose(3, 0, 0), execute=False)
        assert plan.success, plan.message
        q = np.array([p.positions for p in plan.trajectory.points])
        t = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in plan.trajectory.points])
        share = (np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] / ARM.velocity_limits).max(axis=1)
        timed = np.diff(t) > 1.001e-3
        assert timed.sum() > 50
        # at the scale between the start and stop ramps (acceleration_limits), below it on them
        assert np.all(share <= scale * (1 + 1e-5)) and share[0] < scale and share[-1] < scale  # times in ns
        cruise = timed & np.isclose(share, scale, rtol=1e-5)
        assert cruise.sum() > 0.8 * timed.sum(), share


def test_tracking_gain_is_the_joint_feedback_of_an_execution(pair):
    """README: tracking_gain. After the plan's end the reference holds the last waypoint with zero
    rate, so the commands of the settling are w = tracking_gain (q_final - q) at each command's q."""
    gain = 7.0
    with parameters(pair, tracking_gain=gain):
        reset(pair)
        done = move_to(pair, planar_pose(3, 0, 0))
    assert done.success, done.message
    q_final = np.array(done.trajectory.points[-1].positions)
    moving = [(q, w) for q, w in commanded(pair, ARM.joint_names) if np.any(w)]
    settling = moving[-10:]
    assert len(settling) == 10
    for q, w in settling:
        np.testing.assert_allclose(w, gain * (q_final - q), rtol=1e-6, atol=1e-12)


def test_execution_that_does_not_settle_fails_after_execution_timeout(pair):
    """README: EXECUTION_FAILED "the arm did not settle at the target in time"; execution_timeout.

    Without feedback (tracking_gain 0) the arm cannot reach a goal tolerance of 1e-12 m: the
    move_to must answer EXECUTION_FAILED once the plan's duration plus execution_timeout has passed.
    """
    timeout, slack = 0.5, 1.5  # slack: a loaded machine's pauses (see test_faults.LOAD_PAUSE)
    with parameters(pair, tracking_gain=0.0, goal_position_tolerance=1e-12, execution_timeout=timeout):
        reset(pair)
        started = time.monotonic()
        response = move_to(pair, planar_pose(3, 0, 0))
        took = time.monotonic() - started
    duration = response.trajectory.points[-1].time_from_start
    duration = duration.sec + duration.nanosec * 1e-9
    assert not response.success and response.code == Code.EXECUTION_FAILED, response.message
    assert 'not at the target' in response.message
    assert duration + timeout <= took <= duration + timeout + slack, (took, duration)
    wait_for(lambda: not np.any(pair.commands.last().data), 2, 'no zero command after the failed execution')


def test_twists_are_ignored_while_a_move_to_executes(pair):
    """README, ~/move_to: hand commands during an execution are ignored (call ~/stop to abort).

    A twist streamed during the move until just before its end (still fresh at the end: a
    command_timeout of 5 s here) must not take over when it ends: the hand stays at the target.
    """
    reset(pair)
    target = planar_pose(3, 0, 0)
    duration = move_to(pair, target, execute=False).trajectory.points[-1].time_from_start
    duration = duration.sec + duration.nanosec * 1e-9
    with parameters(pair, command_timeout=5.0):
        client, future = start_move_to(pair, target)
        started = time.monotonic()  # after the real start: the end of streaming is before the end of the move
        stream(pair.twist_pub, twist(x=0.1), 30.0, until=lambda: future.done() or
               time.monotonic() > started + duration - 0.15)
        wait_for(future.done, 30, 'the move did not end')
        ended = time.monotonic()
        wait_for(lambda: pair.joint_states.timed()[1][-1] > ended + 0.3, 5, 'no joint_states')
    pair.node.destroy_client(client)
    assert future.result().success, future.result().message
    np.testing.assert_allclose(xzp(positions([pair.joint_states.last()], ARM.joint_names)[0]), [3, 0, 0], atol=1e-5)
    assert 'executing move_to: command ignored' in pair.rrl.output()


def test_service_introspection_off_metadata_contents(pair):
    """README: service_introspection; ~/move_to/_service_event carries off: nothing, metadata: the
    events without request and response, contents: with them."""
    events = pair.record(MoveTo.Event, '/rrl_node/move_to/_service_event', qos_profile_services_default)
    request = dict(target=planar_pose(3, 0, 0), execute=False)
    for state in ('off', 'metadata', 'contents'):
        with parameters(pair, service_introspection=state):
            assert move_to(pair, **request).success
            if state != 'off':  # events of one publisher arrive in order: the off call's would come first
                wait_for(lambda: len(events.snapshot()) >= 2, 5, f'no service events with {state}')
    got = events.snapshot()
    kinds = [e.info.event_type for e in got]
    served = [ServiceEventInfo.REQUEST_RECEIVED, ServiceEventInfo.RESPONSE_SENT]
    assert kinds == served * 2, kinds
    assert [(len(e.request), len(e.response)) for e in got] == [(0, 0), (0, 0), (1, 0), (0, 1)]
    assert got[2].request[0].target.position.x == 3.0


def test_every_parameter_is_documented_described_and_ranged(pair):
    """README: parameters "all documented in `config/rrl_node.yaml`, with descriptions and ranges
    in `ros2 param describe`"."""
    names = pair.call(ListParameters, '/rrl_node/list_parameters', ListParameters.Request()).result.names
    names = [n for n in names if n not in ('use_sim_time', 'start_type_description_service')]  # rclpy's own
    described = pair.call(DescribeParameters, '/rrl_node/describe_parameters',
                          DescribeParameters.Request(names=names)).descriptors
    assert len(names) > 25
    for d in described:
        assert d.description, d.name
        assert re.search(rf'^\s*#?\s*{d.name}:', PARAMS_FILE, re.M), f'{d.name} not in config/rrl_node.yaml'
        assert f'`{d.name}`' in README, f'{d.name} not in the README'
        if d.type in (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER):
            assert d.floating_point_range or d.integer_range, f'{d.name} has no range'
    # ...and the values the file documents are the node's defaults (this session sets only these two).
    documented = yaml.safe_load(PARAMS_FILE)['rrl_node']['ros__parameters']
    names = [n for n in documented if n not in ('arm_file', 'joint_state_timeout')]
    values = pair.call(GetParameters, '/rrl_node/get_parameters', GetParameters.Request(names=names)).values
    for name, value in zip(names, values):
        value = parameter_value_to_python(value)
        expected = float(documented[name]) if isinstance(value, float) else documented[name]  # PyYAML: '1.0e8'
        assert value == expected, name

# --- a mock arm commanded by this test ------------------------------------------------------------

def test_mock_arm_integrates_at_its_rate_and_stops_at_the_limits(tmp_path):
    """README, mock_arm_node: "integrates at `rate` (500 Hz), stops at the reach limits like hard stops"."""
    start = np.array([2.5, -2.5, 0.0, 0.0])  # 0.29 rad from joint 1's upper and joint 2's lower limit
    mock = NodeProcess('mock_arm_node', tmp_path, namespace='/stops', arm_file=ARM_FILE,
                       initial_positions=start.tolist(), command_timeout=0.3)
    client = RosClient('krpm_claims_stops')
    try:
        states = client.tap(JointState, '/stops/joint_states', reliable=False)  # every one of 500 Hz
        pub = client.node.create_publisher(Float64MultiArray, '/stops/velocity_controller/commands', 10)
        wait_for(lambda: pub.get_subscription_count() > 0 and states.take(), 30, 'no mock arm')
        states.clear()
        command = Float64MultiArray(data=[1.0, -1.0, 0.5, 0.0])
        end = time.monotonic() + 0.6
        while time.monotonic() < end:
            pub.publish(command)
            time.sleep(0.02)
            states.take()
        msgs = [m for m, *_ in states.messages]
        q = positions(msgs, ARM.joint_names)
        t = np.array([m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec for m in msgs]) * 1e-9  # ns: exact
        # the rate over the window: a step woken late is followed by a quick one (a fixed schedule),
        # so single intervals on a busy machine are not the rate
        assert (len(t) - 1) / (t[-1] - t[0]) == pytest.approx(500, rel=0.1)
        assert np.all(q >= ARM.lower) and np.all(q <= ARM.upper)
        assert q[-1, 0] == ARM.upper[0] and q[-1, 1] == ARM.lower[1]  # held at the stops...
        assert msgs[-1].velocity[0] == 0.0 and msgs[-1].velocity[1] == 0.0  # ...standing still
        moving = np.flatnonzero(np.diff(q[:, 2]) > 0)
        assert len(moving) > 100  # joint 3, away from its stops, kept moving at its command
        step = np.diff(q[:, 2])[moving] / np.diff(t)[moving]
        np.testing.assert_allclose(step[5:-5], 0.5, rtol=1e-6)
    finally:
        client.close()
        assert mock.stop() == 0, mock.output()


# --- the Panda -------------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def panda(tmp_path_factory):
    logs = tmp_path_factory.mktemp('panda_logs')
    mock = NodeProcess('mock_arm_node', logs, namespace='/panda', arm_file=PANDA_FILE, command_timeout=0.3)
    rrl = NodeProcess('rrl_node', logs, namespace='/panda', arm_file=PANDA_FILE)
    client = RosClient('krpm_claims_panda')
    client.rrl = rrl
    client.joint_states = client.record_sensor(JointState, '/panda/joint_states')
    client.joint_command = client.record(JointState, '/panda/rrl_node/joint_command')
    client.tapped = client.tap(JointState, '/panda/joint_states', reliable=False)
    client.commands = client.record(Float64MultiArray, '/panda/velocity_controller/commands')
    client.status = client.record(Status, '/panda/rrl_node/status')
    client.twist_pub = client.node.create_publisher(TwistStamped, '/panda/rrl_node/twist_cmd', 10)
    client.pose_pub = client.node.create_publisher(PoseStamped, '/panda/rrl_node/pose_cmd', 10)
    try:
        # this client's joint_states subscription may match after rrl_node's: its first message waited for too
        wait_for(lambda: client.status.last() is not None and client.status.last().code == Code.OK
                 and client.joint_states.last() is not None, 30,
                 lambda: f'panda nodes did not come up:\n{rrl.output()}\n{mock.output()}')
        yield client
    finally:
        client.close()
        assert (rrl.stop(), mock.stop()) == (0, 0), (rrl.output(), mock.output())


def test_panda_follows_a_spatial_twist(panda):
    """README: spatial chains (a 7-joint Panda) share one code path: all six twist components are followed,
    J w = v at the joint angles of each command."""
    v = np.array([0.05, -0.03, 0.04, 0.1, -0.2, 0.15])
    msg = TwistStamped()
    msg.header.frame_id = PANDA.base_frame
    (msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z,
     msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z) = v
    with parameters(panda, node='/panda/rrl_node', acceleration_limits=[np.inf] * PANDA.n):  # no ramp from rest
        reset(panda, PANDA.default_positions, node='/panda')
        stream(panda.twist_pub, msg, 0.5)
        # Taken before the limits are put back: a restore slower than command_timeout (a busy machine) would
        # let the stale twist ramp down within them, rates that are not eq. 8's for v
        moving = [(q, w) for q, w in commanded(panda, PANDA.joint_names) if np.any(w)]
    assert len(moving) > 10
    for q, w in moving:
        np.testing.assert_allclose(jacobian(PANDA, q) @ w, v, atol=1e-9)


def test_panda_servos_to_a_pose(panda):
    """README: ~/pose_cmd on a spatial arm: the hand reaches a target 7 cm and 0.3 rad away."""
    reset(panda, PANDA.default_positions, node='/panda')
    hand = forward_kinematics(PANDA, PANDA.default_positions)
    axis = np.array([1.0, 2.0, -1.0]) / np.sqrt(6)
    angle = 0.3
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    turn = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K  # Rodrigues, about the base axes
    target = (hand.position + [0.05, 0.03, -0.04], turn @ hand.rotation)
    servo_to(panda, pose_cmd(target, PANDA.base_frame), 20.0)
    reached = forward_kinematics(PANDA, positions([panda.joint_states.last()], PANDA.joint_names)[0])
    assert np.linalg.norm(reached.position - target[0]) < 2e-6  # goal_position_tolerance 1e-6
    cos_angle = (np.trace(target[1].T @ reached.rotation) - 1) / 2
    assert np.arccos(min(cos_angle, 1.0)) < 1e-5  # goal_orientation_tolerance 1e-6 (arccos loses digits)
