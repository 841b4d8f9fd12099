"""acceleration_limits and the ~/move_to action, on the running nodes (rrl_node and an arm, paper's arm).

Rates are read from ~/joint_command (stamped with the joint_states they came from), the arm from
joint_states; the action is driven by an rclpy ActionClient in this process, as `ros2 action
send_goal` would.  Each test runs on both arms: the kinematic mock, which integrates every command
exactly, and the physics-simulated one (sim_arm_node: a velocity servo with inertia and hard stops).
"""

import threading
import time

import numpy as np
import pytest
from conftest import CONFIG, deg
from ros_support import (arm_and_rrl_node, more_joint_states, move_to, parameters, positions, stamp_key, stamps,
                         start_move_to, stream, twist, wait_for)

from action_msgs.msg import GoalStatus  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.action import MoveTo as MoveToAction
from krpm_interfaces.msg import Status
from krpm_interfaces.srv import ResetJoints
from ruckig import ControlInterface, InputParameter, Result, Ruckig, Synchronization, Trajectory
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import forward_kinematics, planar_pose, task_vector
from krpm_ros.core.parameters import SIM_ARM_NODE
from krpm_ros.core.status import Code
from krpm_ros.nodes.conversions import pose_to_msg

ARM_FILE = str(CONFIG / 'krpm4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)
NEAR_LIMIT = deg(34, -42, 31, 135)  # on the way of INTO_LIMIT, joint 4 25 deg from its upper limit
INTO_LIMIT = dict(x=-0.06, z=0.29, pitch=1.0)  # presses joint 4 against its upper limit (planar dX, dZ, dP)
TARGET = planar_pose(3.0, 0.0, 0.0)  # Figure 4's: a move of about 2.5 s
RATE = 100.0  # rrl_node's default
CHATTER_LIMIT = 1.0  # sign changes per second of a joint's rate near its reach limit
STEP_SLACK = 1e-9
HARD_STOP_GIVE = {'mock_arm_node': 1e-7, 'sim_arm_node': 0.05}  # deg a joint may be past its reach limit


@pytest.fixture(scope='module', params=['mock_arm_node', 'sim_arm_node'])
def pair(tmp_path_factory, request):
    with arm_and_rrl_node(tmp_path_factory.mktemp('acceleration_logs'), ARM_FILE,
                          mock_params={'initial_positions': START.tolist()},
                          rrl_params={'joint_state_timeout': 1.0}, arm_node=request.param) as client:
        client.arm_node = request.param
        # Deep: every command is judged against the one before, and a loaded machine delays this reader.
        client.joint_command = client.record(JointState, '/rrl_node/joint_command', qos=1000)
        client.tapped = client.tap(JointState, '/joint_states', reliable=False)
        client.twist_pub = client.node.create_publisher(type(twist()), '/rrl_node/twist_cmd', 10)
        client.action = client.action_client(MoveToAction, '/rrl_node/move_to')
        assert client.action.wait_for_server(15), 'no /rrl_node/move_to action'
        yield client


def reset(ros, q=START):
    """Stop, wait for the ramp to end, put the arm at q (at rest), forget what was recorded."""
    ros.call(Trigger, '/rrl_node/stop', Trigger.Request())
    wait_for(lambda: not np.any(ros.joint_command.last().velocity), 5, 'the arm did not stop')
    assert ros.call(ResetJoints, f'/{ros.arm_node}/reset', ResetJoints.Request(positions=list(q))).success
    for recorder in (ros.joint_states, ros.joint_command, ros.tapped):
        recorder.clear()
    ros.tapped.take()
    wait_for(lambda: ros.joint_command.last() is not None, 5, 'no commands')


def commanded(ros):
    """(k, n) joint angles, (k, n) rates and (k,) stamps, s, of the commands so far (each command with the
    joint_states it was computed from: its stamp is theirs)."""
    ros.tapped.take()
    states = {stamp_key(m): m for m, *_ in ros.tapped.messages}
    commands = [c for c in ros.joint_command.snapshot() if stamp_key(c) in states]
    q = positions([states[stamp_key(c)] for c in commands], ARM.joint_names)
    return q, np.array([c.velocity for c in commands]), stamps(commands)


def steps(ros):
    """|change of each rate| / (acceleration limit / rate) from one command to the next, (k, n), of the commands
    recorded (0 where two commands are not one tick apart by their stamps, at most 1.5 periods:
    ~/joint_command keeps 10 messages for a reliable reader, and a reader this loaded machine pauses for
    longer than 10 ticks loses some), and the number of changes left out because the later command stops
    its joint on the reach limit within a period.

    That one-period bound is the last line of ReachLimit: a joint that came nearer its limit than the
    last command allowed for (a late tick: the drive held that command longer), or past it, stops on it at
    once, and the reach limit comes before the acceleration limit (README, Reach limits are hard)."""
    q, rates, times = commanded(ros)
    change = np.abs(np.diff(rates, axis=0)) / (ARM.acceleration_limits / RATE)
    change[np.diff(times) > 1.5 / RATE] = 0.0
    # (a joint at or past its limit, as the simulated arm's soft stops let it be, is held: rate 0)
    onto_limit = (np.isclose(rates, np.maximum((ARM.upper - q) * RATE, 0.0), rtol=0.0, atol=1e-9)
                  | np.isclose(rates, np.minimum((ARM.lower - q) * RATE, 0.0), rtol=0.0, atol=1e-9))[1:]
    onto_limit &= change > 1.0
    change[onto_limit] = 0.0
    return change, int(onto_limit.sum())


def at_rest_for(ros, seconds):
    """Whether the commands recorded end in zeros over `seconds`, by their stamps."""
    commands = ros.joint_command.snapshot()
    moving = [k for k, c in enumerate(commands) if np.any(c.velocity)]
    if not moving or moving[-1] == len(commands) - 1:
        return False
    times = stamps(commands)
    return times[-1] - times[moving[-1]] >= seconds


def stopping_distance(w0):
    """Per joint, rad: how far ruckig's time-optimal, phase-synchronised stop within the limits goes from w0."""
    n = len(w0)
    inp = InputParameter(n)
    inp.control_interface, inp.synchronization = ControlInterface.Velocity, Synchronization.Phase
    inp.current_velocity, inp.target_velocity = list(w0), [0.0] * n
    inp.max_velocity, inp.max_jerk, inp.max_acceleration = [np.inf] * n, [np.inf] * n, list(ARM.acceleration_limits)
    trajectory = Trajectory(n)
    assert Ruckig(n).calculate(inp, trajectory) == Result.Working
    return np.abs(trajectory.at_time(trajectory.duration)[0]), trajectory.duration


def test_a_halt_from_full_speed_keeps_the_limits_and_ends_within_the_stopping_distance(pair):
    with parameters(pair, max_angular_speed=5.0):  # the hand turns: the joints at their velocity limits
        reset(pair)
        stream(pair.twist_pub, twist(pitch=5.0), 1.0)
        pair.call(Trigger, '/rrl_node/stop', Trigger.Request())
        wait_for(lambda: not np.any(pair.joint_command.last().velocity), 5, 'the arm did not stop')
    q, rates, t = commanded(pair)
    change, onto_limit = steps(pair)
    worst = change.max()
    full = np.flatnonzero(np.abs(rates).max(axis=1) >= ARM.velocity_limits.max() * (1 - 1e-9))
    assert len(full) > 10, 'never at full speed'
    last = full[-1]  # the last command at full speed: the ramp starts after it
    stop = last + np.flatnonzero(~rates[last:].any(axis=1))[0]
    predicted, duration = stopping_distance(rates[last])
    arm = positions(pair.joint_states.snapshot(), ARM.joint_names)
    travelled = np.abs(arm[-1] - q[last])
    # The arm applies each command until the next: w0 for a period more than the ramp assumes, and each
    # command of the halt for as long as the next comes late (a loaded machine pauses processes), at most w0.
    # The simulated arm's velocity servos lag the commands by 1 / velocity_gain: each joint goes on about
    # w0 * lag further; and the joints push each other through the mass matrix as they brake (each servo's
    # gain is scaled by its own inertia only): up to a tenth of the largest joint's stop on the others.
    late = np.maximum(np.diff(t[last:stop + 1]) - 1 / RATE, 0.0).sum()
    simulated = pair.arm_node == 'sim_arm_node'
    lag = 1.0 / SIM_ARM_NODE['velocity_gain'].default if simulated else 0.0
    margin = np.abs(rates[last]) * (1 / RATE + late + lag) + (0.1 * predicted.max() if simulated else 0.0)
    print(f'largest step / (limit / rate) {worst:.6f} ({onto_limit} onto a reach limit); travelled {np.degrees(travelled).round(3)} deg after the '
          f'last full-speed command, ruckig predicts {np.degrees(predicted).round(3)} deg in {duration:.3f} s '
          f'(+ a period, the commands\' lateness {late:.3f} s and the drive\'s lag {lag:.3f} s: '
          f'{np.degrees(margin).round(3)})')
    assert worst <= 1 + STEP_SLACK
    assert np.all(travelled <= predicted + margin + 1e-6)
    assert np.all(travelled >= 0.5 * predicted)  # it ramped: a step to zero would travel one period's worth


@pytest.mark.parametrize('algorithm', ['none', 'tolerance', 'tolerance_release', 'graded'])
def test_a_twist_into_a_reach_limit_does_not_chatter(pair, algorithm):
    with parameters(pair, algorithm=algorithm):
        reset(pair, NEAR_LIMIT)
        stream(pair.twist_pub, twist(**INTO_LIMIT), 3.0)
    q, rates, t = commanded(pair)
    near = np.minimum(q - ARM.lower, ARM.upper - q) < np.radians(10)
    flips = ((np.sign(rates[1:]) * np.sign(rates[:-1]) < 0) & near[1:]).sum(axis=0)
    seconds = near.sum(axis=0) / RATE
    per_second = flips / np.maximum(seconds, 1 / RATE)
    change, onto_limit = steps(pair)
    arm = positions(pair.joint_states.snapshot(), ARM.joint_names)
    print(f'{algorithm}: near a limit for {seconds.round(2)} s, sign changes of the rates there {flips}: '
          f'{per_second.round(2)} per s; largest step / (limit / rate) {change.max():.6f} (and {onto_limit} '
          f'onto the limit after a late tick)')
    assert seconds.max() > 1.0, 'the twist did not press a joint against its limit'
    assert per_second.max() <= CHATTER_LIMIT and change.max() <= 1 + STEP_SLACK
    # The simulated arm's hard stops are MuJoCo's joint limits, soft constraints: its joint, still moving
    # as its velocity servo lags, presses into them by hundredths of a degree (measured: 0.0025 to 0.014).
    # The drive holds each command until the next: a command onto the limit that the next one follows late
    # (a loaded machine pauses rrl_node) carries its joint on past it by its rate toward it times the lateness.
    toward = np.where(ARM.upper - q < np.radians(1), np.maximum(rates, 0.0), 0.0) \
        + np.where(q - ARM.lower < np.radians(1), np.maximum(-rates, 0.0), 0.0)
    carried = np.degrees((toward[:-1] * np.maximum(np.diff(t) - 1 / RATE, 0.0)[:, None]).max(initial=0.0))
    past = np.degrees(np.maximum(ARM.lower - arm, arm - ARM.upper).max())
    allowed = HARD_STOP_GIVE[pair.arm_node] + carried
    assert past <= allowed, f'a joint passed its reach limit by {past:.6f} deg (late ticks carry {carried:.6f})'


def send(ros, target=TARGET, steps_=80, execute=True, times=None, **fields):
    """Send a move_to goal; (goal handle, feedback list) once the server has answered it.  `times`, a list:
    the arrival time of each feedback (monotonic, s) is appended to it."""
    feedback = []

    def heard(msg):
        feedback.append(msg.feedback)
        if times is not None:
            times.append(time.monotonic())
    goal = MoveToAction.Goal(target=pose_to_msg(*target), steps=steps_, algorithm='graded', execute=execute,
                             **fields)
    future = ros.action.send_goal_async(goal, feedback_callback=heard)
    wait_for(future.done, 15, lambda: f'the goal was not answered (action server ready: '
             f'{ros.action.server_is_ready()}, this client spinning: {ros.thread.is_alive()}); rrl_node said:\n'
             + '\n'.join(ros.rrl.output().splitlines()[-10:]))
    return future.result(), feedback


def result_of(handle, timeout=30):
    """The (status, result) of an accepted goal."""
    done = threading.Event()
    future = handle.get_result_async()
    future.add_done_callback(lambda _: done.set())
    assert done.wait(timeout), 'no result'
    return future.result().status, future.result().result


def test_with_jerk_limits_a_twist_starts_from_rest_and_stops_in_small_steps(pair):
    """jerk_limits set live (as integers, as people type them) shape the running node's ramps: from rest the
    rates grow as j tau^2 / 2, tau the time along ruckig's profile, and come back to rest as slowly.

    The exact limit (ruckig's profile, second differences against j) is core/test_jerk.py's, where the ticks'
    times are known; here a tick's time is not (the commands carry the stamps of the joint_states they
    came from, and the profile runs in the node's own time), and on a loaded machine the difference, times
    an acceleration of up to 15.7 rad/s^2, is as large as the jerk's share.  So this judges what no timing
    explains away: the first and the last three moving commands.  Jerk-limited they are at most
    j (7 T)^2 / 2 = 0.1 rad/s (0.018 at 100 Hz on time, 0.1 with every tick more than twice as long);
    at the acceleration limit alone, 0.16 after one tick and up to 0.47 after three."""
    jerk = 40.0  # rad/s^3
    with parameters(pair, jerk_limits=[40, 40, 40, 40]):
        reset(pair)
        pair.status.clear()
        stream(pair.twist_pub, twist(x=0.4), 1.0)
        # At rest for longer than command_timeout: a zero in the middle (the twists stalled on a loaded
        # machine, the arm stopped and went on) is not the end; then the commands, before the old limits
        # come back.
        wait_for(lambda: at_rest_for(pair, 0.3), 10, 'the arm did not stop')
        commands = pair.joint_command.snapshot()
    said = sorted({Code(s.code).name for s in pair.status.snapshot()})
    rates = np.abs([c.velocity for c in commands]).max(axis=1)
    moving = np.flatnonzero(rates > 0.0)
    first, last = rates[moving[:3]], rates[moving[-3:]]
    bound = jerk * (7 / RATE) ** 2 / 2
    print(f'the first three moving commands {first.round(4)} rad/s, the last three {last.round(4)}, at most '
          f'{bound:.3f}; the fastest {rates.max():.3f}; ~/status said {said}')
    assert rates.max() > 0.2, 'the twist did not get the arm going'
    assert first.max() <= bound and last.max() <= bound, f'~/status said {said}'


def test_the_move_to_action_reaches_the_target_with_feedback(pair):
    reset(pair)
    handle, feedback = send(pair)
    assert handle.accepted
    status, result = result_of(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success and result.code == Code.OK, result.message
    assert result.position_error <= 1e-6 and result.orientation_error <= 1e-6
    assert len(result.trajectory.points) == 81 + result.nr_iterations and len(result.hand_path) > 80
    progress = [f.progress for f in feedback]
    print(f'{len(feedback)} feedback messages, progress {progress[0]:.2f} .. {progress[-1]:.2f}, hand error '
          f'{feedback[0].position_error:.3f} .. {feedback[-1].position_error:.2g} m')
    assert len(feedback) >= 10 and np.all(np.diff(progress) >= 0) and progress[-1] == 1.0
    assert feedback[0].position_error > 0.5 > 0.01 > feedback[-1].position_error


def test_the_feedback_comes_at_status_rate(pair):
    # README: feedback at `status_rate` (set as people type it: 20)
    reset(pair)
    times = []
    with parameters(pair, status_rate=20):
        handle, feedback = send(pair, times=times)
        status, result = result_of(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    spacing = np.median(np.diff(times))
    print(f'{len(times)} feedback messages, {spacing * 1e3:.1f} ms apart (median)')
    assert len(times) >= 20 and spacing == pytest.approx(0.05, abs=0.01)


def test_the_feedback_gives_the_hands_distance_and_rotation_from_the_target_and_the_loops_code(pair):
    # Figure 4's move with the hand also to turn 20 deg: the plan is a straight line in (X, Z, pitch), so
    # while the arm follows it the rotation left is the distance left times 20 deg over the distance at the
    # start; the code is the loop's (the move starts within the limits: OK or a limit it keeps)
    reset(pair)
    turn = np.radians(20.0)
    start = task_vector(ARM, forward_kinematics(ARM, START))
    distance = np.linalg.norm(start[:2] - [3.0, 0.0])
    handle, feedback = send(pair, target=planar_pose(3.0, 0.0, turn))
    status, result = result_of(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.message
    # while it follows the line: near the end, as the plan slows, the simulated arm's lag is a larger share of
    # what is left (a loaded machine: 10.7% off at a tenth of the way)
    under_way = [f for f in feedback if f.position_error > 0.25 * distance]
    ratio = np.array([f.orientation_error / f.position_error for f in under_way])
    print(f'rotation over distance left {ratio.min():.4f} .. {ratio.max():.4f} rad/m (the line: '
          f'{turn / distance:.4f}); codes {sorted({Code(f.code).name for f in feedback})}')
    assert len(under_way) >= 5
    np.testing.assert_allclose(ratio, turn / distance, rtol=0.1)  # the simulated arm lags the plan by up to 6%
    assert {f.code for f in feedback} <= {Code.OK, Code.VELOCITY_LIMITED, Code.JOINT_BOUND}
    assert feedback[-1].orientation_error < 1e-3 and feedback[-1].code == Code.OK


@pytest.mark.parametrize('fields, code, words', [
    (dict(steps_=0), Code.INVALID_REQUEST, 'steps must be 1..'),
    (dict(target=planar_pose(5.0, 0.0, 0.0)), Code.OUT_OF_REACH, 'out of reach')])
def test_a_goal_that_fails_is_aborted_with_the_code_and_words(pair, fields, code, words):
    # README: "ABORTED otherwise (the code and message say why)"; nothing moves
    reset(pair)
    handle, _ = send(pair, **fields)
    assert handle.accepted
    status, result = result_of(handle)
    assert status == GoalStatus.STATUS_ABORTED and not result.success, result.message
    assert result.code == code and words in result.message, result.message
    more_joint_states(pair, 50)
    assert np.abs(positions(pair.joint_states.snapshot()[-50:], ARM.joint_names) - START).max() < 1e-6


def test_a_joint_goal_through_the_action_ends_on_its_joint_angles(pair):
    reset(pair)
    goal = START + deg(20, -30, 25, 10)
    names = ['joint4', 'joint1', 'joint2', 'joint3']  # any order: matched by name
    handle, feedback = send(pair, steps_=20, joint_names=names,
                            joint_positions=[goal[ARM.joint_names.index(name)] for name in names])
    assert handle.accepted
    status, result = result_of(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success and result.code == Code.OK, result.message
    assert len(result.trajectory.points) == 21 and feedback, 'the plan has its s + 1 points, and feedback came'
    np.testing.assert_allclose(positions([pair.joint_states.last()], ARM.joint_names)[0], goal, atol=1e-5)


def test_while_the_service_executes_a_plan_only_goal_is_served_and_an_executing_one_rejected(pair):
    """README: "a goal with `execute: true` while a move_to of the service executes" is rejected; "a plan-only
    goal (`execute: false`) is served then, as a plan-only service call is"."""
    reset(pair)
    client, future = start_move_to(pair, TARGET)
    try:
        executing, _ = send(pair)
        planning, _ = send(pair, execute=False)
        assert not executing.accepted and planning.accepted, (
            f'the service move_to answered {future.done() and future.result().message!r}; '
            f'the executing goal {executing.accepted and result_of(executing)[1].message!r}')
        status, result = result_of(planning)
        assert status == GoalStatus.STATUS_SUCCEEDED and result.success and len(result.trajectory.points) > 1
        assert pair.status.last().mode == Status.MODE_TRAJECTORY  # the service's move_to still runs
        wait_for(future.done, 30, 'the service move_to did not end')
        assert future.result().success, future.result().message
    finally:
        pair.node.destroy_client(client)


def test_a_second_goal_is_rejected_and_cancel_ramps_the_arm_down(pair):
    reset(pair)
    handle, _ = send(pair)
    assert handle.accepted
    wait_for(lambda: pair.status.last().mode == Status.MODE_TRAJECTORY, 15, 'the move did not start')
    second, _ = send(pair)
    busy = move_to(pair, TARGET)
    assert not second.accepted and busy.code == Code.BUSY  # one goal at a time, the service says BUSY
    wait_for(lambda: np.abs(pair.joint_command.last().velocity).max() > 0.5, 10, 'the arm did not speed up')
    pair.joint_command.clear()
    cancel = handle.cancel_goal_async()
    wait_for(cancel.done, 10, 'the cancel was not answered')
    status, result = result_of(handle)
    assert status == GoalStatus.STATUS_CANCELED and result.code == Code.ABORTED, result.message
    assert result.message == 'canceled (move_to action)'
    wait_for(lambda: not np.any(pair.joint_command.last().velocity), 5, 'the arm did not stop')
    rates = np.array([m.velocity for m in pair.joint_command.snapshot()])
    stopped = np.flatnonzero(~rates.any(axis=1))[0]
    change, onto_limit = steps(pair)
    print(f'cancel: the rates ramped to zero over {stopped} commands; largest step / (limit / rate) '
          f'{change.max():.6f} ({onto_limit} onto a reach limit)')
    assert stopped >= 3 and change.max() <= 1 + STEP_SLACK
    handle, _ = send(pair, execute=False)  # free again
    assert handle.accepted and result_of(handle)[0] == GoalStatus.STATUS_SUCCEEDED
