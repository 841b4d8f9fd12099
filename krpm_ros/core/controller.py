"""The decisions of rrl_node without ROS: which input counts, which command is live, when the arm stops.

As moveit_servo's node only stores the latest messages and asks its servo for the next
command, rrl_node converts each message into arrays and poses and hands them to a
Controller, which keeps the latest joint state and command, judges their stamps and age (the checks
are core/inputs.py's), runs a move_to plan to its end (core/execution.py), counts refused inputs
(core/inputs.py Refusals), computes each period's ServoOutput (core/servo.py), passes it through the
pipeline (core/pipeline.py: acceleration limit, reach limit, guards, the command interface's message),
and gives the status code.  The control
loop thread calls joint_state(s), twist, pose and next_command (a tick, whole); the executor thread
calls configure, plan, execute, stop and pause.
"""

import time
from dataclasses import dataclass
from functools import partial
from enum import IntEnum
from typing import Callable, Mapping, Sequence

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.collision import ADD, REMOVE, obstacles_from, path_contact
from krpm_ros.core.execution import Execution, ExecutionSlot, controller_end
from krpm_ros.core.frames import BASE, frame_index, pose_to_base, twist_to_base
from krpm_ros.core.goal_move import GoalMoveResult, goal_move, joint_move, reach_problem
from krpm_ros.core.inputs import (Reading, Refusals, named_joint_values, request_weighting, stamp_problem,
                                  unitless_scaled)
from krpm_ros.core.joint_commands import COMMAND_INTERFACES, JointCommand
from krpm_ros.core.kinematics import Pose, forward_kinematics, hand_errors
from krpm_ros.core.loop_statistics import LoopStatistics
from krpm_ros.core.parameters import RRL_NODE, check
from krpm_ros.core.pipeline import TickState, pipeline_for
from krpm_ros.core.servo import Servo, ServoOutput, ServoSettings
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import TimedPath, time_waypoints

SLOW_SHARE = 0.9  # a control loop below this share of `rate` over the last second is reported (SLOW_LOOP)
BAD_INPUT_TIME = 1.0  # s the status reports BAD_INPUT after a refused input
# Outputs that stop the arm at once, past acceleration_limits: the arm is lost (no fresh joint_states to
# ramp from) or the rates computed are not finite.  Every other stop ramps down.
STOP_AT_ONCE = (Code.NO_JOINT_STATE, Code.STALE_JOINT_STATE, Code.INVALID_REQUEST)


class Mode(IntEnum):
    """What drives the arm: the MODE_* numbers of krpm_interfaces/msg/Status."""

    IDLE = 0
    TWIST = 1
    POSE = 2
    TRAJECTORY = 3
    PAUSED = 4
    JOINT_JOG = 5


@dataclass
class Command:
    """The latest command: a task velocity (TWIST), a target Pose (POSE) or joint rates (JOINT_JOG)."""

    mode: Mode
    value: object
    stamp: float  # node clock, s
    frame: int = BASE  # TWIST: the index in Arm.frames of the frame of value, turned into the base frame each tick
    lasts: float | None = None  # s it holds (a jog's displacements over its duration); None: command_timeout


@dataclass
class StatusReport:
    """What ~/status says: the last ServoOutput, the mode, and the code and message to report."""

    output: ServoOutput
    mode: Mode
    code: Code
    message: str
    loop_rate: float  # Hz over the last second
    bad_messages: int


@dataclass(frozen=True)
class TickCommand:
    """What one control tick publishes (Controller.next_command), checked; read-only, safe to share.

    rates: (n,) rad/s, for ~/joint_command; None while paused (nothing is published).
    command: the message for the command interface; None: nothing this period.
    problems: what the last-line checks refused, for the node to log as errors.
    """

    rates: np.ndarray | None
    command: JointCommand | None
    problems: tuple = ()


class Controller:
    """Latest inputs in, the joint rates of each period and the status out.

    arm: the arm driven.  parameters: {name: value} of every rrl_node parameter (RRL_NODE).
    now: the node's clock, s (ROS time: stamps, ages, executions); monotonic: the clock of
    the loop statistics and warning throttles.
    """

    def __init__(self, arm: Arm, parameters: Mapping[str, object], now: Callable[[], float],
                 monotonic: Callable[[], float] = time.monotonic):
        self.arm = arm
        self.now, self.monotonic = now, monotonic
        self.parameters = dict(parameters)
        # The servo controls the task axes of the task_axes parameter: its arm has only those rows
        self.servo = Servo(arm.controlling(self.parameters['task_axes']), self.settings_for(self.parameters))
        # The stages after the servo, to the message for the arm (command_interface is read-only: fixed at start)
        self.pipeline = pipeline_for(arm, self.parameters['command_interface'])
        self.scene = {}  # collision_object id: its Obstacles
        self.tick_state = None  # the last tick's TickState: the command of next_command is shaped with it
        self.refused = ()  # what the last tick's rate stages refused, for the log
        self.q = None
        self.q_stamp = -np.inf  # node clock when the last joint_states was accepted
        self.q_header_time = 0.0  # s, the stamp of the last accepted joint_states
        self.command = None
        self.executions = ExecutionSlot()  # the executing move_to
        self.mode = Mode.IDLE
        self.paused = False  # ~/pause: nothing is published, commands and move_to are refused
        self.stopped = None  # (code, message) of the last stream's end, for the next status to say once
        self.last = self.servo.stop(arm.default_positions, Code.NO_JOINT_STATE, 'no joint_states yet')
        self.refusals = Refusals(monotonic)
        self.statistics = LoopStatistics()

    # --- parameters ----------------------------------------------------------------------------
    def settings_for(self, values: Mapping[str, object]) -> ServoSettings:
        """The servo settings of parameter values, checked.

        Args:
            values: {name: value} of every rrl_node parameter.
        Returns:
            The settings; raises ValueError (or TypeError) naming a bad value, the core's checks first.
        """
        settings = ServoSettings.from_parameters(values)
        check(RRL_NODE, values, self.arm)
        self.arm.controlling(values['task_axes'])
        return settings

    def configure(self, values: Mapping[str, object]) -> None:
        """Take new parameter values (checked before with settings_for).

        Args:
            values: {name: value} of every rrl_node parameter.
        """
        self.servo.settings = self.settings_for(values)
        self.servo.arm = self.arm.controlling(values['task_axes'])
        self.parameters = dict(values)  # the loop reads rate, timeouts and tolerances each tick

    # --- inputs ---------------------------------------------------------------------------------
    def reject(self, topic: str, problem: str) -> str | None:
        """Count a refused input; the warning to log, or None (core/inputs.py Refusals: throttled per topic).

        Args:
            topic: the input it came on.
            problem: why it was refused.
        """
        return self.refusals.reject(topic, problem)

    def joint_states(self, readings: Sequence[Reading], taken: float = 0.0) -> tuple[int | None, list[str]]:
        """Take the joint_states messages that came since the last take, oldest first; keep the newest good one.

        Each is refused when unreadable, or for its stamp (core/inputs.py stamp_problem): too old or in the
        future when it arrived, or older than the one before it.  A backlog in the node's own queue never makes a
        message stale: its age is judged at its arrival, from the middleware's receive time.

        Args:
            readings: what each message said, oldest first.
            taken: the system clock when they were taken from the queue, s (0: unknown: judged now).
        Returns:
            (the index in readings of the message kept, or None; the warnings to log); nothing is
            kept, and nothing counted as refused, while the node's clock is at zero (use_sim_time
            before the first /clock).
        """
        now = self.now()  # one clock read a take: there is one a tick at the control rate
        if now == 0.0:  # sim time before the first /clock: no age to judge it by, not a bad message
            return None, []
        # The stamp a message must not be older than: the one before it in this take, or the last kept while it
        # is fresh (after a stale spell, a publisher restarted with an older clock is taken)
        timeout = self.parameters['joint_state_timeout']
        fresh = now - self.q_stamp <= timeout
        warnings, newest, latest = [], None, self.q_header_time if fresh else -np.inf
        for index, reading in enumerate(readings):
            problem = reading.problem or stamp_problem(reading, latest, now, taken, timeout)
            if problem:
                warnings.append(self.reject('joint_states', problem))
                continue
            newest, latest = index, reading.stamp or latest
        if newest is not None:
            reading = readings[newest]
            self.q, self.q_stamp, self.q_header_time = reading.q, now, reading.stamp
        return newest, [w for w in warnings if w]

    def joint_state(self, q: np.ndarray | None, problem: str | None, stamp: float) -> tuple[bool, str | None]:
        """Take one joint_states message (joint_states with a batch of one).

        Args:
            q: (n,) joint angles, rad, or None when the message was unreadable.
            problem: why it was unreadable, or None.
            stamp: its header stamp, s (0: unstamped).
        Returns:
            (accepted, the warning to log or None).
        """
        kept, warnings = self.joint_states([Reading(q, problem, stamp)])
        return kept is not None, warnings[0] if warnings else None

    def twist(self, v: np.ndarray | None, problem: str | None, frame_id: str = '') -> str | None:
        """Take a hand velocity command.

        Args:
            v: the task velocity (m/s, rad/s), or None when the message was refused.
            problem: why it was refused, or None.
            frame_id: the frame of v, one of the chain's (core.frames); '' is the base frame.
        Returns:
            The warning to log, or None.
        """
        frame = None
        if not problem:
            frame, problem = frame_index(self.arm, frame_id)
        p, arm = self.parameters, self.arm
        if not problem and p['command_in_type'] == 'unitless':
            k = arm.translation_dim
            v, problem = unitless_scaled(v, np.r_[np.full(k, p['scale_linear']),
                                                  np.full(arm.m - k, p['scale_rotational'])])
        if problem:
            return self.reject('twist_cmd', problem)
        return self._command(Mode.TWIST, v, frame)

    def pose(self, target: Pose | None, problem: str | None, frame_id: str = '') -> str | None:
        """Take a hand target to servo to (refused when no joint angles could reach it).

        Args:
            target: the hand pose, or None when the message was refused.
            problem: why it was refused, or None.
            frame_id: the frame of target, one of the chain's (core.frames), placed at the latest
                joint angles; '' is the base frame.
        Returns:
            The warning to log, or None.
        """
        frame, q = None, self.q  # read once: the loop writes it
        if not problem:
            frame, problem = frame_index(self.arm, frame_id)
        if not problem and frame != BASE:
            if q is None:
                problem = f"no joint_states yet to place frame '{frame_id}'"
            else:
                target = pose_to_base(self.arm, q, frame, target)
        problem = problem or reach_problem(self.arm, target)
        if problem:
            return self.reject('pose_cmd', problem)
        return self._command(Mode.POSE, target)

    def joint_jog(self, names: list[str], velocities: Sequence[float], displacements: Sequence[float] = (),
                  duration: float = 0.0) -> str | None:
        """Take a jog of named joints (control_msgs/JointJog, as MoveIt Servo): the joints not named hold.

        Rates are a stream, as a twist (each holds for command_timeout); displacements are one command,
        moved at displacement / duration for `duration` s (the acceleration limits' ramps in and out shift it).

        Args:
            names: joint names, each one of the arm's.
            velocities: their rates, rad/s, one per name; or empty, with...
            displacements: their steps, rad, one per name (with `duration` > 0).
            duration: s.
        Returns:
            The warning to log, or None; refused are unknown or repeated names, a count of values
            other than of names, NaN or infinite values, both velocities and displacements, and
            displacements without a duration.
        """
        lasts, values = None, np.asarray(velocities, dtype=float)
        if len(displacements):
            if len(velocities):
                return self.reject('joint_jog', 'both velocities and displacements: give one of them')
            if not (np.isfinite(duration) and duration > 0.0):
                return self.reject('joint_jog', f'displacements need a duration > 0 s to move them in, not {duration}')
            lasts, values = float(duration), np.asarray(displacements, dtype=float) / duration
        rates, problem = named_joint_values(self.arm.joint_names, names, values, np.zeros(self.arm.n),
                                            'velocities' if lasts is None else 'displacements')
        if not problem and self.parameters['command_in_type'] == 'unitless' and lasts is None:
            rates, problem = unitless_scaled(rates, np.full(self.arm.n, self.parameters['scale_joint']))
        if problem:
            return self.reject('joint_jog', problem)
        return self._command(Mode.JOINT_JOG, rates, lasts=lasts)

    def posture(self, names: list[str], positions: np.ndarray) -> tuple[list[float] | None, str | None]:
        """The `posture` parameter a ~/posture message asks for: the named joints' angles, the current
        posture for the others (checked as the parameter when it is set).

        Args:
            names: joint names, each one of the arm's.
            positions: their preferred angles, rad, one per name.
        Returns:
            (the new posture, None), or (None, the warning to log): unknown or repeated names, a count of
            positions other than of names, NaN or infinite positions.
        """
        posture, problem = named_joint_values(self.arm.joint_names, names, positions, self.parameters['posture'],
                                              'positions')
        if problem:
            return None, self.reject('posture', problem)
        return posture.tolist(), None

    def collision_object(self, object_id: str, operation: int, frame_id: str, primitives: Sequence[tuple],
                         poses: Sequence[tuple]) -> str | None:
        """Take a scene object (collision_object, krpm_interfaces/CollisionObject): its latest primitives are
        kept by id and checked from the next tick on; REMOVE drops them.  A bad object changes nothing.

        Args:
            object_id: its id.
            operation: ADD (0) or REMOVE (1).
            frame_id: the frame of its poses, one of the chain's ('' is the base).
            primitives: (SolidPrimitive type, dimensions) of each.
            poses: (position (3,), quaternion x, y, z, w) of each.
        Returns:
            The warning to log (naming the id and the reason), or None.
        """
        if operation == REMOVE:
            self.scene.pop(object_id, None)
        elif operation == ADD:
            obstacles, problem = obstacles_from(self.arm, object_id, frame_id, primitives, poses)
            if problem:
                return self.reject('collision_object', f"object '{object_id}' refused: {problem}")
            self.scene[object_id] = obstacles
        else:
            return self.reject('collision_object', f"object '{object_id}' refused: operation {operation} is not "
                                                   f'ADD ({ADD}) or REMOVE ({REMOVE})')
        self.pipeline.collisions.scene([o for kept in self.scene.values() for o in kept])
        if operation == ADD:  # a removed object can only free the path
            self._check_execution_ahead()
        return None

    def _check_execution_ahead(self) -> None:
        """After a scene change: an executing move_to whose path ahead now comes nearer than
        collision_halt_distance to an obstacle ends IN_COLLISION, as MoveIt's trajectory execution stops a
        path that a scene update invalidates.  The arm then ramps down (velocity), holds where it is
        (position), or the controller's goal is canceled (trajectory): the last two send the plan's angles,
        which the collision stage's slowing of the rates cannot reach."""
        ex, q, contact = self.execution, self.q, self._contact()
        if ex is None or q is None or contact is None:
            return
        ahead = np.vstack([q, ex.ahead(self.now())])  # from where the arm is (it lags the reference)
        if (found := contact(ahead)) is not None:
            _, pair, distance = found
            self._finish(Code.IN_COLLISION, f'the scene changed: the plan ahead passes {pair} at '
                                            f'{1e3 * distance:.1f} mm (< collision_halt_distance): stopped', ex)

    @property
    def obstacles(self) -> tuple:
        """The scene's obstacles checked now (core.collision.Obstacle), every collision_object's."""
        return self.pipeline.collisions.model.scene_arrays.obstacles

    def _command(self, mode, value, frame=BASE, lasts=None):
        if self.paused:
            return self.refusals.throttled('pause', 'paused: command ignored (call ~/pause with data false to resume)')
        if self.execution is not None:
            return self.refusals.throttled('move_to', f'executing move_to: command ignored ({mode.name.lower()}; '
                                                      'call ~/stop to abort)')
        self.command, self.stopped = Command(mode, value, self.now(), frame, lasts), None
        return None

    # --- control --------------------------------------------------------------------------------
    def tick(self, tick: float) -> ServoOutput | None:
        """The joint rates of this period, through the pipeline's rate stages (core/pipeline.py); also kept
        as `last` for the status.

        Args:
            tick: monotonic time of the tick, s (the loop rate is counted from these).
        Returns:
            The ServoOutput to publish, or None while paused: publish nothing (another controller
            may drive the arm), and the next motion starts from rest.
        """
        self.statistics.ticked(tick)
        paused = self.paused  # read once: ~/pause (executor thread) may change it meanwhile
        now, p = self.now(), self.parameters
        out = self._control(now, paused)
        if paused:
            self.pipeline.reset()
            self.last, self.refused = out, ()
            return None
        period = 1.0 / p['rate']
        self.tick_state = TickState(
            self.q, tick, now, period, self.servo.settings, p['halt_messages'],
            self.mode in (Mode.TWIST, Mode.POSE, Mode.TRAJECTORY, Mode.JOINT_JOG), self.execution,
            out.code in STOP_AT_ONCE, *self.pipeline.since_last(tick, period))
        self.last, self.refused = self.pipeline.rates(self.tick_state, out)
        return self.last

    def _control(self, now, paused):
        q, p = self.q, self.parameters
        if q is None:
            self.mode = Mode.IDLE
            return self.servo.stop(self.arm.default_positions, Code.NO_JOINT_STATE, 'no joint_states yet')
        if now - self.q_stamp > p['joint_state_timeout']:
            message = f"joint_states stale for {now - self.q_stamp:.3f} s > {p['joint_state_timeout']} s"
            self._finish(Code.EXECUTION_FAILED, f'arm lost: {message}')
            self.mode = Mode.IDLE
            return self.servo.stop(q, Code.STALE_JOINT_STATE, f'{message}; zero velocity')
        if paused:
            self.mode = Mode.PAUSED
            return self.servo.stop(q, Code.PAUSED, 'paused by ~/pause: publishing nothing')
        ex = self.execution  # read once: ~/stop (executor thread) may end it meanwhile
        if ex is not None:
            self.mode = Mode.TRAJECTORY
            return self._execute(ex, q, now)
        command = self.command
        if command is None:
            self.mode = Mode.IDLE
            return self.servo.stop(q, Code.OK, 'idle')
        latched = command.mode == Mode.POSE and p['latch_pose']  # a goal until reached: no stream needed
        if command.lasts is not None and now - command.stamp > command.lasts:  # a displacement jog, done
            self.stopped = (Code.OK, f'joint_jog displacements done: their duration {command.lasts:g} s is over')
            self.command, self.mode = None, Mode.IDLE
            return self.servo.stop(q, Code.OK, 'idle')
        if command.lasts is None and now - command.stamp > p['command_timeout'] and not latched:
            self.stopped = (Code.STALE_COMMAND,  # the stream stopped: idle, saying why once
                            f'stopped: {command.mode.name.lower()} stale for {now - command.stamp:.3f} s > '
                            f"command_timeout {p['command_timeout']} s")
            self.command, self.mode = None, Mode.IDLE
            return self.servo.stop(q, Code.OK, 'idle')
        self.mode = command.mode
        if command.mode == Mode.TWIST:
            task = self.servo.arm.task_index  # the controlled axes of the twist in the base frame
            return self.servo.twist(q, twist_to_base(self.arm, q, command.frame, command.value)[task])
        if command.mode == Mode.JOINT_JOG:
            return self.servo.jog(q, command.value)
        out = self.servo.pose(q, command.value, p['goal_position_tolerance'], p['goal_orientation_tolerance'])
        # reached and stopped there (a hand crossing the target would ramp down past it): idle, said once
        if latched and out.at_target and np.abs(self.pipeline.sent).max(initial=0.0) <= p['goal_stopped_velocity']:
            self.stopped = (Code.OK, f'pose goal reached in {now - command.stamp:.3f} s')
            self.command, self.mode = None, Mode.IDLE
        return out

    def _execute(self, ex, q, now):
        q_ref, w_ref, _ = ex.reference(now)
        out = self.servo.track(q, q_ref, w_ref)
        p = self.parameters
        ending = ex.ending(now, self.hand_errors(ex.target, ex.arm), (p['goal_position_tolerance'],
                                                               p['goal_orientation_tolerance']),
                           float(np.abs(self.pipeline.sent).max(initial=0.0)), p['goal_stopped_velocity'])
        if ending is None:
            return out
        self._finish(*ending, ex)
        if ending[0] == Code.OK:
            return self.servo.stop(q, Code.OK, 'move_to reached the target')
        return self.servo.stop(q, Code.EXECUTION_FAILED, 'move_to did not settle at the target')

    @property
    def execution(self) -> Execution | None:
        """The executing move_to, or None."""
        return self.executions.current

    def hand_errors(self, target: Pose, arm: Arm | None = None) -> tuple[float, float]:
        """Distance and rotation angle of the hand, at the latest joint angles, from `target`.

        Args:
            target: the hand pose.
            arm: the arm with the task axes to measure in (an Execution's); None: every axis.
        Returns:
            (m, rad), over the task axes.
        """
        return hand_errors(arm or self.arm, forward_kinematics(self.arm, self.q), target)

    def hand_pose(self) -> Pose | None:
        """The hand pose at the latest accepted joint angles (forward kinematics).

        Returns:
            The Pose in the base frame, or None before the first joint_states.
        """
        q = self.q  # read once: the loop writes it
        return None if q is None else forward_kinematics(self.arm, q)

    def _finish(self, code, message, ex=None):
        """End the executing move_to (only `ex`, when given) and tell whoever waits for it."""
        self.executions.finish(code, message, ex)

    # --- loop statistics and status -------------------------------------------------------------
    def status(self) -> StatusReport:
        """Mode, code and message for ~/status: the last output's, unless it is OK and a command stream
        stopped since the last status (STALE_COMMAND, said once), an input was refused in the last
        BAD_INPUT_TIME (BAD_INPUT) or the loop runs slow (SLOW_LOOP).

        Returns:
            The report.
        """
        out, mode, rate = self.last, self.mode, self.parameters['rate']  # read once: the loop writes them
        loop_rate, span = self.statistics.rate()
        refusals = self.refusals
        code, message = out.code, out.message
        if code == Code.OK:  # nothing wrong with the control: say what else is
            bad_time, bad_text = refusals.last
            if self.stopped is not None and mode == Mode.IDLE:
                (code, message), self.stopped = self.stopped, None
            elif self.monotonic() - bad_time < BAD_INPUT_TIME:
                code, message = Code.BAD_INPUT, f'{bad_text} ({refusals.count} since start)'
            elif span > 0.5 and loop_rate < SLOW_SHARE * rate:
                code, message = Code.SLOW_LOOP, (f'control loop at {loop_rate:.1f} Hz < {SLOW_SHARE:.0%} of '
                                                 f'rate {rate:g} Hz (CPU overloaded?)')
        return StatusReport(out, mode, code, message, loop_rate, refusals.count)

    # --- move_to --------------------------------------------------------------------------------
    def plan(self, target: Pose | None, problem: str | None, steps: int, algorithm: str = '', abig: float = 0.0,
             tolerance: float = 0.0, joint_names: Sequence[str] = (), joint_positions: Sequence[float] = (),
             task_axes: str = '') -> tuple[GoalMoveResult | None, Code, str]:
        """The goal move of a move_to request from the latest joint angles: to the hand target (eqs. 12-13),
        or with a joint goal along a straight line in joint space (goal_move.joint_move).

        Args:
            target: the hand pose, or None when the request's target is not a pose (or a joint goal is given).
            problem: why it is not, or None.
            steps: s, the straight-line steps.
            algorithm, abig, tolerance: the weighting; '' or 0 for the parameter's value.
            joint_names, joint_positions: a joint goal instead of the target: the named joints' angles (rad),
                the others where they are; no names: one angle per joint, in the arm's order.  Empty: none.
            task_axes: the target's axes to reach (Arm.controlling); '': the parameter's.
        Returns:
            (result, its code and message), or (None, code, message) when it cannot be planned.
        """
        p = self.parameters
        if self.paused:
            return None, Code.PAUSED, 'paused: move_to refused (call ~/pause with data false to resume)'
        joint_goal = len(joint_names) > 0 or len(joint_positions) > 0
        if problem and not joint_goal:
            return None, Code.INVALID_REQUEST, f'target: {problem}'
        weighting, code, message = request_weighting(p, steps, algorithm, abig, tolerance)
        if weighting is None:
            return None, code, message
        q = self.q
        if q is None or self.now() - self.q_stamp > p['joint_state_timeout']:
            code = Code.NO_JOINT_STATE if q is None else Code.STALE_JOINT_STATE
            return None, code, 'no fresh joint_states to plan from'
        if joint_goal:
            names = list(joint_names) or list(self.arm.joint_names)
            goal, problem = named_joint_values(self.arm.joint_names, names, np.asarray(joint_positions, dtype=float),
                                               q, 'joint_positions')
            try:
                result = None if problem else joint_move(self.arm, q, goal, int(steps), self._contact())
            except ValueError as e:  # outside the reach limits
                problem = str(e)
            if problem:
                return None, Code.INVALID_REQUEST, f'joint goal: {problem}'
        else:
            try:
                arm = self.arm.controlling(task_axes or p['task_axes'])
            except ValueError as e:
                return None, Code.INVALID_REQUEST, str(e)
            result = goal_move(arm, q, target, int(steps), weighting, p['nr_tolerance'], p['nr_max_iterations'],
                               p['hard_limits'], p['damping'], p['singular_condition'], p['fallback'], self._contact())
        return result, result.code, result.message

    def _contact(self) -> Callable[[np.ndarray], tuple | None] | None:
        """The collision check of a plan's path (core.collision.path_contact: its rows and between them, nearer
        than collision_halt_distance to an obstacle or to the arm itself), or None with check_collisions off
        or nothing to collide with."""
        model = self.pipeline.collisions.model
        if not self.parameters['check_collisions'] or model.checks_nothing():
            return None
        return partial(path_contact, model, clearance=self.parameters['collision_halt_distance'])

    def timed(self, result: GoalMoveResult) -> TimedPath:
        """A plan's joint path timed for execution: each segment at trajectory_speed_scale of the velocity
        limits, starting and stopping at rest within the acceleration limits (core/trajectory.py).

        Args:
            result: the goal move (plan).
        Returns:
            The TimedPath, its times from the start.
        """
        s = self.servo.settings
        return time_waypoints(result.positions, s.velocity_limits, self.parameters['trajectory_speed_scale'],
                              acceleration_limits=s.acceleration_limits, jerk_limits=s.jerk_limits)

    def execute(self, path: TimedPath, target: Pose, finished: Callable[[], None],
                task_axes: Sequence[str] = ()) -> Execution | None:
        """Drive the arm along a timed plan; twist and pose commands are ignored until it ends.

        Args:
            path: the timed plan.
            target: the hand pose it must reach (within the goal tolerances).
            finished: called once when it ends (reached, failed, arm lost or stopped), with its
                code and message set on the Execution.
            task_axes: the axes of the target it must reach (the plan's GoalMoveResult.task_axes); empty: all.
        Returns:
            The Execution, or None when one is running already (BUSY).
        """
        by_controller = bool(COMMAND_INTERFACES[self.parameters['command_interface']].action)
        ex = self.executions.start(path, target, self.now(), self.parameters['execution_timeout'], finished,
                                   self.arm.controlling(' '.join(task_axes)), by_controller)
        if ex is not None:
            self.command = None
        return ex

    def progress(self) -> tuple[float, float, float, Code] | None:
        """How the executing move_to goes, for the feedback of the ~/move_to action.

        Returns:
            (the share of the plan's duration elapsed, 0..1; the hand's distance, m, and rotation, rad,
            from the target; the code of the last period), or None when no move_to executes.
        """
        ex, q = self.execution, self.q  # read once: the loop may end the execution meanwhile
        if ex is None or q is None:
            return None
        return (ex.elapsed_share(self.now()), *hand_errors(ex.arm, forward_kinematics(self.arm, q), ex.target),
                self.last.code)

    def controller_ended(self, ex: Execution, accepted: bool, status: str, code: str, words: str) -> None:
        """The trajectory controller's answer to the goal of `ex`'s plan: it ends `ex`, unless it ended already
        (stopped: its goal canceled).  Args as core.execution.controller_end's."""
        self._finish(*controller_end(accepted, status, code, words), ex)

    def stop(self, reason: str = 'stopped by ~/stop') -> bool:
        """~/stop (or a cancelled move_to action goal): drop the command and abort an executing move_to.

        Args:
            reason: the aborted move_to's message.
        Returns:
            Whether a move_to was aborted.
        """
        was = self.executions.finish(Code.ABORTED, reason)
        self.command = None
        return was

    def pause(self, paused: bool) -> str:
        """~/pause: stop publishing (aborting an executing move_to) or resume.

        Either way the command is dropped: after a resume only a fresh command moves the arm, its
        rates computed from the joint_states of then.

        Args:
            paused: True to pause, False to resume.
        Returns:
            What changed, for the service's response.
        """
        was = self.paused
        self.paused, self.command, self.stopped = paused, None, None
        if paused:
            self._finish(Code.ABORTED, 'paused')
        if paused == was:
            return 'paused already' if paused else 'not paused'
        return 'paused: publishing nothing' if paused else 'resumed: a fresh command moves the arm'

    def last_command(self) -> np.ndarray | None:
        """The rates to publish once when the node shuts down (a velocity controller holds the last command).

        Returns:
            Zero rates, (n,) rad/s, or None while paused (another controller may drive the arm).
        """
        return None if self.paused else np.zeros(self.arm.n)

    def next_command(self, now: float) -> TickCommand:
        """One control tick, whole: the rates through the pipeline (tick), then the command interface's
        message, checked (core/pipeline.py: rates not finite or over their limits become zero, angles not
        finite or outside the reach limits are not sent).

        Args:
            now: s, the loop's monotonic clock.
        Returns:
            The TickCommand.
        """
        out = self.tick(now)
        if out is None:
            return TickCommand(None, None)
        command, refused = self.pipeline.command(self.tick_state, out.rates)
        rates = out.rates.copy()
        rates.flags.writeable = False
        return TickCommand(rates, command, self.refused + refused)
