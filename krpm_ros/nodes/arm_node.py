"""What mock_arm_node and sim_arm_node share: the arm's side of the three command interfaces, a
joint_trajectory_controller's follow_joint_trajectory action, ~/reset, joint_states, and a step loop on a
fixed schedule.

Subscribes  velocity_controller/commands, position_controller/commands (std_msgs/Float64MultiArray, one
            value per joint in the arm's order), joint_trajectory_controller/joint_trajectory
            (trajectory_msgs/JointTrajectory, joints by name), all reliable, depth 10
Publishes   joint_states (sensor_msgs/JointState; reliable, volatile, depth 10, as ros2_control's
            joint_state_broadcaster publishes it)
Services    ~/reset (krpm_interfaces/ResetJoints)
Actions     joint_trajectory_controller/follow_joint_trajectory (control_msgs/action/FollowJointTrajectory;
            nodes/trajectory_action.py)
The latest command, of any interface or the action, drives the arm; a command preempts a running goal.
The loop runs in a thread of its own (krpm_ros.nodes.message_loop), off the executor: it sleeps until
the next step, takes the commands that came meanwhile, checks the running goal and publishes
joint_states; the reset service, the action and the parameters run in the executor.
A subclass makes the arm that moves: _make returns its plant (krpm_ros.sim.plant.Plant), whose advance
returns the arrays of the node's JOINT_STATE_FIELDS, read before the next step.
"""

import math
import threading
import time

import numpy as np
from krpm_interfaces.srv import ResetJoints
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from krpm_ros.core.follow_trajectory import (CANCELED, GoalFollower, default_tolerances, preempted,
                                             received_trajectory, trajectory_refusal)
from krpm_ros.core.joint_commands import POSITION, TOPICS, TRAJECTORY, VELOCITY
from krpm_ros.core.parameters import check, converted
from krpm_ros.nodes.conversions import trajectory_from_msg
from krpm_ros.nodes.fixed_cdr import JointStateEncoder, float64_multi_array_data
from krpm_ros.nodes.message_loop import MessageLoop, take_all
from krpm_ros.nodes.support import LoopNode, declare, take_typed
from krpm_ros.nodes.trajectory_action import RunningGoal, TrajectoryActionServer
from krpm_ros.sim.plant import Plant


class ArmNode(LoopNode):
    """An arm that takes ros2_control's command interfaces and publishes joint_states at `rate`.

    name: the node's name.  specs: its parameter table (rate, command_timeout, initial_positions and its own).
    """

    JOINT_STATE_FIELDS = ('position', 'velocity')  # what joint_states carry: the plant's advance returns them

    def __init__(self, name, specs):
        super().__init__(name)
        self.specs = specs
        self.when_arm(self._start)

    def _start(self):
        """Everything that needs the arm (at once, or when robot_description comes); then the loop."""
        self.parameters = p = declare(self, self.specs, self.arm)
        self.initial = self._checked(p['initial_positions'])
        self.dt = 1.0 / p['rate']
        self.lock = threading.Lock()  # a reset (executor thread) between the reading and writing of a step
        self.plant = self._make(self.initial)
        self.actual = (self.initial, np.zeros(self.arm.n))  # the angles and rates of the last step
        self.goal = None  # the running follow_joint_trajectory goal (a RunningGoal), under the lock
        self.loop = MessageLoop(self, 'step loop')
        # The arrays and joint_states as CDR bytes (nodes/fixed_cdr.py): no message objects per step
        self.command_subs = {
            self.loop.subscribe(Float64MultiArray, TOPICS[VELOCITY], 10, wake=False, raw=True): self._on_velocity,
            self.loop.subscribe(Float64MultiArray, TOPICS[POSITION], 10, wake=False, raw=True): self._on_position,
            self.loop.subscribe(JointTrajectory, TOPICS[TRAJECTORY], 10, wake=False): self._on_trajectory}
        # Reliable as joint_state_broadcaster (rclcpp::SystemDefaultsQoS): a default subscriber hears it.
        self.pub = self.create_publisher(JointState, 'joint_states', 10)
        self.encode_joint_states = JointStateEncoder(self.arm.joint_names, '', self.JOINT_STATE_FIELDS)
        self.create_service(ResetJoints, '~/reset', self._on_reset)
        self.action_server = TrajectoryActionServer(self)
        take_typed(self, self.specs)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.loop.start(self._step_loop)
        self.get_logger().info(f"{self.arm.name}: {self.arm.n} joints at {p['rate']:g} Hz from "
                               f'{np.degrees(self.initial).round(3).tolist()} deg')

    def _make(self, q) -> Plant:
        """The arm that moves, at rest at `q` (rad): the subclass's plant."""
        raise NotImplementedError

    def _checked(self, positions):
        """Joint angles to start or reset at, as the table's initial_positions rule has them (ValueError)."""
        positions = [float(v) for v in positions]
        check(self.specs, {'initial_positions': positions}, self.arm)
        return np.array(positions)

    def _check_parameters(self, changes):
        try:
            check(self.specs, converted(self.specs, {c.name: c.value for c in changes}), self.arm)
        except ValueError as e:
            return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, changes):
        self.parameters.update(converted(self.specs, {c.name: c.value for c in changes if c.name in self.specs}))

    def _values(self, raw, what):
        """The n finite values of Float64MultiArray bytes, or None (warned)."""
        values = float64_multi_array_data(raw)
        # math.isfinite over a list: numpy's isfinite and all() are two ufunc calls, dear for a few values
        if values.shape != (self.arm.n,) or not all(map(math.isfinite, values.tolist())):
            self.get_logger().warning(f'command ignored: need {self.arm.n} finite {what}, got {values.tolist()}',
                                      throttle_duration_sec=2.0)
            return None
        return values

    # The handlers of the commands taken in a step; now: the step's time, s of the node's clock
    def _on_velocity(self, msg, now):
        if (w := self._values(msg, 'rates')) is not None:
            self._preempt('a velocity command')
            self.plant.command_velocity(w, now)

    def _on_position(self, msg, now):
        if (q := self._values(msg, 'angles')) is not None:
            self._preempt('a position command')
            self.plant.command_position(q)

    def _on_trajectory(self, msg, now):
        trajectory = trajectory_from_msg(msg)
        moving_end = self.parameters['allow_nonzero_velocity_at_trajectory_end']
        if (problem := trajectory_refusal(self.arm.joint_names, trajectory, now, moving_end)) is not None:
            self.get_logger().warning(f'trajectory ignored: {problem}', throttle_duration_sec=2.0)
            return
        self._preempt('a trajectory on the topic')
        path = received_trajectory(self.arm.joint_names, trajectory, self.plant.reference())
        self.plant.command_trajectory(path, trajectory.stamp or now)  # stamp 0: start on receipt, as JTC

    # follow_joint_trajectory (nodes/trajectory_action.py calls these from the executor)
    def default_tolerances(self):
        """The tolerances of a goal that gives none (the node's parameters)."""
        p = self.parameters
        return default_tolerances(p['path_tolerance'], p['goal_tolerance'], p['stopped_velocity_tolerance'],
                                  p['goal_time'])

    def follow(self, trajectory, tolerances, goal_id, finished):
        """Follow an accepted goal's trajectory (preempting the running one); `finished` is called when it ends.

        Returns:
            Its RunningGoal.
        """
        with self.lock:
            self._preempt('new incoming action')
            path = received_trajectory(self.arm.joint_names, trajectory, self.plant.reference())
            start = trajectory.stamp or self.now()  # stamp 0: start on receipt
            self.plant.command_trajectory(path, start)
            self.goal = RunningGoal(GoalFollower(path, start, tolerances), goal_id, finished)
            return self.goal

    def cancel(self, goal_id):
        """A cancel request: the running goal, if it is that one, ends canceled and the arm holds where it is."""
        with self.lock:
            if self.goal is not None and self.goal.goal_id == goal_id:
                self._end_goal(CANCELED)

    def _preempt(self, by):
        """A command that replaces the running goal, if any (under the lock): it ends INVALID_GOAL."""
        if self.goal is not None:
            self._end_goal(preempted(by))

    def _end_goal(self, outcome):
        """End the running goal, if any (under the lock), holding the arm where it is when the outcome says so."""
        goal, self.goal = self.goal, None
        if goal is None:
            return
        if outcome.hold:
            self.plant.command_position(np.array(self.actual[0]))
        goal.end(outcome)

    def _step_loop(self, loop):
        """The body of the loop thread: a step every dt, on a fixed schedule."""
        due = time.monotonic()
        while not loop.closing:
            loop.wait(due - time.monotonic())
            if loop.closing:
                break
            with self.lock:
                now_ns = self.clock_handle.get_now().nanoseconds  # one clock read a step, without an rclpy Time
                now = now_ns * 1e-9
                for subscription in loop.polled(time.monotonic()):
                    handler = self.command_subs[subscription]
                    for msg, _ in take_all(subscription):
                        handler(msg, now)
                state = self.plant.advance(now)
                self.actual = state[:2]
                if self.goal is not None and (outcome := self.goal.follower.check(now, *self.actual)) is not None:
                    self._end_goal(outcome)
                # encoded under the lock: the arrays may be the model's own, which a reset rewrites
                raw = self.encode_joint_states(*divmod(now_ns, 1_000_000_000), *state)
            self.pub.publish(raw)
            due = max(due + self.dt, time.monotonic() - self.dt)  # after a pause: on again, no burst

    def _on_reset(self, request, response):
        try:
            q = self._checked(request.positions) if len(request.positions) else self._checked(
                self.get_parameter('initial_positions').value)
        except ValueError as e:
            response.success, response.message = False, f'reset refused, as initial_positions would be: {e}'
            return response
        with self.lock:
            self._preempt('~/reset')
            self.plant.reset(q)
        response.success = True
        response.message = f'joints set to {np.degrees(q).round(6).tolist()} deg'
        return response
