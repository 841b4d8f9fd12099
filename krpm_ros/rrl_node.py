"""rrl_node: the optimal resolved rate law (eq. 8) driving an arm over ROS 2.

Subscribes  joint_states (sensor_msgs/JointState), ~/twist_cmd (geometry_msgs/TwistStamped),
            ~/pose_cmd (geometry_msgs/PoseStamped)
Publishes   velocity_controller/commands (std_msgs/Float64MultiArray, ros2_control's
            JointGroupVelocityController), ~/joint_command (sensor_msgs/JointState, velocity),
            ~/status (krpm_interfaces/Status)
Services    ~/move_to (krpm_interfaces/MoveTo), ~/stop (std_srvs/Trigger)
The parameters are declared in `_declare_parameters` and documented in config/rrl_node.yaml.
"""

import sys
import time
from collections import deque
from dataclasses import dataclass
from functools import partial

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from krpm_interfaces.msg import Status
from krpm_interfaces.srv import MoveTo
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data, qos_profile_services_default
from rclpy.service_introspection import ServiceIntrospectionState
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from krpm_ros.conversions import (JointStateReader, check_frame, pose_from_msg, pose_to_msg, trajectory_msg,
                                  twist_to_task)
from krpm_ros.goal_move import MAX_STEPS, goal_move, reach_problem
from krpm_ros.kinematics import forward_kinematics, part_norms, task_error
from krpm_ros.node_support import declare, declare_arm, spin
from krpm_ros.servo import Servo, ServoSettings
from krpm_ros.singularity import STOP_AT, approach
from krpm_ros.status import Code
from krpm_ros.trajectory import time_waypoints
from krpm_ros.weighting import ALGORITHMS, make_weighting


WARN_PERIOD = 2.0  # s: at most one warning per input topic in this time; the next says how many it left out
SLOW_SHARE = 0.9  # a control loop below this share of `rate` over the last second is reported (SLOW_LOOP)

INTROSPECTION = {'off': ServiceIntrospectionState.OFF, 'metadata': ServiceIntrospectionState.METADATA,
                 'contents': ServiceIntrospectionState.CONTENTS}


@dataclass
class Command:
    """The latest hand command: a task velocity (mode TWIST) or a target Pose (mode POSE)."""

    mode: int
    value: object
    stamp: float  # node clock, s


@dataclass
class Execution:
    """A move_to being driven: its timed plan, target, and how it ended."""

    path: object
    target: object
    start: float
    deadline: float
    done: Future
    code: Code = Code.OK
    message: str = ''


class RRLNode(Node):
    """Resolved-rate control of a redundant arm: twist and pose servoing, goal moves."""

    def __init__(self):
        super().__init__('rrl_node')
        self.arm = declare_arm(self)
        self._declare_parameters()
        self.p = self._values()
        self.servo = Servo(self.arm, self._settings(self.p))
        self.joints = JointStateReader(self.arm.joint_names)
        self.q = None
        self.q_stamp = -np.inf
        self.q_header_stamp = None
        self.q_header_time = 0.0  # s, the stamp of the last accepted joint_states
        self.command = None
        self.execution = None
        self.last = self.servo.stop(self.arm.default_positions, Code.NO_JOINT_STATE, 'no joint_states yet')
        self.mode = Status.MODE_IDLE
        self.bad_messages = 0
        self.last_bad = (-np.inf, '')  # monotonic time and text of the last rejected message
        self.warned = {}  # input topic -> (monotonic time of its last warning, rejections left unsaid since)
        self.ticks = deque()  # monotonic times of the control ticks of the last second

        # One thread (a single-threaded executor) runs everything: the control loop costs least so,
        # and an executing move_to waits as a coroutine, not a blocked thread.  The group must be
        # reentrant, or that waiting coroutine would hold back the loop that ends it.
        group = ReentrantCallbackGroup()
        # Each QoS-event handler is one more entity in every wait-set rebuild, the executor's main cost
        # at 500 Hz. The hot entities go without: a best-effort subscription and volatile reliable
        # publishers are compatible with any peer, so their incompatible-QoS warnings cannot fire.
        quiet_sub = SubscriptionEventCallbacks(use_default_callbacks=False)
        quiet_pub = PublisherEventCallbacks(use_default_callbacks=False)
        self.create_subscription(JointState, 'joint_states', self._on_joint_state, qos_profile_sensor_data,
                                 callback_group=group, event_callbacks=quiet_sub)
        self.create_subscription(TwistStamped, '~/twist_cmd', self._on_twist, 10, callback_group=group)
        self.create_subscription(PoseStamped, '~/pose_cmd', self._on_pose, 10, callback_group=group)
        self.command_pub = self.create_publisher(Float64MultiArray, 'velocity_controller/commands', 10,
                                                 event_callbacks=quiet_pub)
        self.velocity_pub = self.create_publisher(JointState, '~/joint_command', 10, event_callbacks=quiet_pub)
        self.status_pub = self.create_publisher(Status, '~/status', 10)
        self.move_to_service = self.create_service(MoveTo, '~/move_to', self._on_move_to, callback_group=group)
        self._introspect(self.p['service_introspection'])
        self.create_service(Trigger, '~/stop', self._on_stop, callback_group=group)
        self.timer = self.create_timer(1.0 / self.p['rate'], self._tick, callback_group=group)
        self.status_timer = self.create_timer(1.0 / self.p['status_rate'], self._publish_status,
                                              callback_group=group)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.get_logger().info(
            f"{self.arm.name}: {self.arm.n} joints {list(self.arm.joint_names)}, {self.arm.kind} task, "
            f"{self.p['rate']:g} Hz, weighting '{self.p['algorithm']}'")

    # --- parameters -----------------------------------------------------------------------------
    def _declare_parameters(self):
        n = self.arm.n
        d = partial(declare, self)
        d('rate', 100.0, 'Control loop rate, Hz.', 1.0, 2000.0)
        d('status_rate', 10.0, 'Rate of ~/status, Hz.', 0.1, 100.0)
        d('algorithm', 'graded', f"Reach-avoidance weighting: {', '.join(ALGORITHMS)}.")
        d('abig', 100.0, 'ABIG: weight of a joint at (tolerance, tolerance_release) or graded toward '
                         '(graded) its reach limit.', 1.0, 1e6)
        d('tolerance', float(np.radians(10.0)), 'Width of the zone near a reach limit, rad (algorithms '
                                               'tolerance and tolerance_release).', 0.0, np.pi)
        d('fixed_weights', [1.0] * n, 'Diagonal of A for algorithm none (Figure 3), one per joint, > 0.')
        d('velocity_limits', self.arm.velocity_limits.tolist(),
          'Largest joint rates, rad/s, one per joint; default from the arm file. Rates are scaled '
          'uniformly (direction kept) to stay within them.')
        d('max_linear_speed', 0.5, 'Largest hand speed, m/s (twist and pose commands).', 0.0, 100.0)
        d('max_angular_speed', 1.0, 'Largest hand rotation rate, rad/s.', 0.0, 100.0)
        d('pose_gain', 2.0, 'Pose servoing: hand velocity per unit of pose error, 1/s.', 0.0, 1000.0)
        d('command_timeout', 0.25, 'A twist or pose command older than this, s, stops the arm.', 0.001, 60.0)
        d('joint_state_timeout', 0.2, 'joint_states older than this, s, stop the arm.', 0.001, 60.0)
        d('nr_tolerance', 1e-9, 'Newton-Raphson trim tolerance, m and rad.', 1e-15, 1.0)
        d('nr_max_iterations', 50, 'Newton-Raphson iteration cap.', 0, 10000)
        d('damping', 0.0, 'Damped least squares lambda (0: the paper\'s undamped RRL).', 0.0, 10.0)
        d('singular_condition', 1e8, 'Condition number of J A^-1 J^T above which a step is singular.',
          10.0, 1e16)
        d('hard_limits', True, 'A move_to plan that passes a reach limit fails (LIMIT_VIOLATED) and is not executed.')
        d('goal_position_tolerance', 1e-6, 'Execution ends when the hand is this close to the target, m.',
          1e-12, 1.0)
        d('goal_orientation_tolerance', 1e-6, '... and its rotation this close, rad.', 1e-12, 1.0)
        d('trajectory_speed_scale', 0.5, 'Share of the velocity limits a move_to plan is timed at.', 0.01, 1.0)
        d('tracking_gain', 10.0, 'Joint feedback gain while executing a plan, 1/s.', 0.0, 1000.0)
        d('service_introspection', 'contents', 'move_to service events on ~/move_to/_service_event '
          '(for bags): off, metadata or contents.')
        d('execution_timeout', 5.0, 'Time allowed after the plan\'s duration to settle at the target, s.',
          0.0, 600.0)

    def _values(self, changes=()):
        values = {name: p.value for name, p in self._parameters.items()}
        values.update((p.name, p.value) for p in changes)
        return values

    def _settings(self, p):
        """ServoSettings from parameter values; raises ValueError naming a bad one."""
        n = self.arm.n
        for name in ('fixed_weights', 'velocity_limits'):
            if len(p[name]) != n or not all(np.isfinite(v) and v > 0 for v in p[name]):
                raise ValueError(f'{name} must be {n} finite numbers > 0 (got {list(p[name])})')
        if p['service_introspection'] not in INTROSPECTION:
            raise ValueError(f"service_introspection must be one of {', '.join(INTROSPECTION)} "
                             f"(got {p['service_introspection']!r})")
        weighting = make_weighting(p['algorithm'], p['abig'], p['tolerance'], p['fixed_weights'])
        return ServoSettings(
            velocity_limits=np.array(p['velocity_limits'], dtype=float), weighting=weighting,
            max_linear_speed=p['max_linear_speed'], max_angular_speed=p['max_angular_speed'],
            pose_gain=p['pose_gain'], damping=p['damping'], singular_condition=p['singular_condition'],
            tracking_gain=p['tracking_gain'])

    def _on_parameters(self, changes):
        values = self._values(changes)
        try:
            settings = self._settings(values)
        except (ValueError, TypeError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        self.servo.settings, self.p = settings, values
        if any(c.name == 'service_introspection' for c in changes):
            self._introspect(self.p['service_introspection'])
        if any(c.name == 'rate' for c in changes):
            self.timer.timer_period_ns = int(1e9 / self.p['rate'])
            self.timer.reset()
        if any(c.name == 'status_rate' for c in changes):
            self.status_timer.timer_period_ns = int(1e9 / self.p['status_rate'])
            self.status_timer.reset()
        return SetParametersResult(successful=True)

    def _introspect(self, state):
        self.move_to_service.configure_introspection(self.get_clock(), qos_profile_services_default,
                                                     INTROSPECTION[state])

    # --- inputs ---------------------------------------------------------------------------------
    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _reject(self, what, problem):
        """Count a bad message; warn at most once per WARN_PERIOD per topic, saying how many went unsaid."""
        self.bad_messages += 1
        now = time.monotonic()
        self.last_bad = (now, f'{what} ignored: {problem}')
        last, unsaid = self.warned.get(what, (-np.inf, 0))
        if now - last < WARN_PERIOD:
            self.warned[what] = (last, unsaid + 1)
            return
        self.warned[what] = (now, 0)
        more = f' ({unsaid} more ignored since the last warning)' if unsaid else ''
        self.get_logger().warning(f'{self.last_bad[1]}{more}')

    def _stamp_problem(self, stamp):
        """Why a joint_states stamp is not usable, or None (stamp 0: unstamped, judged by arrival)."""
        t = stamp.sec + stamp.nanosec * 1e-9
        if t == 0.0:
            return None
        now, timeout = self._now(), self.p['joint_state_timeout']
        if now - t > timeout:
            return (f'stamp {now - t:.3f} s old > joint_state_timeout {timeout} s '
                    '(late, or the clocks of the hosts disagree)')
        if t - now > timeout:
            return f'stamp {t - now:.3f} s in the future (the clocks of the hosts disagree)'
        if t < self.q_header_time and now - self.q_stamp <= timeout:
            return 'stamp older than the last joint_states (out of order: two publishers?)'
        return None

    def _on_joint_state(self, msg):
        q, problem = self.joints.read(msg)
        problem = problem or self._stamp_problem(msg.header.stamp)
        if problem:
            self._reject('joint_states', problem)
            return
        self.q, self.q_stamp, self.q_header_stamp = q, self._now(), msg.header.stamp
        self.q_header_time = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _accept_command(self, mode, value):
        if self.execution is not None:
            self.get_logger().warning('executing move_to: command ignored (call ~/stop to abort)',
                                      throttle_duration_sec=2.0)
            return
        self.command = Command(mode, value, self._now())

    def _on_twist(self, msg):
        v, problem = twist_to_task(self.arm, msg)
        if problem:
            self._reject('twist_cmd', problem)
        else:
            self._accept_command(Status.MODE_TWIST, v)

    def _on_pose(self, msg):
        problem = check_frame(msg.header, self.arm)
        target = None
        if not problem:
            target, problem = pose_from_msg(msg.pose)
        if not problem:
            problem = reach_problem(self.arm, target)
        if problem:
            self._reject('pose_cmd', problem)
        else:
            self._accept_command(Status.MODE_POSE, target)

    # --- control loop ---------------------------------------------------------------------------
    def _tick(self):
        now = self._now()
        tick = time.monotonic()
        self.ticks.append(tick)
        while tick - self.ticks[0] > 1.0:
            self.ticks.popleft()
        self.last = self._control(now)
        self._publish(self.last.rates, self.q_header_stamp)

    def _control(self, now):
        """The ServoOutput of this period."""
        q, p = self.q, self.p
        if q is None:
            self.mode = Status.MODE_IDLE
            return self.servo.stop(self.arm.default_positions, Code.NO_JOINT_STATE, 'no joint_states yet')
        if now - self.q_stamp > p['joint_state_timeout']:
            message = f"joint_states stale for {now - self.q_stamp:.3f} s > {p['joint_state_timeout']} s"
            self._finish_execution(Code.EXECUTION_FAILED, f'arm lost: {message}')
            self.mode = Status.MODE_IDLE
            return self.servo.stop(q, Code.STALE_JOINT_STATE, f'{message}; zero velocity')
        if self.execution is not None:
            self.mode = Status.MODE_TRAJECTORY
            return self._execute(q, now)
        command = self.command
        if command is None:
            self.mode = Status.MODE_IDLE
            return self.servo.stop(q, Code.OK, 'idle')
        self.mode = command.mode
        if now - command.stamp > p['command_timeout']:
            return self.servo.stop(q, Code.STALE_COMMAND, f'command stale for {now - command.stamp:.3f} s > '
                                                          f"{p['command_timeout']} s; zero velocity")
        if command.mode == Status.MODE_TWIST:
            return self._near_singular(q, self.servo.twist(q, command.value))
        return self._near_singular(q, self.servo.pose(q, command.value, p['goal_position_tolerance'],
                                                      p['goal_orientation_tolerance']))

    def _near_singular(self, q, out):
        """Undamped: slow the servo's rates while they take the arm toward a singular configuration.

        See krpm_ros.singularity: without it the velocity-limited rates jump past the singular
        configuration and the arm chatters about it at its velocity limits.  With damping > 0
        damped least squares bounds the rates; the approach is only reported.
        """
        if out.code not in (Code.OK, Code.VELOCITY_LIMITED):
            return out
        damping, threshold = self.p['damping'], self.p['singular_condition']
        near = approach(self.arm, q, out.rates, out.weights, out.condition, threshold)
        if near.scale >= 1.0:
            return out
        if damping > 0.0:
            out.code, out.message = Code.NEAR_SINGULAR, (
                f'near a singular configuration (condition {out.condition:.3g}): damped least squares '
                f'(damping {damping:g}) in use, the hand lags the command')
            return out
        out.rates, out.scale = out.rates * near.scale, out.scale * near.scale
        out.code, out.message = Code.NEAR_SINGULAR, (
            f'near a singular configuration (condition {out.condition:.3g}, stops at '
            f'{STOP_AT * threshold:.3g}): slowed to {near.scale:.1%}; damping > 0 passes it with damped least squares')
        return out

    def _execute(self, q, now):
        ex = self.execution
        t = now - ex.start
        q_ref, w_ref = ex.path.sample(t)
        out = self.servo.track(q, q_ref, w_ref)
        if t >= ex.path.duration:
            linear, angular = self._hand_errors(q, ex.target)
            if linear <= self.p['goal_position_tolerance'] and angular <= self.p['goal_orientation_tolerance']:
                self._finish_execution(Code.OK, f'reached the target in {t:.3f} s')
                return self.servo.stop(q, Code.OK, 'move_to reached the target')
            if now > ex.deadline:
                self._finish_execution(Code.EXECUTION_FAILED, f'not at the target {t:.3f} s after the start: '
                                                              f'errors {linear:.3g} m, {angular:.3g} rad')
                return self.servo.stop(q, Code.EXECUTION_FAILED, 'move_to did not settle at the target')
        return out

    def _hand_errors(self, q, target):
        error = task_error(self.arm, forward_kinematics(self.arm, q), target)
        return part_norms(self.arm, error)

    def _finish_execution(self, code, message):
        ex = self.execution
        if ex is not None:
            ex.code, ex.message = code, message
            self.execution = None
            ex.done.set_result(code)

    def _publish(self, rates, stamp=None):
        """Publish joint rates; the JointState carries the stamp of the joint_states they came from."""
        limits = self.servo.settings.velocity_limits
        if not (np.all(np.isfinite(rates)) and np.all(np.abs(rates) <= limits * (1.0 + 1e-9))):
            self.get_logger().error(f'refused to publish rates {rates}; zero instead')  # last line of defence
            rates = np.zeros(self.arm.n)
        values = rates.tolist()
        self.command_pub.publish(Float64MultiArray(data=values))
        msg = JointState(name=list(self.arm.joint_names), velocity=values)
        msg.header.stamp = stamp or self.get_clock().now().to_msg()
        msg.header.frame_id = self.arm.base_frame
        self.velocity_pub.publish(msg)

    def _publish_status(self):
        out, mode, ticks = self.last, self.mode, self.ticks
        msg = Status(mode=mode, code=int(out.code), message=out.message, algorithm=self.p['algorithm'],
                     joint_names=list(self.arm.joint_names), weights=out.weights.tolist(),
                     limit_margins=out.limit_margins.tolist(), velocities=out.rates.tolist(),
                     condition=float(out.condition), scale=float(out.scale), bad_messages=self.bad_messages)
        msg.loop_rate = (len(ticks) - 1) / (ticks[-1] - ticks[0]) if len(ticks) > 1 else 0.0
        if msg.code == Code.OK:  # nothing wrong with the control: say what else is
            bad_time, bad_text = self.last_bad
            if time.monotonic() - bad_time < 1.0:
                msg.code, msg.message = int(Code.BAD_INPUT), f'{bad_text} ({self.bad_messages} since start)'
            elif len(ticks) > 1 and ticks[-1] - ticks[0] > 0.5 and msg.loop_rate < SLOW_SHARE * self.p['rate']:
                msg.code, msg.message = int(Code.SLOW_LOOP), (
                    f"control loop at {msg.loop_rate:.1f} Hz < {SLOW_SHARE:.0%} of rate {self.p['rate']:g} Hz "
                    '(CPU overloaded?)')
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.arm.base_frame
        self.status_pub.publish(msg)

    # --- services -------------------------------------------------------------------------------
    def _on_stop(self, request, response):
        was = self.execution is not None
        self._finish_execution(Code.ABORTED, 'stopped by ~/stop')
        self.command = None
        response.success = True
        response.message = 'stopped' + (' (move_to aborted)' if was else '')
        return response

    def _plan_request(self, request):
        """The goal move of a request, or (None, code, message) when the request cannot be planned."""
        p = self.p
        target, problem = pose_from_msg(request.target)
        if problem:
            return None, Code.INVALID_REQUEST, f'target: {problem}'
        steps = request.steps
        if not 1 <= steps <= MAX_STEPS:
            return None, Code.INVALID_REQUEST, (f'steps must be 1..{MAX_STEPS} (got {steps}; '
                                                'the paper: 80 for a straight path)')
        for name in ('abig', 'tolerance'):
            value = getattr(request, name)
            if not np.isfinite(value) or value < 0:
                return None, Code.INVALID_REQUEST, f'{name} must be >= 0, 0 for the parameter (got {value})'
            high = self.describe_parameter(name).floating_point_range[0].to_value
            if value > high:
                return None, Code.INVALID_REQUEST, (f'{name} must be at most {high:g}, the range of the '
                                                    f'parameter (got {value:g})')
        try:
            weighting = make_weighting(request.algorithm or p['algorithm'], request.abig or p['abig'],
                                       request.tolerance or p['tolerance'], p['fixed_weights'])
        except ValueError as e:
            return None, Code.INVALID_REQUEST, str(e)
        q, fresh = self.q, self.q is not None and self._now() - self.q_stamp <= p['joint_state_timeout']
        if q is None or not fresh:
            code = Code.NO_JOINT_STATE if q is None else Code.STALE_JOINT_STATE
            return None, code, 'no fresh joint_states to plan from'
        result = goal_move(self.arm, q, target, int(steps), weighting, p['nr_tolerance'], p['nr_max_iterations'],
                           p['hard_limits'], p['damping'], p['singular_condition'])
        return (result, target), result.code, result.message

    async def _on_move_to(self, request, response):
        planned, code, message = self._plan_request(request)
        response.code, response.message = int(code), message
        if planned is None:
            response.success = False
            return response
        result, target = planned
        timed = time_waypoints(result.positions, self.servo.settings.velocity_limits,
                               self.p['trajectory_speed_scale'])
        response.trajectory = trajectory_msg(self.arm.joint_names, timed)
        response.trajectory.header.frame_id = self.arm.base_frame
        response.hand_path = [pose_to_msg(p, R) for p, R in zip(result.hand_path, result.hand_rotations)]
        response.position_error, response.orientation_error = result.position_error, result.orientation_error
        response.nr_iterations = result.nr_iterations
        response.max_path_deviation = result.max_path_deviation
        response.limit_margins = result.limit_margins.tolist()
        response.success = result.reached
        if not (result.reached and request.execute):
            return response
        if self.execution is not None:
            response.success, response.code = False, int(Code.BUSY)
            response.message = 'busy: a move_to is executing (call ~/stop to abort it)'
            return response
        start = self._now()
        ex = Execution(timed, target, start, start + timed.duration + self.p['execution_timeout'], Future())
        self.execution, self.command = ex, None
        await ex.done  # the control loop drives the arm and ends the execution
        response.success = ex.code == Code.OK
        response.code, response.message = int(ex.code), ex.message
        response.position_error, response.orientation_error = self._hand_errors(self.q, target)
        return response

    def halt(self):
        """Command zero velocity once (on shutdown: a velocity controller holds the last command)."""
        self._publish(np.zeros(self.arm.n))


def main(args=None):
    """Entry point of `ros2 run krpm_ros rrl_node`."""
    sys.exit(spin(RRLNode, args=args))
