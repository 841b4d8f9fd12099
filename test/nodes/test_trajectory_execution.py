"""rrl_node on the trajectory interface executes a move_to through the controller's follow_joint_trajectory
action (sim_arm_node serving it as joint_trajectory_controller does): the paper's Figure 4 reaches its
target with the controller's SUCCESSFUL result, a ~/stop cancels the goal and the arm holds, and a failure
of the controller (its path tolerance, a topic command replacing its goal) is the move_to's answer, in its
words, and an obstacle put on the path ahead cancels the goal."""

import threading
import time

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import (NodeProcess, arm_and_rrl_node, in_mode, move_to, parameters, positions, sphere_object,
                         start_move_to, wait_for)

from krpm_interfaces.msg import CollisionObject, Status  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.srv import ResetJoints
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.collision import SPHERE, CollisionModel, obstacles_from
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.kinematics import forward_kinematics, hand_errors, planar_pose
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import make_weighting
from krpm_ros.demo.maneuvers import BY_NAME

FIGURE4 = BY_NAME['figure4_graded']
ARM = load_arm(str(CONFIG / FIGURE4.arm_file))
START = deg(*FIGURE4.start)
TARGET = planar_pose(FIGURE4.target[0], FIGURE4.target[1], np.radians(FIGURE4.target[2]))
LOAD_SLACK = 3.0  # s: the plan and a loaded machine's pauses, beside the 2 s wait for the action server
JOINT3_LIMIT = -100.0  # deg: Figure 4's joint 3 limit, which the graded weighting keeps


@pytest.fixture(scope='module')
def pair(tmp_path_factory):
    with arm_and_rrl_node(tmp_path_factory.mktemp('trajectory_execution_logs'), str(CONFIG / FIGURE4.arm_file),
                          mock_params={'initial_positions': START.tolist()},
                          rrl_params={'command_interface': 'trajectory', 'algorithm': 'graded'},
                          arm_node='sim_arm_node') as client:
        yield client


def reset(pair):
    assert pair.call(ResetJoints, '/sim_arm_node/reset', ResetJoints.Request(positions=START.tolist())).success
    wait_for(lambda: np.abs(now_at(pair) - START).max() < 1e-9, 5, 'the arm did not reset')
    pair.joint_states.clear()


def now_at(pair):
    return positions([pair.joint_states.last()], ARM.joint_names)[0]


def test_figure4_through_the_action_reaches_its_target_with_the_controllers_success(pair):
    reset(pair)
    response = move_to(pair, TARGET, steps=FIGURE4.steps, algorithm=FIGURE4.algorithm)
    assert (response.success, response.code) == (True, Code.OK), response.message
    assert response.message == 'the trajectory controller reached the end of the plan (Goal successfully reached!)'
    assert 'follow_joint_trajectory: Goal successfully reached!' in pair.mock.output()
    q = positions(pair.joint_states.snapshot(), ARM.joint_names)
    assert np.degrees(q[:, 2]).min() >= JOINT3_LIMIT, np.degrees(q[:, 2]).min()  # Figure 4's claim
    # each joint within trajectory_goal_tolerance (1e-4 rad) of the plan's end: the hand within a few of it, by
    # rrl_node's joint_states at the result (this process's newest may be older: its recorder lags the arm)
    linear, _ = hand_errors(ARM, forward_kinematics(ARM, q[-1]), TARGET)
    print(f'Figure 4 through follow_joint_trajectory: hand {response.position_error:.3g} m from the target at the '
          f'result ({linear:.3g} m in the newest joint_states heard here), joint 3 at least '
          f'{np.degrees(q[:, 2]).min():.2f} deg')
    assert response.position_error <= 4 * 1e-4
    # the controller holds the plan's end: the hand settles there
    wait_for(lambda: hand_errors(ARM, forward_kinematics(ARM, now_at(pair)), TARGET)[0] < 1e-6, 5,
             lambda: f'the hand did not settle: {hand_errors(ARM, forward_kinematics(ARM, now_at(pair)), TARGET)}')


@pytest.mark.parametrize('by', ['~/stop', '~/pause'])
def test_a_stop_or_a_pause_cancels_the_goal_and_the_arm_holds_where_it_is(pair, by):
    reset(pair)
    client, future = start_move_to(pair, TARGET, steps=FIGURE4.steps, algorithm=FIGURE4.algorithm)
    try:
        wait_for(lambda: np.abs(now_at(pair) - START).max() > 0.05, 10, 'the arm did not move')
        if by == '~/stop':
            assert pair.call(Trigger, '/rrl_node/stop', Trigger.Request()).message == 'stopped (move_to aborted)'
        else:
            assert pair.call(SetBool, '/rrl_node/pause', SetBool.Request(data=True)).message == \
                'paused: publishing nothing'
        wait_for(future.done, 10, 'the move_to did not answer')
        assert future.result().code == Code.ABORTED
        wait_for(lambda: 'follow_joint_trajectory: goal canceled, holding position' in pair.mock.output(), 10,
                 'the goal was not canceled')
        held = now_at(pair)  # about where the controller was told to hold: the drives brake from speed
        pair.joint_states.clear()
        wait_for(lambda: len(pair.joint_states.snapshot()) >= 300, 10, 'joint_states stopped')
        later = positions(pair.joint_states.snapshot(), ARM.joint_names)
        assert np.ptp(later[150:], axis=0).max() <= 1e-3, 'not at rest 0.3 s after the cancel'
        assert np.abs(later[-1] - held).max() <= 0.1  # within the braking distance of the moving arm
        assert hand_errors(ARM, forward_kinematics(ARM, later[-1]), TARGET)[0] > 0.1, 'it went on to the target'
    finally:
        pair.node.destroy_client(client)
        pair.call(SetBool, '/rrl_node/pause', SetBool.Request(data=False))


def test_the_controllers_failure_is_the_move_tos_answer(pair):
    reset(pair)
    with parameters(pair, node='/sim_arm_node', path_tolerance=[1e-6] * ARM.n):  # the drives lag more than this
        response = move_to(pair, TARGET, steps=FIGURE4.steps, algorithm=FIGURE4.algorithm)
    assert (response.success, response.code) == (False, Code.EXECUTION_FAILED)
    assert response.message == ('the trajectory controller aborted the plan: PATH_TOLERANCE_VIOLATED, Aborted due '
                                'to path tolerance violation')


def test_a_topic_command_that_replaces_the_controllers_goal_fails_the_move_to_in_its_words(pair):
    # README: INVALID_GOAL (another goal or a topic command replaced it): EXECUTION_FAILED, in the controller's words
    reset(pair)
    velocity = pair.node.create_publisher(Float64MultiArray, '/velocity_controller/commands', 10)
    client, future = start_move_to(pair, TARGET, steps=FIGURE4.steps, algorithm=FIGURE4.algorithm)
    try:
        wait_for(lambda: velocity.get_subscription_count() > 0 and np.abs(now_at(pair) - START).max() > 0.05, 10,
                 'the arm did not move')
        velocity.publish(Float64MultiArray(data=[0.0] * ARM.n))  # another node's, as a teleop node's would be
        wait_for(future.done, 10, 'the move_to did not answer')
        response = future.result()
        assert (response.success, response.code) == (False, Code.EXECUTION_FAILED)
        assert response.message == ('the trajectory controller aborted the plan: INVALID_GOAL, Current goal '
                                    'preempted by a velocity command.')
    finally:
        pair.node.destroy_client(client)
        pair.node.destroy_publisher(velocity)


def test_an_obstacle_put_on_the_path_ahead_cancels_the_goal_and_the_arm_holds_far_from_it(pair):
    # README: a scene change checks the executing move_to again; on the trajectory interface the controller has
    # the whole plan, so its goal is canceled: the move_to answers IN_COLLISION and the arm holds where it is
    ahead = goal_move(ARM, START, TARGET, FIGURE4.steps, make_weighting(FIGURE4.algorithm)).hand_path
    at = ahead[int(0.7 * len(ahead))]  # on the hand's path, 70% of the way
    obstacle = sphere_object('ball', at, 0.05)
    scene = pair.node.create_publisher(CollisionObject, '/collision_object', 10)
    reset(pair)
    client, future = start_move_to(pair, TARGET, steps=FIGURE4.steps, algorithm=FIGURE4.algorithm)
    try:
        wait_for(lambda: scene.get_subscription_count() > 0 and np.abs(now_at(pair) - START).max() > 0.3, 10,
                 'the arm did not move')
        scene.publish(obstacle)
        wait_for(future.done, 10, 'the move_to did not answer')
        response = future.result()
        assert (response.success, response.code) == (False, Code.IN_COLLISION), response.message
        assert response.message.startswith("the scene changed: the plan ahead passes link4 and obstacle 'ball'")
        wait_for(lambda: 'follow_joint_trajectory: goal canceled, holding position' in pair.mock.output(), 10,
                 'the goal was not canceled')
        more = len(pair.joint_states.snapshot())
        wait_for(lambda: len(pair.joint_states.snapshot()) >= more + 300, 10, 'joint_states stopped')
        model = CollisionModel(ARM)
        model.scene(obstacles_from(ARM, 'ball', '', [(SPHERE, (0.05,))], [(at, (0, 0, 0, 1))])[0])
        q = positions(pair.joint_states.snapshot(), ARM.joint_names)
        closest = min(model.proximity(row).distances[len(model.pairs):].min() for row in q)
        print(f'the arm held {closest * 1e3:.0f} mm from the ball at the closest')
        assert closest > 0.1 and np.ptp(q[-150:], axis=0).max() <= 1e-3  # far from it, and at rest
    finally:
        obstacle.operation = CollisionObject.REMOVE
        scene.publish(obstacle)
        pair.node.destroy_client(client)
        wait_for(lambda: in_mode(pair, Status.MODE_IDLE), 5, 'rrl_node not idle')
        # the next tests plan through where it was: until a plan says it is gone
        wait_for(lambda: move_to(pair, TARGET, steps=FIGURE4.steps, algorithm=FIGURE4.algorithm,
                                 execute=False).code != Code.IN_COLLISION, 10, 'the ball was not removed')


def test_without_the_action_server_a_move_to_fails_naming_the_action(pair, tmp_path):
    """A remapped action nobody serves (as `-r joint_trajectory_controller/follow_joint_trajectory:=...`)."""
    lost = NodeProcess('rrl_node', tmp_path, cli=['--ros-args', '-r', '__node:=rrl_remapped', '-r',
                                                  'joint_trajectory_controller/follow_joint_trajectory:='
                                                  '/nowhere/follow_joint_trajectory'],
                       arm_file=str(CONFIG / FIGURE4.arm_file), command_interface='trajectory')
    try:
        status = pair.record(Status, '/rrl_remapped/status')
        wait_for(lambda: status.last() is not None and status.last().code != Code.NO_JOINT_STATE, 30,
                 lambda: f'rrl_remapped did not come up: {lost.output()}')
        reset(pair)
        asked = time.monotonic()
        response = move_to(pair, TARGET, steps=FIGURE4.steps, node='/rrl_remapped')
        answered = time.monotonic() - asked
        print(f'\nanswered {answered:.2f} s after the request (the plan, then 2 s waiting for the action server)')
        assert 2.0 <= answered < 2.0 + LOAD_SLACK
        assert (response.success, response.code) == (False, Code.EXECUTION_FAILED)
        assert response.message == ('no action server /nowhere/follow_joint_trajectory to execute the plan: is the '
                                    'joint_trajectory_controller running (or remap the action)?')
    finally:
        assert lost.stop() == 0, lost.output()


def test_the_goal_sent_to_the_controller_carries_the_readmes_tolerances(pair, tmp_path):
    """The FollowJointTrajectory goal as a controller gets it (a stand-in server here, remapped to): the plan
    stamped 0, every joint's goal tolerance trajectory_goal_tolerance (position) and goal_stopped_velocity
    (velocity), goal_time_tolerance execution_timeout, no path tolerance."""
    import rclpy
    from rclpy.action import ActionServer
    from rclpy.executors import SingleThreadedExecutor
    from control_msgs.action import FollowJointTrajectory

    goals = []

    def execute(handle):
        goals.append(handle.request)
        handle.succeed()
        return FollowJointTrajectory.Result(error_code=FollowJointTrajectory.Result.SUCCESSFUL)

    node = rclpy.create_node('stand_in_controller')
    server = ActionServer(node, FollowJointTrajectory, '/stand_in/follow_joint_trajectory', execute)
    executor, stop = SingleThreadedExecutor(), threading.Event()
    executor.add_node(node)

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    rrl = NodeProcess('rrl_node', tmp_path, cli=['--ros-args', '-r', '__node:=rrl_stand_in', '-r',
                                                 'joint_trajectory_controller/follow_joint_trajectory:='
                                                 '/stand_in/follow_joint_trajectory'],
                      arm_file=str(CONFIG / FIGURE4.arm_file), command_interface='trajectory',
                      trajectory_goal_tolerance=2e-4, goal_stopped_velocity=0.02, execution_timeout=7.5)
    try:
        status = pair.record(Status, '/rrl_stand_in/status')
        wait_for(lambda: status.last() is not None and status.last().code != Code.NO_JOINT_STATE, 30,
                 lambda: f'rrl_stand_in did not come up: {rrl.output()}')
        reset(pair)
        move_to(pair, TARGET, steps=FIGURE4.steps, node='/rrl_stand_in')
        wait_for(lambda: goals, 10, 'the stand-in controller got no goal')
    finally:
        assert rrl.stop() == 0, rrl.output()
        stop.set()
        thread.join(5)
        server.destroy()
        node.destroy_node()
    goal = goals[0]
    trajectory = goal.trajectory
    assert (trajectory.header.stamp.sec, trajectory.header.stamp.nanosec) == (0, 0)  # start now
    assert list(trajectory.joint_names) == list(ARM.joint_names)
    assert len(trajectory.points) >= FIGURE4.steps + 1  # the plan's rows (and its NR trim's)
    assert [(t.name, t.position, t.velocity) for t in goal.goal_tolerance] == [
        (name, 2e-4, 0.02) for name in ARM.joint_names]
    assert (goal.goal_time_tolerance.sec, goal.goal_time_tolerance.nanosec) == (7, 500_000_000)
    assert list(goal.path_tolerance) == []
