"""The stages a control tick's joint rates pass through after the servo, to the message for the arm.

Assembled in one place, `pipeline_for`, in this order:

    Servo (core/servo.py): eq. 8 (the joints at their reach limits held) or joint-space tracking,
                           velocity scaling, singular slowing
      -> AvoidCollisions (core/collision_avoidance.py): near an obstacle or itself, the redundancy steers clear
      -> AccelerationLimit: each rate changes by at most acceleration_limits * dt (with jerk_limits: ruckig's
                            jerk-limited profile)
      -> ReachLimit: a joint faster than its braking bound brakes back onto it; none passes its reach limit
      -> SlowForCollisions (core/collision_avoidance.py): closing on a collision, slowed, halted before it
      -> RateGuard: rates not finite or over the velocity limits become zero, said as an error
      -> the command interface's CommandShaper (core/joint_commands.py): rates -> a JointCommand
      -> ReachGuard: angles not finite or outside the reach limits are not sent, said as an error

A rate stage is any object with two calls:

    stage(state: TickState, rates) -> Step    the rates on, and what it did (for ~/status or the log; a code)
    stage.reset()                              forget the motion (paused: another controller may move the arm)

The rates the last tick sent in the end, and the time since, are the Pipeline's (state.previous,
state.dt): a stage that limits their change starts from what the arm was commanded, not from its own
output, which a later stage may have changed.

A new stage is a class with those two calls (core/stage.py), its test, and one line in pipeline_for.  Its
place in the list is its order: a guard comes last.
"""

from dataclasses import replace
from typing import Sequence

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.collision_avoidance import AvoidCollisions, CollisionCheck, SlowForCollisions
from krpm_ros.core.hard_limits import brake_to_reach
from krpm_ros.core.jerk import JerkLimitedRates, JerkLimitedTracking
from krpm_ros.core.joint_commands import VELOCITY, CommandShaper, JointCommand, shaper_for, within_reach
from krpm_ros.core.servo import ServoOutput, limit_rate_change, within_limits
from krpm_ros.core.stage import RateStage, Step, TickState


class AccelerationLimit:
    """Each rate changed from the last tick's (state.previous) by at most acceleration_limits * state.dt
    (limit_rate_change: one factor, direction kept); with jerk_limits, along ruckig's jerk-limited profile
    from the last ticks' rates and their acceleration (core/jerk.py): to the servo's rates, or while a
    plan executes, onto the plan's angles and rates (JerkLimitedTracking).  A stop at once is taken as it
    is.  Should ruckig find no profile, the tick takes the acceleration-only step."""

    def __init__(self):
        self.jerk_limited = None  # core.jerk.JerkLimitedRates, made when jerk limits are first set
        self.tracking = None  # core.jerk.JerkLimitedTracking, made for the first plan executed with them
        self.before, self.before_dt = None, 0.0  # the rates sent two ticks ago and the dt after them
        self.made = None  # (rates, their acceleration) of the last jerk-limited output

    def __call__(self, state: TickState, rates: np.ndarray) -> Step:
        before, before_dt = self.before, self.before_dt
        self.before, self.before_dt = state.previous, state.elapsed
        if state.at_once:
            self.before = self.made = None  # stopped at once: the next tick starts at rest, not decelerating
            return Step(rates)
        jerks = state.settings.jerk_limits
        profile = None if jerks is None else self._jerk_limited(state, rates, before, before_dt)
        if profile is None:
            self.made = None
            limited, share = limit_rate_change(state.previous, rates, state.settings.acceleration_limits, state.dt)
            if share >= 1.0:
                return Step(rates)  # the servo's own array: the output goes on unchanged, not copied
        else:
            limited, reached = profile
            close = np.abs(limited - rates).max() <= 1e-12
            self.made = (rates if close else limited, reached)
            if close:
                return Step(rates)
        limits = 'acceleration_limits' if profile is None else 'acceleration_limits and jerk_limits'
        return Step(limited, f'ramping down by {limits}' if not rates.any() else f'rate change limited by {limits}')

    def _jerk_limited(self, state, rates, before, before_dt):
        """(the rates, their acceleration) of ruckig's profile for this tick, or None when it finds none."""
        jerks = state.settings.jerk_limits
        acceleration = self._acceleration(state.previous, before, before_dt)
        if state.execution is not None and state.q is not None:  # a plan: onto its reference state
            if self.tracking is None:
                self.tracking = JerkLimitedTracking(len(rates))
            q_ref, w_ref, _ = state.execution.reference(state.now)
            limited = self.tracking.next(state.q, state.previous, acceleration, q_ref, w_ref,
                                         state.settings.velocity_limits, state.settings.acceleration_limits,
                                         jerks, state.elapsed, state.period)
            return None if limited is None else (limited, self.tracking.acceleration(state.period))
        if self.jerk_limited is None:
            self.jerk_limited = JerkLimitedRates(len(rates))
        return self.jerk_limited.next(state.previous, acceleration, rates, state.settings.acceleration_limits,
                                      jerks, state.elapsed)

    def _acceleration(self, previous, before, before_dt):
        """The acceleration of the rates sent last: the profile's own when they are what it made (the
        profile goes on), else their average over the last period (a later stage changed them)."""
        if self.made is not None and np.array_equal(self.made[0], previous):
            return self.made[1]
        if before is None or before_dt <= 0.0:
            return np.zeros_like(previous)
        return (previous - before) / before_dt

    def reset(self) -> None:
        self.before, self.before_dt, self.made = None, 0.0, None
        if self.tracking is not None:
            self.tracking.reset()


class ReachLimit:
    """No joint past its reach limit, whatever the path (twist, pose, jog, move_to, a ramp): a joint faster
    than its braking bound brakes back onto it within its acceleration limit, and no rate takes its joint
    past its limit within the next period (hard_limits.brake_to_reach).  The servo plans the braking (the
    RRL holds the joints and has the others do the task; a jog and a tracked plan brake); this is the last
    line, for what the acceleration limit's one factor, a lagging arm or a late tick would carry on."""

    def __init__(self, arm: Arm):
        self.arm = arm

    def __call__(self, state: TickState, rates: np.ndarray) -> Step:
        if state.q is None:
            return Step(rates)
        arm, limits = self.arm, state.settings.hard_limits
        cut, any_cut = brake_to_reach(rates, state.previous, state.q, arm.lower, arm.upper, limits.accelerations,
                                      state.period, state.dt)
        if not any_cut:
            return Step(rates)
        names = ', '.join(name for name, a, b in zip(arm.joint_names, cut, rates) if a != b)
        return Step(cut, f'{names} braking for the reach limit')

    def reset(self) -> None:
        pass


class RateGuard:
    """The last line for rates, which a servo that works never needs: not finite or over the velocity
    limits (to rounding), they become zero."""

    def __call__(self, state: TickState, rates: np.ndarray) -> Step:
        if within_limits(rates, state.settings.velocity_limits):
            return Step(rates)
        return Step(np.zeros_like(rates), refused=f'refused to publish rates {rates}; zero instead')

    def reset(self) -> None:
        pass


class ReachGuard:
    """The last line for angles (position and trajectory interfaces): not finite or outside the reach
    limits, the command is not sent."""

    def __init__(self, arm: Arm):
        self.lower, self.upper = arm.lower, arm.upper

    def __call__(self, command: JointCommand | None) -> tuple[JointCommand | None, str]:
        """(the command, or None: not sent; the refusal, '' when none)."""
        if command is None or command.interface == VELOCITY:
            return command, ''
        angles = command.path.positions if command.path is not None else command.values
        if within_reach(angles, self.lower, self.upper):
            return command, ''
        return None, f'refused to publish joint angles outside the reach limits or NaN: {angles}'


class Pipeline:
    """The rate stages, then the command interface's shaping and the reach guard.  It keeps what the last
    tick sent in the end (the stages' state.previous: a limit on the change of the rates starts from what
    the arm was commanded, whichever stage changed it last) and when."""

    def __init__(self, stages: Sequence[RateStage], shaper: CommandShaper, guard: ReachGuard,
                 collisions: CollisionCheck | None = None):
        self.stages, self.shaper, self.guard = tuple(stages), shaper, guard
        self.collisions = collisions  # the stages' collision check, whose scene the controller sets
        self.rest = np.zeros(shaper.arm.n)
        self.sent = self.rest  # (n,) the rates the last tick sent (rest after a reset)
        self.last_tick = None  # monotonic time of the last tick, s; None after a reset

    def since_last(self, tick: float, period: float) -> tuple[np.ndarray, float, float]:
        """What this tick's state needs of the last tick (TickState.previous, .dt and .elapsed).

        Args:
            tick: the loop's monotonic clock, s.  period: 1 / rate, s.
        Returns:
            (the rates the last tick sent, s since it at most a period, s since it).
        """
        elapsed = period if self.last_tick is None else max(tick - self.last_tick, 1e-9)
        return self.sent, min(elapsed, period), elapsed

    def rates(self, state: TickState, out: ServoOutput) -> tuple[ServoOutput, tuple[str, ...]]:
        """The servo's output through every rate stage.

        Args:
            state: this tick's (its previous and dt from since_last).
            out: the servo's output.
        Returns:
            (the output with the final rates, the stages' notes added to its message; the refusals to log).
        """
        rates, notes, refused, code = out.rates, [], [], out.code
        for stage in self.stages:
            step = stage(state, rates)
            rates = step.rates
            if step.note:
                notes.append(step.note)
            if step.refused:
                refused.append(step.refused)
            if step.code is not None:
                code = step.code
        self.sent, self.last_tick = (self.rest if state.at_once else rates), state.tick
        if rates is out.rates and not notes:
            return out, tuple(refused)
        message = '; '.join(filter(None, (out.message, *notes)))
        return replace(out, rates=rates, message=message, code=code), tuple(refused)

    def command(self, state: TickState, rates: np.ndarray) -> tuple[JointCommand | None, tuple[str, ...]]:
        """The message for the command interface, checked.

        Args:
            state: this tick's.
            rates: (n,) the final rates, rad/s.
        Returns:
            (the JointCommand, or None: publish nothing; the refusals to log).
        """
        command = self.shaper.shape(rates, state.q, state.moving, state.now, state.period, state.execution,
                                    state.halt_messages)
        command, refused = self.guard(command)
        return command, (refused,) if refused else ()

    def reset(self) -> None:
        """Forget the motion (paused: another controller may move the arm); the next starts from rest, from
        where the arm is."""
        self.sent, self.last_tick = self.rest, None
        for stage in self.stages:
            stage.reset()
        self.shaper.reset()


def pipeline_for(arm: Arm, interface: str) -> Pipeline:
    """The pipeline of rrl_node for an arm and a command interface (core/joint_commands.py COMMAND_INTERFACES).

    Args:
        arm: the arm driven.
        interface: 'velocity', 'position' or 'trajectory'.
    Returns:
        The Pipeline.
    """
    collisions = CollisionCheck(arm)
    return Pipeline([AvoidCollisions(arm, collisions), AccelerationLimit(), ReachLimit(arm),
                     SlowForCollisions(collisions), RateGuard()], shaper_for(arm, interface), ReachGuard(arm),
                    collisions)
