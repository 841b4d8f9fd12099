"""One control period of the servo: hand command in, safe joint rates out.

The calculation behind rrl_node, with no ROS in it (as MoveIt Servo splits
its servo calculation from its node): weights of the selected algorithm for
the latest joint angles, the RRL (eq. 8) for a hand velocity, for the error
to a hand target, or joint-space tracking of a planned trajectory, then one
uniform scale (direction kept) that brings every rate within its limit, and
a slow-down while the rates drive the arm toward a singular configuration.
"""

from dataclasses import dataclass, field, fields, replace
from typing import Mapping

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.goal_move import limit_margins, limit_margins_kernel
from krpm_ros.core.hard_limits import braking_bounds, scale_to_limits
from krpm_ros.core.kernels import compiled
from krpm_ros.core.kinematics import Pose, clamp_parts, forward_kinematics, part_norms, task_error
from krpm_ros.core.objectives import NullSpaceObjectives
from krpm_ros.core.parameters import RRL_NODE
from krpm_ros.core.rrl import HardLimits, rrl_step
from krpm_ros.core.singularity import STOP_AT, approach
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import FixedWeights, make_weighting


@dataclass(frozen=True)
class ServoSettings:
    """The tuning of a servo; its defaults are rrl_node's (krpm_ros.core.parameters.RRL_NODE).

    weighting: the reach-avoidance algorithm (krpm_ros.core.weighting).
    velocity_limits: (n,) largest joint rates, rad/s.
    acceleration_limits: (n,) largest change of the joint rates, rad/s^2 (inf: none); None for none.
    jerk_limits: (n,) largest change of the joint accelerations, rad/s^3 (inf: none); None when none is finite.
    max_linear_speed, max_angular_speed: largest hand speeds, m/s and rad/s.
    pose_gain: 1/s, hand velocity per unit of error when servoing to a pose.
    damping, singular_condition: passed to the RRL (krpm_ros.rrl.optimal_rrl).
    tracking_gain: 1/s, joint-space feedback when following a trajectory.
    speed_override: 0..1, the share of the commanded speed a twist, pose or jog moves at.
    period: the control period, s (1 / rrl_node's rate): how far a joint may go toward its reach limit.
    objectives: what twist and pose commands pursue in the null space of J (krpm_ros.core.objectives).
    check_collisions, self_collision_proximity_threshold, scene_collision_proximity_threshold,
    collision_halt_distance, collision_avoidance: the collision stages' (core/collision_avoidance.py).
    hard_limits: derived, what the RRL keeps (krpm_ros.core.hard_limits).
    """

    velocity_limits: np.ndarray
    weighting: object = field(default_factory=FixedWeights)
    max_linear_speed: float = RRL_NODE['max_linear_speed'].default
    max_angular_speed: float = RRL_NODE['max_angular_speed'].default
    pose_gain: float = RRL_NODE['pose_gain'].default
    damping: float = RRL_NODE['damping'].default
    singular_condition: float = RRL_NODE['singular_condition'].default
    tracking_gain: float = RRL_NODE['tracking_gain'].default
    speed_override: float = RRL_NODE['speed_override'].default
    acceleration_limits: np.ndarray = None
    jerk_limits: np.ndarray = None
    period: float = 1.0 / RRL_NODE['rate'].default
    objectives: NullSpaceObjectives = NullSpaceObjectives()
    check_collisions: bool = RRL_NODE['check_collisions'].default
    self_collision_proximity_threshold: float = RRL_NODE['self_collision_proximity_threshold'].default
    scene_collision_proximity_threshold: float = RRL_NODE['scene_collision_proximity_threshold'].default
    collision_halt_distance: float = RRL_NODE['collision_halt_distance'].default
    collision_avoidance: str = RRL_NODE['collision_avoidance'].default
    hard_limits: HardLimits = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        halt = self.collision_halt_distance
        for name in ('self_collision_proximity_threshold', 'scene_collision_proximity_threshold'):
            if not getattr(self, name) > halt:
                raise ValueError(f'{name} must be > collision_halt_distance {halt:g} m (got {getattr(self, name):g})')
        accelerations = (np.full(len(self.velocity_limits), np.inf) if self.acceleration_limits is None
                         else np.ascontiguousarray(self.acceleration_limits, dtype=float))
        object.__setattr__(self, 'hard_limits', HardLimits(
            np.ascontiguousarray(self.velocity_limits, dtype=float), accelerations, float(self.period)))

    @classmethod
    def from_parameters(cls, values: Mapping[str, object]) -> 'ServoSettings':
        """The settings of rrl_node's parameter values.

        Args:
            values: {name: value} of every parameter of RRL_NODE.
        Returns:
            The settings; raises ValueError naming a bad value (make_weighting's checks).
        """
        weighting = make_weighting(values['algorithm'], values['abig'], values['tolerance'], values['fixed_weights'])
        objectives = NullSpaceObjectives(values['posture_gain'], tuple(values['posture']),
                                         tuple(values['posture_weights']), values['manipulability_gain'],
                                         values['limit_distance_gain'])
        own = ('velocity_limits', 'acceleration_limits', 'jerk_limits', 'weighting', 'period', 'objectives',
               'hard_limits')
        scalars = {f.name: values[f.name] for f in fields(cls) if f.name not in own}
        jerks = np.array(values['jerk_limits'], dtype=float)
        return cls(np.array(values['velocity_limits'], dtype=float), weighting, **scalars,
                   acceleration_limits=np.array(values['acceleration_limits'], dtype=float),
                   jerk_limits=jerks if np.isfinite(jerks).any() else None,
                   period=1.0 / values['rate'], objectives=objectives)


@dataclass(frozen=True)
class ServoOutput:
    """Joint rates to command and what the servo knows about them; read-only (the status thread reads the
    last one), changed with dataclasses.replace."""

    rates: np.ndarray
    weights: np.ndarray
    limit_margins: np.ndarray
    condition: float = 1.0
    scale: float = 1.0
    code: Code = Code.OK
    message: str = ''
    at_target: bool = False  # pose(): the hand is within the tolerances of the target


@compiled
def limited_rates_kernel(rates: np.ndarray, velocity_limits: np.ndarray, q: np.ndarray, lower: np.ndarray,
                         upper: np.ndarray) -> tuple:
    """What Servo._limited computes for every command, in one compiled call (each numpy call of a
    control period costs several microseconds): the rates scale_to_limits, whether they are all finite,
    their signs, and the limit_margins of the joint angles q.

    Returns:
        (rates (n,), scale, finite, signs (n,), margins (n,)).
    """
    scaled, scale = scale_to_limits(rates, velocity_limits)
    finite, signs = True, np.empty_like(scaled)
    for i in range(scaled.shape[0]):
        finite = finite and np.isfinite(scaled[i])
        signs[i] = np.sign(scaled[i])
    return scaled, scale, finite, signs, limit_margins_kernel(q.reshape(1, q.shape[0]), lower, upper)


@compiled
def within_limits(rates: np.ndarray, limits: np.ndarray) -> bool:
    """Whether joint rates may be commanded: every w_i finite and |w_i| <= limit_i (to rounding).

    Args:
        rates: (n,) joint rates, rad/s.
        limits: (n,) largest joint rates, rad/s (finite).
    Returns:
        True when all are.

    Example:
        >>> within_limits(np.array([1.0, -0.5]), np.array([1.0, 1.0])), within_limits(np.array([np.nan]), np.ones(1))
        (True, False)
    """
    for i in range(rates.shape[0]):
        if not (np.isfinite(rates[i]) and abs(rates[i]) <= limits[i] * (1.0 + 1e-9)):
            return False
    return True


@compiled
def limit_rate_change(previous: np.ndarray, desired: np.ndarray, limits: np.ndarray,
                      dt: float) -> tuple[np.ndarray, float]:
    """Joint rates on the way from `previous` to `desired`, changed by at most limits_i dt per joint.

    w = w_prev + (w_des - w_prev) / max(1, max_i |w_des,i - w_prev,i| / (limit_i dt)): the whole change
    is scaled by one factor, so the rates move along the straight line to the desired ones and each
    joint's share of it is kept (clipping joint by joint would bend it, and so the hand motion J w).
    This is the first period of ruckig's time-optimal velocity-interface profile with phase
    synchronisation and no jerk limit (test/core/test_acceleration.py compares them), in closed
    form: it needs no state, and takes unlimited (inf) joints, which ruckig refuses.  Compiled: it runs
    every control period, and numpy's calls on n-vectors cost several times the arithmetic.

    Args:
        previous: (n,) the rates commanded last, rad/s (float arrays, as every kernel takes).
        desired: (n,) the rates wanted now, rad/s.
        limits: (n,) largest |change| / s of each rate, rad/s^2 (> 0; inf: none).
        dt: s since the last command, > 0.
    Returns:
        (the rates to command, the share in [0, 1] of the change made).

    Example:
        >>> rates, share = limit_rate_change(np.zeros(2), np.array([1.0, -0.5]), np.array([10.0, 10.0]), 0.01)
        >>> rates, float(share)
        (array([ 0.1 , -0.05]), 0.1)
    """
    change = desired - previous
    ratio = 0.0
    for i in range(change.shape[0]):
        ratio = max(ratio, abs(change[i]) / (limits[i] * dt))  # an inf limit allows any change
    if ratio <= 1.0:
        return desired.copy(), 1.0
    return previous + change / ratio, 1.0 / ratio


class Servo:
    """Joint rates for one control period, remembering the direction each joint last moved."""

    def __init__(self, arm: Arm, settings: ServoSettings):
        self.arm = arm
        self.settings = settings
        self.direction = np.zeros(arm.n)

    def stop(self, q: np.ndarray, code: Code, message: str, forget: bool = True) -> ServoOutput:
        """Zero rates (e.g. stale input), reported with a code; the last motion directions are forgotten.

        Args:
            q: (n,) joint angles, rad (for the limit margins).
            code, message: why the arm stops.
            forget: forget the directions (another controller may move the arm); False: the arm ramps down
                along them, and a weighting that reads them (graded) must see the same A next period.
        Returns:
            The ServoOutput with zero rates and A = I.
        """
        if forget:
            self.direction[:] = 0.0
        return ServoOutput(np.zeros(self.arm.n), np.ones(self.arm.n), limit_margins(self.arm, q),
                           code=code, message=message)

    def twist(self, q: np.ndarray, v: np.ndarray) -> ServoOutput:
        """Rates for a hand velocity: eq. 8, w = A^-1 J^T (J A^-1 J^T)^-1 v, with the weights of the
        selected algorithm for q, v first cut to the hand speed limits and times speed_override, w then
        scaled to the joint velocity limits and slowed before a singular configuration.

        Args:
            q: (n,) joint angles, rad.
            v: (m,) task velocity, m/s and rad/s (planar: dX, dZ, dP).
        Returns:
            The ServoOutput of this period.
        """
        s = self.settings
        return self._resolve(q, clamp_parts(self.arm, v, s.max_linear_speed, s.max_angular_speed))

    def pose(self, q: np.ndarray, target: Pose, position_tolerance: float = 1e-6,
             orientation_tolerance: float = 1e-6) -> ServoOutput:
        """Rates that servo the hand toward a pose: v = pose_gain * Delta x (the task error of eq. 12),
        cut to the hand speed limits and times speed_override, then as twist(); at the target zero rates,
        or with null-space objectives their motion (the hand held there).

        Args:
            q: (n,) joint angles, rad.
            target: the hand pose to reach.
            position_tolerance, orientation_tolerance: m and rad within which the hand is there (zero rates).
        Returns:
            The ServoOutput of this period.
        """
        s = self.settings
        error = task_error(self.arm, forward_kinematics(self.arm, q), target)
        linear, angular = part_norms(self.arm, error)  # (hand_errors, with the error kept for the gain)
        at_target = linear <= position_tolerance and angular <= orientation_tolerance
        if at_target and not s.objectives.active:
            return replace(self.stop(q, Code.OK, 'at the pose target'), at_target=True)
        out = self._resolve(q, clamp_parts(self.arm, s.pose_gain * error, s.max_linear_speed, s.max_angular_speed))
        return replace(out, at_target=True) if at_target else out  # (objectives: the arm moves on in the null space)

    def track(self, q: np.ndarray, q_ref: np.ndarray, w_ref: np.ndarray) -> ServoOutput:
        """Rates that follow a joint trajectory: w = w_ref + tracking_gain (q_ref - q), held at the reach
        limits as a jog is (a plan is made inside them: this holds one that is not), scaled to the limits.

        Args:
            q: (n,) measured joint angles, rad.
            q_ref, w_ref: (n,) the trajectory's joint angles and rates at this time.
        Returns:
            The ServoOutput of this period (A = I: no weighting in joint space).
        """
        rates = np.asarray(w_ref, dtype=float) + self.settings.tracking_gain * (np.asarray(q_ref) - q)
        return self._braked(q, rates, 'move_to')

    def jog(self, q: np.ndarray, rates: np.ndarray) -> ServoOutput:
        """Rates of a joint jog (MoveIt Servo's JointJog), held at the reach limits, scaled to the limits.

        The rates asked times speed_override; each is cut to the bounds from which its joint still stops
        on its reach limit (hard_limits.braking_bounds: within its acceleration limit, and one period ends
        at most on the limit): a jog into a limit slows and stops on it, a jog away from it (or back from
        past it) is free; then as every other command, one scale to the velocity limits (direction kept).

        Args:
            q: (n,) joint angles, rad.
            rates: (n,) the rates asked, rad/s (0 for a joint that holds).
        Returns:
            The ServoOutput of this period (A = I: no weighting in joint space), JOINT_BOUND naming the
            joints held at a limit.
        """
        return self._braked(q, self.settings.speed_override * np.asarray(rates, dtype=float), 'joint_jog')

    def _braked(self, q, rates, what):
        """Joint-space rates cut to the braking bounds, scaled to the velocity limits; the joints cut named."""
        arm, limits = self.arm, self.settings.hard_limits
        held = np.clip(rates, *braking_bounds(np.ascontiguousarray(q, dtype=float), arm.lower, arm.upper,
                                              limits.accelerations, limits.period))
        out = self._limited(q, held, np.ones(arm.n), 1.0)
        stopped = [arm.joint_names[i] for i in np.flatnonzero(held != rates)]
        if stopped and out.code == Code.OK:
            return replace(out, code=Code.JOINT_BOUND, message=f'{what}: {", ".join(stopped)} held at the reach limit')
        return out

    def _resolve(self, q, v):
        s = self.settings
        if s.speed_override != 1.0:  # the command of a twist or a pose, at its share (a jog's: _braked)
            v = s.speed_override * v
        solution, weights = rrl_step(self.arm, s.weighting, q, self.direction, v, s.damping, s.singular_condition,
                                     s.hard_limits, s.objectives)
        if solution.singular and s.damping == 0.0:
            # the directions kept: with graded's A of another direction the condition would pass next period
            out = self.stop(q, Code.SINGULAR, f'singular: condition of J A^-1 J^T {solution.condition:.3g} '
                                              f'> {s.singular_condition:.3g}; stopped', forget=False)
            return replace(out, weights=weights, condition=solution.condition)
        out = self._limited(q, solution.rates, weights, solution.condition)
        if solution.singular:
            return replace(out, code=Code.SINGULAR, message='singular: damped least squares in use')
        if solution.held is not None:
            return self._joint_bound(out, solution)
        return self._near_singular(q, out)

    def _joint_bound(self, out, solution):
        """The joints held at their reach limits (rrl_step's hard limits) said, by name, with the share of the
        command the others do."""
        if out.code != Code.OK:
            return out
        held = [name for name, held in zip(self.arm.joint_names, solution.held) if held]
        share = solution.share * out.scale
        doing = ('the others do all of the command' if share >= 1.0 else
                 f'the others do {np.floor(share * 100):.0f}% of the command' if share > 0.0 else
                 'stopped: the command needs them')
        return replace(out, code=Code.JOINT_BOUND, scale=share,
                       message=f'{", ".join(held)} held at the reach limit; {doing}')

    def _near_singular(self, q, out):
        """Undamped: slow the rates while they take the arm toward a singular configuration.

        See krpm_ros.core.singularity: without it the velocity-limited rates jump past the singular
        configuration and the arm chatters about it at its velocity limits.  With damping > 0
        damped least squares bounds the rates; the approach is only reported.
        """
        s = self.settings
        if out.code not in (Code.OK, Code.VELOCITY_LIMITED):
            return out
        near = approach(self.arm, q, out.rates, out.weights, out.condition, s.singular_condition)
        if near.scale >= 1.0:
            return out
        if s.damping > 0.0:
            return replace(out, code=Code.NEAR_SINGULAR, message=(
                f'near a singular configuration (condition {out.condition:.3g}): damped least squares '
                f'(damping {s.damping:g}) in use, the hand lags the command'))
        return replace(out, rates=out.rates * near.scale, scale=out.scale * near.scale, code=Code.NEAR_SINGULAR,
                       message=(f'near a singular configuration (condition {out.condition:.3g}, stops at '
                                f'{STOP_AT * s.singular_condition:.3g}): slowed to {near.scale:.1%}; damping > 0 '
                                f'passes it with damped least squares'))

    def _limited(self, q, rates, weights, condition):
        arm = self.arm
        rates, scale, finite, signs, margins = limited_rates_kernel(
            np.ascontiguousarray(rates, dtype=float), self.settings.velocity_limits,
            np.ascontiguousarray(q, dtype=float),
            arm.lower, arm.upper)
        if not finite:  # cannot happen with finite inputs; never command it
            return self.stop(q, Code.INVALID_REQUEST, 'non-finite rates computed; stopped')
        self.direction = signs
        code, message = (Code.OK, '') if scale == 1.0 else (
            Code.VELOCITY_LIMITED, f'rates scaled by {scale:.3g} to the joint velocity limits')
        return ServoOutput(rates, weights, margins, condition, scale, code, message)
