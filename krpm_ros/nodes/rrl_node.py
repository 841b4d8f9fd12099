"""rrl_node: the optimal resolved rate law (eq. 8) driving an arm over ROS 2.

Subscribes  joint_states (sensor_msgs/JointState), ~/twist_cmd (geometry_msgs/TwistStamped),
            ~/pose_cmd (geometry_msgs/PoseStamped), in a frame of the arm's chain (krpm_ros.core.frames),
            ~/joint_jog (control_msgs/JointJog: velocities, or displacements over a duration),
            ~/posture (sensor_msgs/JointState: names + position, sets the `posture` parameter),
            collision_object (krpm_interfaces/CollisionObject: the scene's obstacles, by id)
Publishes   on command_interface's topic: velocity_controller/commands or position_controller/commands
            (std_msgs/Float64MultiArray: ros2_control's JointGroupVelocityController, forward_command_controller)
            or joint_trajectory_controller/joint_trajectory (trajectory_msgs/JointTrajectory),
            ~/joint_command (sensor_msgs/JointState, velocity),
            ~/status (krpm_interfaces/Status), ~/hand_pose (geometry_msgs/PoseStamped: the forward
            kinematics of the latest joint_states, each status period), ~/markers
            (visualization_msgs/MarkerArray, krpm_ros.core.markers' shapes, `marker_rate` a second)
Services    ~/move_to (krpm_interfaces/MoveTo), ~/stop (std_srvs/Trigger), ~/pause (std_srvs/SetBool:
            true publishes no command until false, as moveit_servo's pause_servo)
Actions     ~/move_to (krpm_interfaces/action/MoveTo, krpm_ros.nodes.move_to_action: the service's
            request and response as goal and result, with feedback; one goal at a time, cancel stops the arm);
            client of joint_trajectory_controller/follow_joint_trajectory (control_msgs/action/
            FollowJointTrajectory, command_interface trajectory: an executed move_to's plan,
            krpm_ros.nodes.plan_goals)
The parameters are those of krpm_ros.core.parameters (ARM, RRL_NODE), documented in config/rrl_node.yaml.
Until it can drive the arm, ~/status says why (mode idle, code NO_JOINT_STATE) and the services
refuse with that reason: with robot_description_topic true it waits for the URDF on
robot_description and declares the per-joint parameters once the arm is known; when the compiled
core is missing or stale for this install (krpm_ros.core.warm_up.cache_ready), it compiles it in a
thread first.
The decisions are krpm_ros.core.controller's: this node declares, converts and publishes.

The control loop runs in a thread of its own (krpm_ros.nodes.message_loop), off the executor: it
takes joint_states, twist_cmd, pose_cmd and joint_jog itself, computes a command per joint_states
message (at most `rate` a second, when krpm_ros.core.schedule says) and publishes ~/status.  ~/joint_command and
~/markers are published only while someone subscribes.  Services and parameters
run in the executor of the main thread.  On shutdown the node logs its latency.
"""

import sys
import threading
import time

import numpy as np
from control_msgs.msg import JointJog
from geometry_msgs.msg import PoseStamped, TwistStamped
from krpm_interfaces.msg import CollisionObject, Status
from krpm_interfaces.srv import MoveTo
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidHandle
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data, qos_profile_services_default
from rclpy.service_introspection import ServiceIntrospectionState
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header
from visualization_msgs.msg import Marker, MarkerArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from krpm_ros.core.controller import Controller
from krpm_ros.core.inputs import Reading
from krpm_ros.core.joint_commands import COMMAND_INTERFACES, JointCommand
from krpm_ros.core.markers import Trail, obstacle_shapes, scene
from krpm_ros.core.parameters import RRL_NODE, converted
from krpm_ros.core.schedule import LoopSchedule
from krpm_ros.core.status import Code
from krpm_ros.core.warm_up import cache_folder, kernels, uncached_kernels, warm_up
from krpm_ros.nodes.conversions import (JointStateReader, collision_object_from_msg, fill_plan_response, jog_from_msg,
                                        marker_array, pose_from_msg, pose_to_msg, trajectory_msg, twist_to_task)
from krpm_ros.nodes.fixed_cdr import Float64MultiArrayEncoder, JointStateDecoder, JointStateEncoder
from krpm_ros.nodes.message_loop import MessageLoop, take_all
from krpm_ros.nodes.move_to_action import MoveToActionServer
from krpm_ros.nodes.plan_goals import PlanGoals
from krpm_ros.nodes.support import LoopNode, declare, spin, take_typed

# Sensor-data QoS (best effort: it hears every publisher), deeper than its 5: a loaded machine may hold the
# loop back for several messages (50: 10 ms of joint_states at 5 kHz), and every one is checked.
SCENE_QOS = 100  # collision_object: reliable, volatile, as MoveIt publishes it; deep enough for a scene at once
JOINT_STATES_QOS = QoSProfile(depth=50, history=qos_profile_sensor_data.history,
                              reliability=qos_profile_sensor_data.reliability,
                              durability=qos_profile_sensor_data.durability)
SHUTDOWN_ACK_TIMEOUT = 1.0  # s: how long shutdown waits for the subscribers to acknowledge the zero command
NO_ARM = 'waiting for robot_description (the URDF topic, transient local, as robot_state_publisher publishes it)'
COMPILING = 'compiling the core (numba kernels, not cached for this install); the control loop starts when done'
WAITING = 'waiting for the numba cache lock (another process compiles the core); then loading it'
INTROSPECTION = {name: getattr(ServiceIntrospectionState, name.upper())
                 for name in RRL_NODE['service_introspection'].choices}


class RRLNode(LoopNode):
    """Resolved-rate control of a redundant arm: twist and pose servoing, goal moves."""

    def __init__(self):
        super().__init__('rrl_node')
        self.controller = None  # made with the arm (at once, or when robot_description comes: _start)
        # The executor runs the services in the main thread; an executing move_to waits there as a
        # coroutine, not a blocked thread, so the group must be reentrant.
        self.group = group = ReentrantCallbackGroup()
        # QoS-event handlers would be waitables of the executor's wait set; the loop's entities go without:
        # a best-effort subscription and volatile reliable publishers are compatible with any peer.
        self.quiet_pub = PublisherEventCallbacks(use_default_callbacks=False)
        self.status_pub = self.create_publisher(Status, '~/status', 10, event_callbacks=self.quiet_pub)
        self.move_to_service = self.create_service(MoveTo, '~/move_to', self._on_move_to, callback_group=group)
        self.create_service(Trigger, '~/stop', self._on_stop, callback_group=group)
        self.create_service(SetBool, '~/pause', self._on_pause, callback_group=group)
        self.move_to_action = MoveToActionServer(self, group)
        self.not_ready = self.waiting = None  # why the node cannot drive the arm yet; its ~/status timer
        self.warm_up_thread = None  # compiling the core, or waiting for the process that compiles it
        if self.arm is None:
            self._wait(NO_ARM)
        self.when_arm(self._start)

    def _wait(self, reason):
        """Until _run: ~/status says `reason` each status period and the services refuse with it."""
        self.not_ready = reason
        if self.waiting is None:
            self.waiting = self.create_timer(1.0 / RRL_NODE['status_rate'].default, self._publish_waiting)

    def _refusal(self):
        """Why a service cannot be served now, or None."""
        return None if self.not_ready is None else f'not ready: {self.not_ready}'

    def _start(self):
        """Everything that needs the arm: parameters, controller, publishers; the loop once the core is compiled."""
        self.controller = Controller(self.arm, declare(self, RRL_NODE, self.arm), self.now)
        p = self.controller.parameters
        self.interface = COMMAND_INTERFACES[p['command_interface']]
        self.command_pub = self.create_publisher(JointTrajectory if self.interface.trajectory else Float64MultiArray,
                                                 self.interface.topic, 10, event_callbacks=self.quiet_pub)
        # an executed plan goes to the controller's action, which says how it ended
        self.plan_goals = PlanGoals(self, self.interface.action, self.group) if self.interface.action else None
        # ~/joint_command is published only while heard: the executor follows its subscriber count (matched events)
        self.joint_command_heard = False
        self.velocity_pub = self.create_publisher(
            JointState, '~/joint_command', 10, event_callbacks=PublisherEventCallbacks(
                matched=self._on_joint_command_matched, use_default_callbacks=False))
        self.hand_pose_pub = self.create_publisher(PoseStamped, '~/hand_pose', 10, event_callbacks=self.quiet_pub)
        self.encode_velocity = JointStateEncoder(self.arm.joint_names, self.arm.base_frame, filled=('velocity',))
        self.encode_array = Float64MultiArrayEncoder(self.arm.n)  # the velocity and position commands
        self._introspect(p['service_introspection'])
        # ~/markers are built on a timer only while heard (matched events): an idle executor does not wake
        self.markers_heard, self.marker_timer, self.markers_drawn = False, None, 0
        self.markers_pub = self.create_publisher(MarkerArray, '~/markers', 10, event_callbacks=PublisherEventCallbacks(
            matched=self._on_markers_matched, use_default_callbacks=False))
        self.trail, self.shown_plan = Trail(), (None, ())  # the loop adds to the trail; shown_plan: (target, hand path)
        take_typed(self, RRL_NODE)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_subscription(JointState, '~/posture', self._on_posture, 10)
        self.create_subscription(CollisionObject, 'collision_object', self._on_collision_object, SCENE_QOS)
        loaded = warm_up(self.arm, load_only=True)  # at once, when the cache is complete and nobody compiles
        if loaded is not None:
            self._run(loaded)
            return
        missing = uncached_kernels()
        if missing:
            self.get_logger().warning(
                f'the compiled core is missing or stale for this install ({len(missing)} of {len(kernels())} kernels '
                f'not cached in {cache_folder(missing[0])}): compiling it now, about a second per kernel (under a '
                f'minute on most machines); meanwhile ~/status says so and the services refuse. colcon build '
                f'compiles it for the installed package (setup.py), or run: python -m krpm_ros.core.warm_up')
        # In a thread, so that ~/status says what the node waits for: the cache lock (another process compiles)
        # or the compiler
        self._wait(COMPILING if missing else WAITING)
        warmed = []  # the WarmUp, or the error: from the warm-up thread to the executor's
        done = self.create_guard_condition(lambda: self._warmed(warmed[0], done))
        self.warm_up_thread = threading.Thread(target=self._warm_up, args=(warmed, done), name='warm up the core',
                                               daemon=True)
        self.warm_up_thread.start()

    def _warm_up(self, warmed, done):
        """The warm-up thread: warm_up, then wake the executor (_warmed) with its WarmUp or its error."""
        def waiting(holder):
            who = 'another process' if holder is None else f'process {holder}'
            self.not_ready = f'waiting for {who}, which compiles the core (numba cache lock); then loading it'
            self.get_logger().info(self.not_ready)

        def compiling():
            self.not_ready = COMPILING
        try:
            warmed.append(warm_up(self.arm, waiting, compiling))
        except Exception as e:  # any: said by _warmed, which stops the node
            warmed.append(e)
        try:
            done.trigger()
        except InvalidHandle:  # the node was destroyed meanwhile (stopped while warming up): nobody to tell
            pass

    def _warmed(self, result, done):
        """In the executor: the warm-up thread is done; start the loop, or stop the node if compiling failed."""
        self.destroy_guard_condition(done)
        if isinstance(result, Exception):
            self.start_failure = f'compiling the core failed: {result!r}'  # alive() is False: spin stops, exit 1
            self.get_logger().error(self.start_failure)
            return
        self._run(result)

    def unfinished(self):
        """What the warm-up thread does while it runs (in numba's compiler, or waiting for its lock), else None
        (see support.spin)."""
        thread = self.warm_up_thread
        return None if thread is None or not thread.is_alive() else self.not_ready

    def _run(self, warmed):
        """The loop's subscriptions, then the loop (after warm_up: the loop never waits for the compiler).

        Args:
            warmed: what warm_up did.
        """
        if warmed.compiled:
            self.get_logger().info(f'compiled the core in {warmed.seconds:.1f} s ({warmed.compiled} kernel '
                                   'signatures; first start after an install or edit)')
        p = self.controller.parameters
        self.joints = JointStateReader(self.arm.joint_names)
        self.q_header_stamp = None  # (sec, nanosec) of the last accepted joint_states: the stamp of its commands
        self.q_received = self.woke = 0  # ns: the latest joint_states arrived, the loop woke up

        self.loop = MessageLoop(self, 'control loop')
        quiet_sub = SubscriptionEventCallbacks(use_default_callbacks=False)
        # joint_states and the two commands as CDR bytes (nodes/fixed_cdr.py): no message objects per tick
        self.joint_state_sub = self.loop.subscribe(JointState, 'joint_states', JOINT_STATES_QOS,
                                                   event_callbacks=quiet_sub, raw=True)
        self.decode_joint_state = JointStateDecoder(arrays=('position',))  # JointStateReader reads no more
        # The commands wake the loop and are taken as they come: one taken later could act after a ~/stop
        self.twist_sub = self.loop.subscribe(TwistStamped, '~/twist_cmd', 10)
        self.pose_sub = self.loop.subscribe(PoseStamped, '~/pose_cmd', 10)
        self.jog_sub = self.loop.subscribe(JointJog, '~/joint_jog', 10)
        if self.waiting is not None:
            self.destroy_timer(self.waiting)
        self.not_ready = self.waiting = None
        self.loop.start(self._control_loop)
        self.get_logger().info(
            f"{self.arm.name}: {self.arm.n} joints {list(self.arm.joint_names)}, {self.arm.kind} task, "
            f"{p['rate']:g} Hz, weighting '{p['algorithm']}'")

    def _publish_waiting(self):
        msg = Status(mode=Status.MODE_IDLE, code=int(Code.NO_JOINT_STATE), message=self.not_ready)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)

    # --- parameters: refused in the first callback, applied in the second (after rclpy set them) --
    def _changed(self, changes):
        """Every parameter's value with the changes; ValueError for a change of a wrong type."""
        return {**self.controller.parameters, **converted(RRL_NODE, {c.name: c.value for c in changes
                                                                      if c.name in RRL_NODE})}

    def _check_parameters(self, changes):
        try:
            self.controller.settings_for(self._changed(changes))
        except (ValueError, TypeError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, changes):
        self.controller.configure(self._changed(changes))  # the loop reads rate and status_rate each period
        if any(c.name == 'service_introspection' for c in changes):
            self._introspect(self.controller.parameters['service_introspection'])
        if any(c.name == 'marker_rate' for c in changes):
            self._time_markers()

    def _introspect(self, state):
        self.move_to_service.configure_introspection(self.get_clock(), qos_profile_services_default,
                                                     INTROSPECTION[state])

    # --- inputs ---------------------------------------------------------------------------------
    def _warn(self, warning):
        if warning:  # the controller throttles them
            self.get_logger().warning(warning)

    def _on_joint_states(self, taken):
        """Hand the joint_states messages taken (CDR bytes and the middleware's info, oldest first) to the
        controller, which keeps the newest good one; its info, or None when none was kept."""
        stamps, readings = [], []
        for raw, info in taken:
            msg = self.decode_joint_state(raw)
            stamps.append((msg.sec, msg.nanosec))
            readings.append(Reading(*self.joints.read(msg), msg.sec + msg.nanosec * 1e-9,
                                    info['source_timestamp'] * 1e-9, info['received_timestamp'] * 1e-9))
        kept, warnings = self.controller.joint_states(readings, time.time())
        for warning in warnings:
            self._warn(warning)
        if kept is None:
            return None
        self.q_header_stamp = stamps[kept]
        return taken[kept][1]

    def _on_twist(self, msg):
        self._warn(self.controller.twist(*twist_to_task(self.arm, msg), msg.header.frame_id))

    def _on_pose(self, msg):
        self._warn(self.controller.pose(*pose_from_msg(msg.pose), msg.header.frame_id))

    def _on_joint_jog(self, msg):
        self._warn(self.controller.joint_jog(*jog_from_msg(msg)))

    def _on_collision_object(self, msg):
        self._warn(self.controller.collision_object(*collision_object_from_msg(msg)))

    def _on_posture(self, msg):
        """A preferred posture for the null space: set as the `posture` parameter, checked as any set is."""
        posture, warning = self.controller.posture(list(msg.name), np.asarray(msg.position, dtype=float))
        if posture is None:
            self._warn(warning)
            return
        result = self.set_parameters([Parameter('posture', Parameter.Type.DOUBLE_ARRAY, posture)])[0]
        if not result.successful:
            self._warn(f'posture ignored: {result.reason}')

    # --- control loop ---------------------------------------------------------------------------
    def _control_loop(self, loop):
        """The body of the control loop thread: a tick per joint_states message, at most `rate` a second,
        and ~/status each status period, when krpm_ros.core.schedule says."""
        clock = time.monotonic
        schedule = LoopSchedule(clock(), lambda: self.controller.parameters)
        skip = (self.joint_state_sub,)
        handlers = {self.twist_sub: self._on_twist, self.pose_sub: self._on_pose, self.jog_sub: self._on_joint_jog}
        while not loop.closing:
            until, sleep_through = schedule.wake()
            ready = loop.wait(until - clock(), skip if sleep_through else ())
            if loop.closing:
                break
            self.woke = time.time_ns()
            if sleep_through or self.joint_state_sub in ready:
                if (taken := take_all(self.joint_state_sub)) and (info := self._on_joint_states(taken)):
                    self.q_received = info['received_timestamp']
                    schedule.accepted(self.q_received)
            for subscription in ready:
                if subscription is not self.joint_state_sub:
                    for msg, _ in take_all(subscription):
                        handlers[subscription](msg)
            now = clock()
            tick, status = schedule.decide(now, sleep_through)
            if tick:
                self._tick(now)
            if status:
                self._publish_status()

    def _tick(self, now):
        result = self.controller.next_command(now)
        for problem in result.problems:
            self.get_logger().error(problem)
        sent = self._send(result.command)
        if result.rates is not None:  # None while paused: another controller may drive the arm
            # ~/joint_command: not for nobody (each publish costs a few wake-ups of the middleware's threads)
            if self.joint_command_heard:
                self._publish(result.rates, self.q_header_stamp)
            if sent and self.q_received:  # the first command of this joint_states message (none once halted)
                self.controller.statistics.record_latency(self.q_received, self.woke, time.time_ns())
        self.q_received = 0

    def _send(self, command):
        """Publish a JointCommand (checked by the controller) on the interface's topic, nothing for None;
        whether it was published."""
        if command is None:
            return False
        if command.values is None and self.plan_goals is not None:  # a move_to's plan: a goal of the action
            if (ex := self.controller.execution) is not None:
                self.plan_goals.send(ex, command.path)
            return True
        if self.interface.trajectory:  # header stamp 0: start on receipt, as moveit_servo sends it
            msg = trajectory_msg(self.arm.joint_names, command.path)
            if command.values is not None:  # a servoing point: its rates
                msg.points[-1].velocities = command.values.tolist()
            self.command_pub.publish(msg)
        else:  # velocity: rates, position: angles
            self.command_pub.publish(self.encode_array(command.values))
        return True

    def _publish(self, rates, stamp=None):
        """Publish joint rates on ~/joint_command, with the stamp of the joint_states they came from."""
        sec, nanosec = stamp or divmod(self.clock_handle.get_now().nanoseconds, 1_000_000_000)
        self.velocity_pub.publish(self.encode_velocity(sec, nanosec, rates))

    def _on_joint_command_matched(self, info):
        self.joint_command_heard = info.current_count > 0

    def _publish_status(self):
        report = self.controller.status()
        out, message = report.output, report.message
        if report.code == Code.NO_JOINT_STATE:  # is it the arm, the topic's name, or the QoS? the graph says
            sub = self.joint_state_sub
            message += f' ({sub.get_publisher_count()} publisher(s) of {sub.topic_name} matched)'
        msg = Status(mode=int(report.mode), code=int(report.code), message=message,
                     algorithm=self.controller.parameters['algorithm'], joint_names=list(self.arm.joint_names),
                     weights=out.weights.tolist(), limit_margins=out.limit_margins.tolist(),
                     velocities=out.rates.tolist(), condition=float(out.condition), scale=float(out.scale),
                     bad_messages=report.bad_messages, loop_rate=report.loop_rate)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.arm.base_frame
        self.status_pub.publish(msg)
        hand = self.controller.hand_pose()
        if hand is not None:  # stamped as the joint_states it is the forward kinematics of
            self.trail.add(hand.position)
            pose = PoseStamped(pose=pose_to_msg(*hand))
            pose.header.frame_id = self.arm.base_frame
            pose.header.stamp.sec, pose.header.stamp.nanosec = self.q_header_stamp
            self.hand_pose_pub.publish(pose)

    # --- markers (executor thread) --------------------------------------------------------------
    def _on_markers_matched(self, info):
        self.markers_heard = info.current_count > 0
        self._time_markers()

    def _time_markers(self):
        """A timer at marker_rate while ~/markers has subscribers, none otherwise."""
        if self.marker_timer is not None:
            self.destroy_timer(self.marker_timer)
        rate = self.controller.parameters['marker_rate']
        self.marker_timer = self.create_timer(1.0 / rate, self._publish_markers) if rate > 0 and self.markers_heard \
            else None

    def _publish_markers(self):
        q, out = self.controller.q, self.controller.last  # read once: the loop writes them
        if q is None:
            return
        target, plan = self.shown_plan
        shapes = scene(self.arm, q, out.weights, out.limit_margins, self.controller.parameters['tolerance'],
                       np.array(self.trail.points.copy()), target, plan)  # a copy: the loop appends meanwhile
        shapes += obstacle_shapes(self.arm, q, self.controller.obstacles)
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.arm.base_frame)
        markers = marker_array(shapes, header)
        if len(shapes) < self.markers_drawn:  # an obstacle removed: clear the viewer's copies first
            markers.markers.insert(0, Marker(header=header, action=Marker.DELETEALL))
        self.markers_drawn = len(shapes)
        self.markers_pub.publish(markers)

    # --- services -------------------------------------------------------------------------------
    def _on_stop(self, request, response):
        if refusal := self._refusal():
            response.success, response.message = False, refusal
            return response
        aborted = self.controller.stop()
        response.success, response.message = True, 'stopped' + (' (move_to aborted)' if aborted else '')
        return response

    def _on_pause(self, request, response):
        if refusal := self._refusal():
            response.success, response.message = False, refusal
            return response
        response.success, response.message = True, self.controller.pause(request.data)
        return response

    async def _on_move_to(self, request, response):
        if refusal := self._refusal():
            response.code, response.message = int(Code.NO_JOINT_STATE), refusal
            return response
        started = time.perf_counter()
        joint_goal = len(request.joint_names) > 0 or len(request.joint_positions) > 0
        target, problem = (None, None) if joint_goal else pose_from_msg(request.target)
        result, code, message = self.controller.plan(target, problem, request.steps, request.algorithm,
                                                     request.abig, request.tolerance, list(request.joint_names),
                                                     request.joint_positions, request.task_axes)
        response.code, response.message = int(code), message
        if result is None:
            return response  # success False
        planned_at = time.perf_counter()
        target = target or result.final_pose  # a joint goal's: where the joints take the hand
        self.shown_plan = (target.position, result.hand_path)  # for ~/markers
        timed = self.controller.timed(result)
        fill_plan_response(response, self.arm, result, timed, with_paths=not request.omit_trajectory)
        self.get_logger().debug(f'move_to: planned in {(planned_at - started) * 1e3:.3f} ms, response filled in '
                                f'{(time.perf_counter() - planned_at) * 1e3:.3f} ms')  # for bench/service_round_trip.py
        if not (result.reached and request.execute):
            return response
        if self.plan_goals is not None and not await self.plan_goals.ready():
            response.success, response.code = False, int(Code.EXECUTION_FAILED)
            response.message = (f'no action server {self.plan_goals.name} to execute the plan: is the '
                                'joint_trajectory_controller running (or remap the action)?')
            return response
        done = Future()
        execution = self.controller.execute(timed, target, lambda: self.wake(done), result.task_axes)
        if execution is None:
            response.success, response.code = False, int(Code.BUSY)
            response.message = 'busy: a move_to is executing (call ~/stop to abort it)'
            return response
        await done  # the control loop drives the arm and ends the execution (or the controller's action does)
        if self.plan_goals is not None and execution.code != Code.OK:
            self.plan_goals.cancel(execution)  # stopped: the controller holds the arm where it is
        response.success = execution.code == Code.OK
        response.code, response.message = int(execution.code), execution.message
        response.position_error, response.orientation_error = self.controller.hand_errors(target, execution.arm)
        return response

    def halt(self):
        """Stop the control loop, then command zero velocity once (a velocity controller holds the last command),
        unless paused (another controller may drive the arm)."""
        super().halt()
        if self.loop is not None:
            if (rates := self.controller.last_command()) is not None:
                self._publish(rates)
                if self.interface.stop_on_exit:
                    self._send(JointCommand(self.interface.name, rates))
                    # before the process exits and its participant is gone: the controller has it
                    if self.command_pub.wait_for_all_acked(Duration(seconds=SHUTDOWN_ACK_TIMEOUT)):
                        self.get_logger().info('zero velocity commanded on shutdown, acknowledged by every '
                                               'subscriber')
                    else:
                        self.get_logger().warning(
                            f'zero velocity commanded on shutdown, not acknowledged by every subscriber within '
                            f'{SHUTDOWN_ACK_TIMEOUT} s (gone already, or stopping too: a launch stops its nodes '
                            'together); the controller holds its last command until its own watchdog stops it')
            self.get_logger().info(self.controller.statistics.latency_report())


def main(args=None):
    """Entry point of `ros2 run krpm_ros rrl_node`."""
    sys.exit(spin(RRLNode, args=args))
