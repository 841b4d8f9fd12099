"""joint_trajectory_controller/follow_joint_trajectory on mock_arm_node and sim_arm_node, driven by a client that
behaves like MoveIt's trajectory execution (moveit_simple_controller_manager's FollowJointTrajectory handle:
sends a goal, takes a rejection as a failure, reads the status and the result's error_code), and judged by
what ros2_controllers' JointTrajectoryController documents: goals it would not take are rejected, a goal
ends SUCCESSFUL within its goal tolerances, PATH_TOLERANCE_VIOLATED or GOAL_TOLERANCE_VIOLATED otherwise, a
cancel holds the arm (CANCELED, error_code 0), a newer goal or a topic trajectory preempts (INVALID_GOAL).
"""

import shlex
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import CONFIG, deg
from ros_support import NodeProcess, RosClient, more_joint_states, parameters, positions, stream, wait_for

from action_msgs.msg import GoalStatus  # noqa: E402 (ros_support sets the environment)
from builtin_interfaces.msg import Duration
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTolerance
from krpm_interfaces.srv import ResetJoints
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from krpm_ros.core.arm_file import load_arm

README = Path(__file__).resolve().parents[2] / 'README.md'
ARM_FILE = str(CONFIG / 'krpm4.yaml')
ARM = load_arm(ARM_FILE)
NAMES = list(ARM.joint_names)
START = deg(90, 0, -90, 0)
END = deg(80, 10, -80, 10)
Result = FollowJointTrajectory.Result
SETTLED = {'mock_arm_node': 1e-9, 'sim_arm_node': 0.01}  # rad: how close each arm is at the end of a goal


@pytest.fixture(scope='module', params=['mock_arm_node', 'sim_arm_node'])
def arm(tmp_path_factory, request):
    node = NodeProcess(request.param, tmp_path_factory.mktemp('follow_logs'), arm_file=ARM_FILE,
                       initial_positions=START.tolist())
    client = RosClient()
    client.arm_node, client.process = request.param, node
    client.joint_states = client.record(JointState, '/joint_states')  # as a default rclpy user: reliable, depth 10
    client.action = client.action_client(FollowJointTrajectory, '/joint_trajectory_controller/follow_joint_trajectory')
    client.topic = client.node.create_publisher(JointTrajectory, '/joint_trajectory_controller/joint_trajectory', 10)
    try:
        assert client.action.wait_for_server(30), f'no follow_joint_trajectory action:\n{node.output()}'
        wait_for(lambda: client.joint_states.last() is not None, 30, 'no joint_states')
        yield client
    finally:
        client.close()
        assert node.stop() == 0, node.output()


def now_at(arm):
    """The arm's joint angles, rad, from the latest joint_states."""
    return positions([arm.joint_states.last()], NAMES)[0]


def trajectory(points, names=NAMES):
    """A JointTrajectory of (time_from_start s, positions) points, velocities zero at the last."""
    msg = JointTrajectory(joint_names=list(names))
    for i, (t, q) in enumerate(points):
        sec = int(t)
        msg.points.append(JointTrajectoryPoint(
            positions=[float(v) for v in q], velocities=[0.0] * len(q) if i == len(points) - 1 else [],
            time_from_start=Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)))))
    return msg


def tolerances(value, position=0.0, velocity=0.0):
    return [JointTolerance(name=name, position=position if value is None else value, velocity=velocity)
            for name in NAMES]


class Execution:
    """One goal sent as MoveIt's trajectory execution sends it: accepted or rejected, feedback, the end."""

    def __init__(self, arm, goal):
        self.feedback = []
        self.ended = threading.Event()
        sent = arm.action.send_goal_async(goal, feedback_callback=lambda msg: self.feedback.append(msg.feedback))
        wait_for(sent.done, 15, 'the goal was not answered')
        self.handle = sent.result()
        if self.handle.accepted:
            self.result_future = self.handle.get_result_async()
            self.result_future.add_done_callback(lambda _: self.ended.set())

    def result(self, timeout=30):
        """(status, error_code, error_string) once it ends."""
        assert self.ended.wait(timeout), 'no result'
        answer = self.result_future.result()
        return answer.status, answer.result.error_code, answer.result.error_string


def goal(points, **fields):
    return FollowJointTrajectory.Goal(trajectory=trajectory(points), **fields)


def back_to_start(arm):
    """A goal to START, ended SUCCESSFUL."""
    status = Execution(arm, goal([(0.5, START)], goal_tolerance=tolerances(0.01),
                                 goal_time_tolerance=Duration(sec=2))).result()
    assert status[:2] == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL), status


def test_a_goal_is_followed_to_its_end_with_feedback_and_succeeds(arm):
    back_to_start(arm)
    middle = (START + END) / 2
    run = Execution(arm, goal([(0.5, middle), (1.0, END)], goal_tolerance=tolerances(SETTLED[arm.arm_node]),
                              goal_time_tolerance=Duration(sec=2)))
    assert run.handle.accepted
    assert run.result() == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL, 'Goal successfully reached!')
    wait_for(lambda: np.abs(now_at(arm) - END).max() <= SETTLED[arm.arm_node], 5,
             lambda: f'not at the end: {now_at(arm) - END}')
    # feedback at action_monitor_rate (20 Hz) over the 1 s goal, every joint's desired, actual and error
    assert len(run.feedback) >= 10, len(run.feedback)
    spacing = np.diff([f.header.stamp.sec + 1e-9 * f.header.stamp.nanosec for f in run.feedback])
    assert np.all(spacing > 0), 'a feedback repeated the one before'  # one per step of the loop, at most
    assert np.median(spacing) == pytest.approx(1 / 20, abs=0.004)  # stamped with the arm's step: 2 ms apart
    for feedback in run.feedback:
        assert list(feedback.joint_names) == NAMES
        np.testing.assert_allclose(np.subtract(feedback.desired.positions, feedback.actual.positions),
                                   feedback.error.positions, atol=1e-12)
    desired = np.array([f.desired.positions for f in run.feedback])
    assert np.all((desired >= np.minimum(START, END) - 1e-9) & (desired <= np.maximum(START, END) + 1e-9))


# What the controller refuses (and the node: times and positions not finite), in its words
REFUSED = [
    (lambda g: g.trajectory.joint_names.pop(), "Joints on incoming trajectory don't match the controller joints."),
    (lambda g: g.trajectory.joint_names.__setitem__(0, 'elbow'), "Incoming joint elbow doesn't match"),
    (lambda g: g.trajectory.points.clear(), 'Empty trajectory received.'),
    (lambda g: setattr(g.trajectory.points[1], 'time_from_start', Duration(sec=0, nanosec=500000000)),
     'Time between points 0 and 1 is not strictly increasing'),
    (lambda g: g.trajectory.points[0].positions.pop(), 'Mismatch between joint_names size (4) and positions (3)'),
    (lambda g: setattr(g.trajectory.points[1], 'velocities', [0.1, 0.0, 0.0, 0.0]),
     'Velocity of last trajectory point of joint joint1 is not zero'),
    (lambda g: setattr(g.trajectory.header, 'stamp', type(g.trajectory.header.stamp)(sec=1)),
     'Received trajectory with non-zero start time (1.000000) that ends in the past'),
    (lambda g: setattr(g.trajectory.points[0], 'effort', [1.0] * 4), "only supported for controllers using the "
     "'effort' command interface"),
    (lambda g: g.trajectory.points[0].positions.__setitem__(1, float('nan')), 'every time and position finite'),
]


@pytest.mark.parametrize('change, words', REFUSED)
def test_a_goal_the_controller_would_not_take_is_rejected_saying_why(arm, change, words):
    bad = goal([(0.5, START), (1.0, END)])
    change(bad)
    run = Execution(arm, bad)
    assert not run.handle.accepted
    wait_for(lambda: words in arm.process.output(), 10, lambda: f'the log does not say {words!r}')


@pytest.mark.parametrize('change, words', REFUSED)
def test_a_trajectory_the_controller_would_not_take_is_dropped_from_the_topic_saying_why(arm, change, words):
    # README: "The topic drops the same ones", in the same words (logged once per 2 s: sent until it is said),
    # and the arm stays at the start (within back_to_start's goal tolerance), far from the bad one's end
    if arm.arm_node != 'mock_arm_node':
        pytest.skip("on one arm node: both take the topic in arm_node.py's ArmNode")
    back_to_start(arm)
    bad = goal([(0.5, START), (1.0, END)])
    change(bad)
    logged = len(arm.process.output())

    def said():
        new = arm.process.output()[logged:].splitlines()
        return any('trajectory ignored:' in line and words in line for line in new)
    stream(arm.topic, bad.trajectory, 10.0, until=said)
    assert said(), arm.process.output()[logged:]
    seen = more_joint_states(arm, 20)
    assert np.abs(positions(arm.joint_states.snapshot()[seen:], NAMES) - START).max() < 0.01


def test_a_trajectory_into_a_hard_stop_violates_the_path_tolerance_and_the_arm_holds(arm):
    back_to_start(arm)
    beyond = START.copy()
    beyond[3] = ARM.upper[3] + 0.3  # past joint 4's reach limit: the arm stops at it
    run = Execution(arm, goal([(1.5, beyond)], path_tolerance=tolerances(0.05)))
    assert run.result() == (GoalStatus.STATUS_ABORTED, Result.PATH_TOLERANCE_VIOLATED,
                            'Aborted due to path tolerance violation')
    held = now_at(arm)
    assert held[3] <= ARM.upper[3] + SETTLED[arm.arm_node] + 0.01
    wait_for(lambda: len(arm.joint_states.snapshot()) > 0, 1, 'no joint_states')
    arm.joint_states.clear()
    wait_for(lambda: len(arm.joint_states.snapshot()) >= 100, 10, 'joint_states stopped')
    later = positions(arm.joint_states.snapshot(), NAMES)
    assert np.abs(later - later[-1]).max() <= 0.01 and np.abs(later[-1] - held).max() <= 0.02


def test_goal_tolerances_not_met_in_goal_time_abort_the_goal(arm):
    back_to_start(arm)
    beyond = START.copy()
    beyond[3] = ARM.upper[3] + 0.3
    run = Execution(arm, goal([(0.5, beyond)], goal_tolerance=tolerances(0.01),
                              goal_time_tolerance=Duration(sec=0, nanosec=300000000)))
    status, code, words = run.result()
    assert (status, code) == (GoalStatus.STATUS_ABORTED, Result.GOAL_TOLERANCE_VIOLATED)
    assert words.startswith('Aborted due to goal_time_tolerance exceeding by ') and words.endswith(' seconds')
    assert 0.3 < float(words.split()[-2]) < 0.5, words


def test_a_cancel_holds_the_arm_where_it_is(arm):
    back_to_start(arm)
    run = Execution(arm, goal([(3.0, END)]))
    wait_for(lambda: np.abs(now_at(arm) - START).max() > 0.02, 10, 'the arm did not move')
    cancel = run.handle.cancel_goal_async()
    wait_for(cancel.done, 10, 'the cancel was not answered')
    assert run.result() == (GoalStatus.STATUS_CANCELED, Result.SUCCESSFUL, '')
    held = now_at(arm)
    arm.joint_states.clear()
    wait_for(lambda: len(arm.joint_states.snapshot()) >= 200, 10, 'joint_states stopped')
    later = positions(arm.joint_states.snapshot(), NAMES)
    assert np.abs(later[-1] - END).max() > 0.05, 'it went on to the end'
    assert np.abs(later - held).max() <= 0.01


def test_a_newer_goal_or_a_topic_trajectory_preempts_the_running_goal(arm):
    back_to_start(arm)
    first = Execution(arm, goal([(3.0, END)]))
    second = Execution(arm, goal([(1.0, START)]))
    assert first.result() == (GoalStatus.STATUS_ABORTED, Result.INVALID_GOAL,
                              'Current goal preempted by new incoming action.')
    assert second.result()[:2] == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL)
    third = Execution(arm, goal([(3.0, END)]))
    wait_for(lambda: third.feedback, 10, 'no feedback')
    arm.topic.publish(trajectory([(1.0, START)]))
    assert third.result() == (GoalStatus.STATUS_ABORTED, Result.INVALID_GOAL,
                              'Current goal preempted by a trajectory on the topic.')
    wait_for(lambda: np.abs(now_at(arm) - START).max() <= SETTLED[arm.arm_node] + 0.01, 10,
             'the topic trajectory did not take the arm back')


@pytest.mark.parametrize('by', ['a velocity command', 'a position command', '~/reset'])
def test_a_velocity_or_position_command_or_a_reset_preempts_the_running_goal(arm, by):
    # README: "a velocity or position command or `~/reset` preempts the running goal: ABORTED, INVALID_GOAL"
    back_to_start(arm)
    run = Execution(arm, goal([(3.0, END)]))
    wait_for(lambda: run.feedback, 10, 'no feedback')
    if by == '~/reset':
        request = ResetJoints.Request(positions=START.tolist())
        assert arm.call(ResetJoints, f'/{arm.arm_node}/reset', request).success
    else:
        interface = 'velocity' if by == 'a velocity command' else 'position'
        commands = arm.node.create_publisher(Float64MultiArray, f'/{interface}_controller/commands', 10)
        wait_for(lambda: commands.get_subscription_count() > 0, 10, f'{interface} commands not subscribed')
        commands.publish(Float64MultiArray(data=[0.0] * len(NAMES) if interface == 'velocity' else
                                           now_at(arm).tolist()))
    assert run.result() == (GoalStatus.STATUS_ABORTED, Result.INVALID_GOAL, f'Current goal preempted by {by}.')


def test_the_latest_command_of_any_interface_drives_the_arm(arm):
    # README: "The latest command, of any interface or the action, drives the arm": a velocity command that
    # stays fresh (command_timeout 5 s here) moves it until a position command puts it at its angles and holds
    # it, a trajectory on the topic takes it from there, and a velocity command moves it again
    if arm.arm_node != 'mock_arm_node':
        pytest.skip('the kinematic arm: at a position command exactly at once')
    back_to_start(arm)
    velocity, position = (arm.node.create_publisher(Float64MultiArray, f'/{name}_controller/commands', 10)
                          for name in ('velocity', 'position'))
    wait_for(lambda: velocity.get_subscription_count() > 0 and position.get_subscription_count() > 0, 10,
             'the command topics are not subscribed')
    with parameters(arm, node='/mock_arm_node', command_timeout=5.0):
        velocity.publish(Float64MultiArray(data=[0.2, 0.0, 0.0, 0.0]))
        wait_for(lambda: now_at(arm)[0] > START[0] + 0.02, 5, 'the velocity command did not move the arm')
        position.publish(Float64MultiArray(data=END.tolist()))
        wait_for(lambda: np.array_equal(now_at(arm), END), 5, 'the position command did not put the arm there')
        seen = more_joint_states(arm, 20)  # held there: the velocity command, still fresh, drives no more
        assert np.all(positions(arm.joint_states.snapshot()[seen:], NAMES) == END)
        arm.topic.publish(trajectory([(0.5, START)]))
        wait_for(lambda: np.abs(now_at(arm) - START).max() < 1e-9, 5, 'the trajectory did not take the arm back')
        velocity.publish(Float64MultiArray(data=[0.0, -0.2, 0.0, 0.0]))
        wait_for(lambda: now_at(arm)[1] < START[1] - 0.02, 5, 'the second velocity command did not move the arm')
        velocity.publish(Float64MultiArray(data=[0.0] * 4))
    arm.node.destroy_publisher(velocity)
    arm.node.destroy_publisher(position)
    # and an empty ~/reset puts it back at initial_positions (START here), at rest
    assert arm.call(ResetJoints, '/mock_arm_node/reset', ResetJoints.Request()).success
    wait_for(lambda: np.array_equal(now_at(arm), START) and not any(arm.joint_states.last().velocity), 5,
             lambda: f'an empty reset did not put the arm at initial_positions: {now_at(arm) - START}')


def test_a_goals_tolerances_for_an_unknown_joint_leave_the_defaults(arm):
    back_to_start(arm)
    run = Execution(arm, goal([(0.5, END)], path_tolerance=[JointTolerance(name='elbow', position=1e-9)]))
    assert run.result()[:2] == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL)  # not the 1e-9 path check
    assert "joint 'elbow' specified in goal.path_tolerance does not exist. Using default tolerances." in \
        arm.process.output()


def test_the_readmes_send_goal_example_succeeds(arm):
    """The README's `ros2 action send_goal` command, its YAML read as the ros2 CLI reads it."""
    text = README.read_text()
    command = text[text.index('ros2 action send_goal /joint_trajectory_controller'):]
    command = command[:command.index('--feedback')].replace('\\\n', ' ')
    words = shlex.split(command)
    assert words[3:5] == ['/joint_trajectory_controller/follow_joint_trajectory',
                          'control_msgs/action/FollowJointTrajectory']
    fields = yaml.safe_load(words[5])  # (no rosidl_runtime_py wheel: the fields set here as the CLI sets them)
    given = fields['trajectory']
    example = goal([(point['time_from_start']['sec'], point['positions']) for point in given['points']],
                   goal_time_tolerance=Duration(**fields['goal_time_tolerance']))
    assert given['joint_names'] == NAMES and all(not any(p['velocities']) for p in given['points'][-1:])
    assert Execution(arm, example).result(60)[:2] == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL)
