"""rrl_node: the optimal resolved rate law (eq. 8) driving an arm over ROS 2.

Subscribes  joint_states (sensor_msgs/JointState), ~/twist_cmd (geometry_msgs/TwistStamped),
            ~/pose_cmd (geometry_msgs/PoseStamped)
Publishes   velocity_controller/commands (std_msgs/Float64MultiArray, ros2_control's
            JointGroupVelocityController), ~/joint_command (sensor_msgs/JointState, velocity),
            ~/status (krpm_interfaces/Status)
Services    ~/move_to (krpm_interfaces/MoveTo), ~/stop (std_srvs/Trigger)
The parameters are declared in `_declare_parameters` and documented in config/rrl_node.yaml.

The control loop runs in a thread of its own (krpm_ros.nodes.message_loop), off the executor: it
waits for joint_states, twist_cmd and pose_cmd only and computes the command from each
joint_states message as it arrives, at most `rate` times a second (faster joint_states are
thinned out); when none comes for half a period past the due time it ticks anyway with the
last one, so a silent arm still gets zero velocity once its joint_states are stale.  It also
publishes ~/status.  Services and parameters run in the executor of the main thread.  On
shutdown the node logs its latency (joint_states received -> command published).
"""

import sys
import threading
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

from krpm_ros.core.warm_up import warm_up
from krpm_ros.nodes.conversions import (JointStateReader, check_frame, pose_from_msg, pose_msgs, trajectory_msg,
                                  twist_to_task)
from krpm_ros.core.goal_move import FALLBACKS, MAX_STEPS, goal_move, reach_problem
from krpm_ros.core.kinematics import forward_kinematics, hand_errors
from krpm_ros.nodes.message_loop import MessageLoop, take_all
from krpm_ros.nodes.support import declare, declare_arm, spin
from krpm_ros.core.servo import Servo, ServoSettings
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import time_waypoints
from krpm_ros.core.rrl import SINGULAR_CONDITION
from krpm_ros.core.weighting import ABIG, ALGORITHMS, TOLERANCE, make_weighting


LATENCY_TICKS = 100_000  # ticks whose in-node latency the node keeps (100 s at 1 kHz; 1.6 MB)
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
        self.clock_handle = self.get_clock().handle
        self._declare_parameters()
        self.p = self._values()
        self.servo = Servo(self.arm, self._settings(self.p))
        seconds = warm_up(self.arm)  # before any subscription: the loop never waits for the compiler
        if seconds > 1.0:
            self.get_logger().info(f'compiled the core in {seconds:.1f} s (first start after an install or edit)')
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
        self.execution_lock = threading.Lock()  # the loop and ~/stop may both end an execution

        # The control loop thread takes joint_states and the hand commands itself (see the module
        # docstring).  The executor runs the services in the main thread; an executing move_to waits
        # there as a coroutine, not a blocked thread, so the group must be reentrant.
        group = ReentrantCallbackGroup()
        self.loop = MessageLoop(self, 'control loop')
        # QoS-event handlers would be waitables of the executor's wait set; the loop's entities go
        # without: a best-effort subscription and volatile reliable publishers are compatible with any
        # peer, so their incompatible-QoS warnings cannot fire.
        quiet_sub = SubscriptionEventCallbacks(use_default_callbacks=False)
        quiet_pub = PublisherEventCallbacks(use_default_callbacks=False)
        self.joint_state_sub = self.loop.subscribe(JointState, 'joint_states', qos_profile_sensor_data,
                                                   event_callbacks=quiet_sub)
        self.twist_sub = self.loop.subscribe(TwistStamped, '~/twist_cmd', 10)
        self.pose_sub = self.loop.subscribe(PoseStamped, '~/pose_cmd', 10)
        # Of the last LATENCY_TICKS ticks, ns: joint_states received -> command published, and the part of
        # it after the loop woke up (logged at the end).  Written now: resident from the start.
        self.latency = np.full((LATENCY_TICKS, 2), np.nan)
        self.latency_count = 0
        self.q_received = self.woke = 0
        self.command_pub = self.create_publisher(Float64MultiArray, 'velocity_controller/commands', 10,
                                                 event_callbacks=quiet_pub)
        self.velocity_pub = self.create_publisher(JointState, '~/joint_command', 10, event_callbacks=quiet_pub)
        self.status_pub = self.create_publisher(Status, '~/status', 10, event_callbacks=quiet_pub)
        # Published every tick: made once, only their values change (building them cost 14 us a tick).
        self.command_msg = Float64MultiArray()
        self.velocity_msg = JointState(name=list(self.arm.joint_names))
        self.velocity_msg.header.frame_id = self.arm.base_frame
        self.move_to_service = self.create_service(MoveTo, '~/move_to', self._on_move_to, callback_group=group)
        self._introspect(self.p['service_introspection'])
        self.create_service(Trigger, '~/stop', self._on_stop, callback_group=group)
        self.add_on_set_parameters_callback(self._on_parameters)
        self.loop.start(self._control_loop)
        self.get_logger().info(
            f"{self.arm.name}: {self.arm.n} joints {list(self.arm.joint_names)}, {self.arm.kind} task, "
            f"{self.p['rate']:g} Hz, weighting '{self.p['algorithm']}'")

    # --- parameters -----------------------------------------------------------------------------
    def _declare_parameters(self):
        n = self.arm.n
        d = partial(declare, self)
        d('rate', 100.0, 'Control loop rate, Hz: a command per joint_states message, at most this often '
                         '(joint_states that come faster are thinned out); this often without joint_states.',
          1.0, 2000.0)
        d('status_rate', 10.0, 'Rate of ~/status, Hz.', 0.1, 100.0)
        d('algorithm', 'graded', f"Reach-avoidance weighting: {', '.join(ALGORITHMS)}.")
        d('abig', ABIG, 'ABIG: weight of a joint at (tolerance, tolerance_release) or graded toward '
                         '(graded) its reach limit.', 1.0, 1e6)
        d('tolerance', TOLERANCE, 'Width of the zone near a reach limit, rad (algorithms '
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
        d('singular_condition', SINGULAR_CONDITION, 'Condition number of J A^-1 J^T above which a step is singular.',
          10.0, 1e16)
        d('hard_limits', True, 'A move_to plan that passes a reach limit fails (LIMIT_VIOLATED) and is not executed.')
        d('fallback', 'joint_space', "When the paper's straight line fails (passes a limit, singular, not converged): "
                                     'joint_space moves to joint angles inside the limits that reach the target '
                                     '(hand path not straight); none answers the failure.')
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
        if p['fallback'] not in FALLBACKS:
            raise ValueError(f"fallback must be one of {', '.join(FALLBACKS)} (got {p['fallback']!r})")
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
        return SetParametersResult(successful=True)  # the control loop reads rate and status_rate each period

    def _introspect(self, state):
        self.move_to_service.configure_introspection(self.get_clock(), qos_profile_services_default,
                                                     INTROSPECTION[state])

    # --- inputs ---------------------------------------------------------------------------------
    def _now(self):
        """The node's clock (ROS time), s; without making an rclpy Time (5x the cost, twice a tick)."""
        return self.clock_handle.get_now().nanoseconds * 1e-9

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
        """Keep the joints of a joint_states message; False when it is refused."""
        q, problem = self.joints.read(msg)
        problem = problem or self._stamp_problem(msg.header.stamp)
        if problem:
            self._reject('joint_states', problem)
            return False
        self.q, self.q_stamp, self.q_header_stamp = q, self._now(), msg.header.stamp
        self.q_header_time = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        return True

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
    def _control_loop(self, loop):
        """The body of the control loop thread: a tick per joint_states message, at most `rate` a second.

        A tick is due every period (1 / rate); a message that arrives less than half a period
        before its due time is computed at once, a later one waits for the next due time (it
        thins joint_states that come faster than `rate`).  Half a period after the due time
        without any message, the loop ticks with the last one: stale inputs still stop the arm.
        """
        clock = time.monotonic
        due = status_due = clock()
        handlers = {self.twist_sub: self._on_twist, self.pose_sub: self._on_pose}
        while not loop.closing:
            slack = 0.5 / self.p['rate']
            ready = loop.wait(min(due + slack, status_due) - clock())
            if loop.closing:
                break
            self.woke = time.time_ns()
            fresh = False
            for subscription in ready:
                if subscription is self.joint_state_sub:
                    for msg, info in take_all(subscription):
                        if self._on_joint_state(msg):
                            fresh, self.q_received = True, info['received_timestamp']
                else:
                    for msg, _ in take_all(subscription):
                        handlers[subscription](msg)
            now = clock()
            if now >= due + slack or (fresh and now >= due - slack):
                self._tick(now)
                due = max(due + 2.0 * slack, now + slack)  # no burst of ticks to catch up after a pause
            if now >= status_due:
                self._publish_status()
                status_due = max(status_due + 1.0 / self.p['status_rate'], now)

    def _tick(self, tick):
        ticks = self.ticks
        ticks.append(tick)
        while tick - ticks[0] > 1.0:
            ticks.popleft()
        self.last = self._control(self._now())
        self._publish(self.last.rates, self.q_header_stamp)
        if self.q_received:  # the first tick of this joint_states message
            published = time.time_ns()
            self.latency[self.latency_count % LATENCY_TICKS] = published - self.q_received, published - self.woke
            self.latency_count += 1
            self.q_received = 0

    def latency_report(self):
        """joint_states received -> command published over the last ticks (and the part after waking): for the log."""
        n = min(self.latency_count, LATENCY_TICKS)
        if n == 0:
            return 'control loop: no joint_states'
        (p50, w50), (p99, w99), (top, wtop) = np.percentile(self.latency[:n], [50, 99, 100], axis=0) * 1e-6
        return (f'control loop: {self.latency_count} joint_states computed; received -> command published '
                f'over the last {n}: p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {top:.3f} ms; of which woken -> '
                f'published: p50 {w50:.3f} ms, p99 {w99:.3f} ms, max {wtop:.3f} ms')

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
        ex = self.execution  # read once: ~/stop (executor thread) may end it meanwhile
        if ex is not None:
            self.mode = Status.MODE_TRAJECTORY
            return self._execute(ex, q, now)
        command = self.command
        if command is None:
            self.mode = Status.MODE_IDLE
            return self.servo.stop(q, Code.OK, 'idle')
        self.mode = command.mode
        if now - command.stamp > p['command_timeout']:
            return self.servo.stop(q, Code.STALE_COMMAND, f'command stale for {now - command.stamp:.3f} s > '
                                                          f"{p['command_timeout']} s; zero velocity")
        if command.mode == Status.MODE_TWIST:
            return self.servo.twist(q, command.value)
        return self.servo.pose(q, command.value, p['goal_position_tolerance'], p['goal_orientation_tolerance'])

    def _execute(self, ex, q, now):
        t = now - ex.start
        q_ref, w_ref = ex.path.sample(t)
        out = self.servo.track(q, q_ref, w_ref)
        if t >= ex.path.duration:
            linear, angular = self._hand_errors(q, ex.target)
            if linear <= self.p['goal_position_tolerance'] and angular <= self.p['goal_orientation_tolerance']:
                self._finish_execution(Code.OK, f'reached the target in {t:.3f} s', ex)
                return self.servo.stop(q, Code.OK, 'move_to reached the target')
            if now > ex.deadline:
                self._finish_execution(Code.EXECUTION_FAILED, f'not at the target {t:.3f} s after the start: '
                                                              f'errors {linear:.3g} m, {angular:.3g} rad', ex)
                return self.servo.stop(q, Code.EXECUTION_FAILED, 'move_to did not settle at the target')
        return out

    def _hand_errors(self, q, target):
        return hand_errors(self.arm, forward_kinematics(self.arm, q), target)

    def _finish_execution(self, code, message, ex=None):
        """End the executing move_to (only `ex`, when given) and wake the coroutine waiting for it."""
        with self.execution_lock:
            current = self.execution
            if current is None or (ex is not None and current is not ex):
                return
            current.code, current.message = code, message
            self.execution = None
        current.done.set_result(code)
        executor = self.executor
        if executor is not None:
            executor.wake()  # from the loop thread: the executor resumes the waiting move_to now

    def _publish(self, rates, stamp=None):
        """Publish joint rates; the JointState carries the stamp of the joint_states they came from."""
        limits = self.servo.settings.velocity_limits
        if not (np.all(np.isfinite(rates)) and np.all(np.abs(rates) <= limits * (1.0 + 1e-9))):
            self.get_logger().error(f'refused to publish rates {rates}; zero instead')  # last line of defence
            rates = np.zeros(self.arm.n)
        values = rates.tolist()
        command, velocity = self.command_msg, self.velocity_msg
        command.data = values
        self.command_pub.publish(command)
        velocity.velocity = values
        velocity.header.stamp = stamp or self.get_clock().now().to_msg()
        self.velocity_pub.publish(velocity)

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
                           p['hard_limits'], p['damping'], p['singular_condition'], p['fallback'])
        return (result, target), result.code, result.message

    async def _on_move_to(self, request, response):
        started = time.perf_counter()
        planned, code, message = self._plan_request(request)
        response.code, response.message = int(code), message
        if planned is None:
            response.success = False
            return response
        result, target = planned
        planned_at = time.perf_counter()
        timed = fill_plan_response(response, self.arm, result, self.servo.settings.velocity_limits,
                                   self.p['trajectory_speed_scale'])
        self.get_logger().debug(f'move_to: planned in {(planned_at - started) * 1e3:.3f} ms, response filled in '
                                f'{(time.perf_counter() - planned_at) * 1e3:.3f} ms')  # for bench/service_round_trip.py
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

    def alive(self):
        """False once the control loop has failed (node_support.spin then stops the node)."""
        return not self.loop.failed

    def halt(self):
        """Stop the control loop, then command zero velocity once (a velocity controller holds the last command)."""
        self.loop.stop()
        self._publish(np.zeros(self.arm.n))
        self.get_logger().info(self.latency_report())


def fill_plan_response(response, arm, result, velocity_limits, speed_scale):
    """Put a goal-move result into a MoveTo response: the timed trajectory, hand path, errors; returns the timing."""
    timed = time_waypoints(result.positions, velocity_limits, speed_scale)
    response.trajectory = trajectory_msg(arm.joint_names, timed)
    response.trajectory.header.frame_id = arm.base_frame
    response.hand_path = pose_msgs(result.hand_path, result.hand_rotations)
    response.position_error, response.orientation_error = result.position_error, result.orientation_error
    response.nr_iterations = result.nr_iterations
    response.max_path_deviation = result.max_path_deviation
    response.limit_margins = result.limit_margins.tolist()
    response.success = result.reached
    return timed


def main(args=None):
    """Entry point of `ros2 run krpm_ros rrl_node`."""
    sys.exit(spin(RRLNode, args=args))
