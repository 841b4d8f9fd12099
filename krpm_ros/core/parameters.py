"""The nodes' parameters, one table each: name, type, default, range or choices, description, read-only.

A node's parameters are ARM's and those of its own table.  The nodes declare from these
tables (descriptions and ranges show in `ros2 param describe`), rrl_node refuses a change
with `check`, and core/servo.py takes its defaults from RRL_NODE; config/*.yaml and the
README's list are tested against them.  No ROS here: a node turns a Spec into its
ParameterDescriptor.
"""

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.arm_file import DEFAULT_ARM
from krpm_ros.core.collision import COLLISION_AVOIDANCE, REDUNDANCY
from krpm_ros.core.goal_move import FALLBACKS
from krpm_ros.core.joint_commands import INTERFACES, TOPICS
from krpm_ros.core.rrl import SINGULAR_CONDITION
from krpm_ros.core.weighting import ABIG, ALGORITHMS, TOLERANCE


@dataclass(frozen=True)
class Spec:
    """One parameter of a node.

    type: float, int, bool, str, or list (one float per joint of the arm).
    default: the value, or for a per-joint parameter a function of the arm that gives it.
    range: (low, high), inclusive, for a number; for a list, each element must be above low (at or
        above, with at_least).
    choices: the strings allowed.
    unlimited: a list whose elements may be .inf (no limit); the others must be finite.
    within_reach: a list of joint angles, each inside its joint's reach limits.
    """

    name: str
    type: type
    default: object
    description: str
    range: tuple = None
    choices: tuple = None
    read_only: bool = False
    unlimited: bool = False
    within_reach: bool = False
    at_least: bool = False

    def default_for(self, arm: Arm):
        """The default value for `arm`.

        Args:
            arm: the arm the node drives (per-joint defaults come from it).
        Returns:
            The default, per-joint parameters as a list of floats.
        """
        return self.default(arm) if callable(self.default) else self.default

    def convert(self, value):
        """`value` as this parameter's type, taking what a user types: an integer for a float, integers
        in a list.

        Args:
            value: the value given (a Python value as rclpy holds it: an array.array for a list; None
                when not set).
        Returns:
            The value, an int made a float, a list a list of floats; raises ValueError naming the
            parameter, the type expected and the value given.
        """
        if self.type is float and _is_integer(value):
            return float(value)
        if self.type is list:
            if not isinstance(value, (str, bytes)) and hasattr(value, '__len__') and all(
                    _is_integer(v) or isinstance(v, float) for v in value):
                return [float(v) for v in value]
        elif isinstance(value, self.type) and not (self.type is int and isinstance(value, bool)):
            return value
        given = 'no value' if value is None else repr(list(value) if hasattr(value, 'typecode') else value)
        raise ValueError(f'{self.name} must be {_TYPE_NAMES[self.type]}, got {given}')


_TYPE_NAMES = {float: 'a number (double)', int: 'an integer', bool: 'true or false', str: 'a string',
               list: 'a list of numbers'}


def _is_integer(value) -> bool:
    """True for an int, not a bool (True is no number of Hz)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def table(*specs: Spec) -> dict:
    """{name: Spec} of the specs, in order."""
    return {spec.name: spec for spec in specs}


def converted(specs: Mapping[str, Spec], values: Mapping[str, object]) -> dict:
    """The values as their parameters' types (Spec.convert); names not in the table are left alone.

    Args:
        specs: a node's table.
        values: {name: value} as given.
    Returns:
        {name: value} converted; raises ValueError naming the first value of a wrong type.
    """
    return {name: specs[name].convert(value) if name in specs else value for name, value in values.items()}


def check(specs: Mapping[str, Spec], values: Mapping[str, object], arm: Arm) -> None:
    """Refuse values the table's rules do not allow: numbers outside their range, per-joint lists (their
    length, finite, above the range's low end, inside the reach limits), choices of strings.

    The types are converted before (converted).  rrl_node, mock_arm_node and sim_arm_node check with it at
    start-up and on set, the arm nodes their ~/reset requests too; rclpy refuses a number out of its
    descriptor's range before (its own words), so the range words here are what a core user sees.

    Args:
        specs: a node's table.
        values: {name: value} to check (names not in the table are left alone).
        arm: the arm (its number of joints, its reach limits).
    Returns:
        None; raises ValueError naming the first bad parameter.
    """
    n = arm.n
    for name, value in values.items():
        spec = specs.get(name)
        if spec is None:
            continue
        if spec.type is list:
            low = -np.inf if spec.range is None else spec.range[0]
            allowed = (lambda v: v == np.inf or np.isfinite(v)) if spec.unlimited else np.isfinite
            above_low = (lambda v: v >= low) if spec.at_least else (lambda v: v > low)
            if len(value) != n or not all(allowed(v) and above_low(v) for v in value):
                above = '' if spec.range is None else f" {'>=' if spec.at_least else '>'} {low:g}"
                kind = 'numbers (.inf: no limit)' if spec.unlimited else 'finite numbers'
                raise ValueError(f'{name} must be {n} {kind}{above} (got {list(value)})')
            if spec.within_reach and (np.any(np.asarray(value) < arm.lower) or np.any(np.asarray(value) > arm.upper)):
                outside = [joint for joint, v, lo, hi in zip(arm.joint_names, value, arm.lower, arm.upper)
                           if not lo <= v <= hi]
                raise ValueError(f'{name} {list(value)}: {", ".join(outside)} outside the reach limits')
        elif spec.range is not None and spec.type in (int, float) and not spec.range[0] <= value <= spec.range[1]:
            raise ValueError(f'{name} must be {spec.range[0]:g}..{spec.range[1]:g} (got {value!r})')
        if spec.choices and value not in spec.choices:
            raise ValueError(f"{name} must be one of {', '.join(spec.choices)} (got {value!r})")


def _all_ones(arm: Arm) -> list:
    return [1.0] * arm.n


def _arm_velocity_limits(arm: Arm) -> list:
    return arm.velocity_limits.tolist()


def _arm_acceleration_limits(arm: Arm) -> list:
    return arm.acceleration_limits.tolist()


# Both nodes load their arm from these (krpm_ros.nodes.support.LoopNode); fixed at start.
ARM = table(
    Spec('arm_file', str, '', 'Arm data file (YAML, see config/README.md); empty: the paper\'s 4-joint arm, '
         f'share/krpm_ros/config/{DEFAULT_ARM}. A bare file name is looked up in that folder.', read_only=True),
    Spec('robot_description', str, '', 'URDF of the robot (as robot_state_publisher takes it); when set it is '
         'used instead of arm_file, with the chain from base_link to tip_link.', read_only=True),
    Spec('robot_description_topic', bool, False, 'true: wait for the URDF on the robot_description topic '
         '(std_msgs/String, transient local, as robot_state_publisher publishes it) and use it instead of '
         'arm_file and robot_description, with the chain from base_link to tip_link.', read_only=True),
    Spec('base_link', str, 'base_link', 'URDF link the chain starts at (robot_description only).', read_only=True),
    Spec('tip_link', str, 'tool0', 'URDF link of the hand (robot_description only).', read_only=True),
)

COMMAND_IN_TYPES = ('speed_units', 'unitless')  # rrl_node's command_in_type: what a twist's or jog's numbers are

# rrl_node's own parameters, after ARM's.
RRL_NODE = table(
    Spec('rate', float, 100.0, 'Control loop rate, Hz: a command per joint_states message, at most this often '
         '(joint_states that come faster are thinned out); this often without joint_states.', (1.0, 2000.0)),
    Spec('status_rate', float, 10.0, 'Rate of ~/status, Hz.', (0.1, 100.0)),
    Spec('algorithm', str, 'graded', f"Reach-avoidance weighting: {', '.join(ALGORITHMS)}.",
         choices=tuple(ALGORITHMS)),
    Spec('abig', float, ABIG, 'ABIG: weight of a joint at (tolerance, tolerance_release) or graded toward '
         '(graded) its reach limit.', (1.0, 1e6)),
    Spec('tolerance', float, TOLERANCE, 'Width of the zone near a reach limit, rad (algorithms tolerance, '
         'tolerance_release and clamp).', (0.0, float(np.pi))),
    Spec('fixed_weights', list, _all_ones, 'Diagonal of A for algorithm none (Figure 3), one per joint, > 0.',
         (0.0, np.inf)),
    Spec('task_axes', str, '', 'Task axes twist, pose and move_to control, by name (x y z rx ry rz; a planar arm x z '
         'pitch; or position, orientation), separated by spaces or commas; empty: all. The axes left free add '
         'redundancy the weights and objectives use; a twist\'s other components are ignored.'),
    Spec('posture_gain', float, 0.0, 'Null-space pull of twist and pose commands toward `posture`, 1/s near it and at '
         'most this many rad/s far from it; the hand is not moved by it (0: off).', (0.0, 100.0)),
    Spec('posture', list, lambda arm: arm.default_positions.tolist(), 'Preferred joint angles, rad, one per joint, '
         'inside the reach limits (default: the arm file\'s start angles); also set by ~/posture '
         '(sensor_msgs/JointState, names matched).', within_reach=True),
    Spec('posture_weights', list, _all_ones, 'How much each joint\'s posture matters, > 0, one per joint.',
         (0.0, np.inf)),
    Spec('manipulability_gain', float, 0.0, 'Null-space push up the gradient of ln(Yoshikawa\'s manipulability '
         'measure), away from singular configurations, at most this many rad/s (0: off).', (0.0, 100.0)),
    Spec('limit_distance_gain', float, 0.0, 'Null-space push away from the reach limits (Chan and Dubey\'s '
         'criterion), at most this many rad/s (0: off); works with any algorithm.', (0.0, 100.0)),
    Spec('velocity_limits', list, _arm_velocity_limits, 'Largest joint rates, rad/s, one per joint; default from '
         'the arm file. Rates are scaled uniformly (direction kept) to stay within them.', (0.0, np.inf)),
    Spec('acceleration_limits', list, _arm_acceleration_limits, 'Largest change of the joint rates, rad/s^2, one '
         'per joint (.inf: none); default from the arm file (a URDF has none: set them here). The change of the '
         'rates is scaled uniformly (direction kept) to stay within them; stopping ramps down, except for a lost '
         'arm (stale joint_states) or non-finite rates, which stop at once.', (0.0, np.inf), unlimited=True),
    Spec('jerk_limits', list, lambda arm: [float('inf')] * arm.n, 'Largest rate of change of the joint accelerations, '
         'rad/s^3, one per joint (.inf: none, the default). With any finite, servo commands and stops follow '
         'ruckig\'s jerk-limited profiles (phase-synchronized: direction kept) and move_to plans are timed with '
         'them.', (0.0, np.inf), unlimited=True),
    Spec('max_linear_speed', float, 0.5, 'Largest hand speed, m/s (twist and pose commands).', (0.0, 100.0)),
    Spec('max_angular_speed', float, 1.0, 'Largest hand rotation rate, rad/s.', (0.0, 100.0)),
    Spec('pose_gain', float, 2.0, 'Pose servoing: hand velocity per unit of pose error, 1/s.', (0.0, 1000.0)),
    Spec('command_in_type', str, 'speed_units', 'speed_units: twist_cmd in m/s and rad/s, joint_jog in rad/s; '
         'unitless: every component in [-1, 1] (a joystick\'s axes), times scale_linear, scale_rotational or '
         'scale_joint (as moveit_servo\'s command_in_type).', choices=COMMAND_IN_TYPES),
    Spec('scale_linear', float, 0.2, 'unitless: hand speed of a full twist linear component, m/s.', (0.0, 100.0)),
    Spec('scale_rotational', float, 0.8, 'unitless: hand rotation rate of a full twist angular component, rad/s.',
         (0.0, 100.0)),
    Spec('scale_joint', float, 0.5, 'unitless: joint rate of a full joint_jog velocity, rad/s.', (0.0, 100.0)),
    Spec('speed_override', float, 1.0, 'Share of the commanded speed that twist, pose and jog commands move at, '
         'live (a pendant\'s override; 0 holds the arm; as moveit_servo\'s override_velocity_scaling_factor). '
         'move_to plans are timed by trajectory_speed_scale.', (0.0, 1.0)),
    Spec('command_timeout', float, 0.25, 'A twist or pose command older than this, s, stops the arm.',
         (0.001, 60.0)),
    Spec('latch_pose', bool, False, 'A pose_cmd is a goal servoed to until reached (status: "pose goal '
         'reached") or replaced, without a stream; false: it stops after command_timeout as a twist.'),
    Spec('halt_messages', int, 4, 'Velocity interface: zero commands sent once the arm stops, then none until it '
         'moves again (the controller holds the last; as moveit_servo\'s num_outgoing_halt_msgs_to_publish); '
         '0: a command every period, zeros included.', (0, 1000)),
    Spec('marker_rate', float, 10.0, 'Rate of ~/markers (the arm, joints coloured by weight and limit margin, the '
         'hand trail, the move_to target and plan, limit zones), Hz; 0: none.', (0.0, 100.0)),
    Spec('joint_state_timeout', float, 0.5, 'joint_states older than this, s, stop the arm (0.5: rides through '
         'the scheduling pauses of a busy computer without real-time priorities).', (0.001, 60.0)),
    Spec('nr_tolerance', float, 1e-9, 'Newton-Raphson trim tolerance, m and rad.', (1e-15, 1.0)),
    Spec('nr_max_iterations', int, 50, 'Newton-Raphson iteration cap.', (0, 10000)),
    Spec('damping', float, 0.0, 'Damped least squares lambda (0: the paper\'s undamped RRL).', (0.0, 10.0)),
    Spec('singular_condition', float, SINGULAR_CONDITION,
         'Condition number of J A^-1 J^T above which a step is singular.', (10.0, 1e16)),
    Spec('hard_limits', bool, True,
         'A move_to plan that passes a reach limit fails (LIMIT_VIOLATED) and is not executed; false: it is '
         'executed, and the joints stop on their limits (which every command keeps).'),
    Spec('check_collisions', bool, True, 'Check the arm\'s collision capsules (its arm file\'s or URDF\'s) against '
         'each other and the obstacles of collision_object each period: slow down closing on a collision inside the '
         'proximity thresholds, halt at collision_halt_distance (status DECELERATE_FOR_COLLISION, '
         'HALT_FOR_COLLISION).'),
    Spec('self_collision_proximity_threshold', float, 0.02, 'Distance between two of the arm\'s links below which '
         'closing on each other is slowed, m (> collision_halt_distance).', (0.0, 1.0)),
    Spec('scene_collision_proximity_threshold', float, 0.1, 'Distance between the arm and an obstacle below which '
         'closing on it is slowed (and, collision_avoidance redundancy, steered clear of), m.', (0.0, 1.0)),
    Spec('collision_halt_distance', float, 0.01, 'Distance at which motion closing on a collision halts, m.',
         (0.0, 1.0)),
    Spec('collision_avoidance', str, REDUNDANCY, 'redundancy: the null space of the task keeps the arm clear '
         'while the hand does its task, then slow_down; slow_down: only slowing and halting (MoveIt Servo\'s).',
         choices=COLLISION_AVOIDANCE),
    Spec('fallback', str, 'joint_space', "When the paper's straight line fails (passes a limit, singular, not "
         'converged): joint_space moves to joint angles inside the limits that reach the target (hand path not '
         'straight); none answers the failure.', choices=FALLBACKS),
    Spec('goal_position_tolerance', float, 1e-6, 'Execution ends when the hand is this close to the target, m.',
         (1e-12, 1.0)),
    Spec('goal_orientation_tolerance', float, 1e-6, '... and its rotation this close, rad.', (1e-12, 1.0)),
    Spec('goal_stopped_velocity', float, 0.01, '... and every joint rate commanded is at most this, rad/s (also for '
         'a latched pose goal; as '
         'joint_trajectory_controller\'s stopped_velocity_tolerance): a hand crossing the target still moving '
         'has not arrived.', (1e-9, 100.0)),
    Spec('trajectory_goal_tolerance', float, 1e-4, 'command_interface trajectory: every joint\'s goal position '
         'tolerance in the follow_joint_trajectory goal of an executed move_to, rad (its rate\'s: '
         'goal_stopped_velocity; its goal_time_tolerance: execution_timeout); 0: the controller\'s own.',
         (0.0, 1.0)),
    Spec('trajectory_speed_scale', float, 0.5, 'Share of the velocity limits a move_to plan is timed at; it '
         'starts and stops at rest within acceleration_limits.',
         (0.01, 1.0)),
    Spec('tracking_gain', float, 10.0, 'Joint feedback gain while executing a plan, 1/s.', (0.0, 1000.0)),
    Spec('service_introspection', str, 'contents', 'move_to service events on ~/move_to/_service_event '
         '(for bags): off, metadata or contents.', choices=('off', 'metadata', 'contents')),
    Spec('execution_timeout', float, 5.0, 'Time allowed after the plan\'s duration to settle at the target, s.',
         (0.0, 600.0)),
    Spec('command_interface', str, 'velocity', 'What rrl_node commands, as ros2_control\'s stock controllers take it: '
         + '; '.join(f'{name} on {topic}' for name, topic in TOPICS.items()) + '.', choices=INTERFACES,
         read_only=True),
)

def _zeros(arm: Arm) -> list:
    return [0.0] * arm.n


# The arm nodes' joint_trajectory_controller: its constraints parameters (JTC's constraints.<joint>.trajectory
# and .goal as a list per joint, constraints.stopped_velocity_tolerance, constraints.goal_time) and
# action_monitor_rate, with JTC's defaults.
TRAJECTORY_CONTROLLER = (
    Spec('path_tolerance', list, _zeros, 'follow_joint_trajectory: largest position error of each joint while a '
         'goal runs, rad; 0: not checked (JTC constraints.<joint>.trajectory).', (0.0, np.inf), at_least=True),
    Spec('goal_tolerance', list, _zeros, '... after its last point, rad; 0: not checked (JTC constraints.<joint>.'
         'goal).', (0.0, np.inf), at_least=True),
    Spec('stopped_velocity_tolerance', float, 0.01, '... and the largest joint rate there, rad/s; 0: not checked.',
         (0.0, 100.0)),
    Spec('goal_time', float, 0.0, '... how long after the last point the goal tolerances may take, s; 0: as long '
         'as it takes (JTC constraints.goal_time).', (0.0, 3600.0)),
    Spec('action_monitor_rate', float, 20.0, 'follow_joint_trajectory feedback rate, Hz.', (1.0, 1000.0),
         read_only=True),
    Spec('allow_nonzero_velocity_at_trajectory_end', bool, False, 'Take trajectories whose last point moves (JTC\'s '
         'parameter; true for clients that stream one point at a time: rrl_node and MoveIt Servo servoing on the '
         'trajectory interface).'),
)

# mock_arm_node's own parameters, after ARM's.
MOCK_ARM_NODE = table(
    Spec('rate', float, 500.0, 'Integration and joint_states rate, Hz.', (1.0, 5000.0), read_only=True),
    Spec('command_timeout', float, 0.1, 'Commands older than this, s, are dropped and the arm holds still.',
         (0.001, 60.0)),
    Spec('initial_positions', list, lambda arm: arm.default_positions.tolist(),
         'Start joint angles, rad, one per joint, inside the reach limits; default from the arm file.',
         within_reach=True),
    *TRAJECTORY_CONTROLLER,
)


# sim_arm_node's own parameters, after ARM's (command_timeout and initial_positions as mock_arm_node's).
SIM_ARM_NODE = table(
    Spec('rate', float, 500.0, 'joint_states rate, Hz.', (1.0, 5000.0), read_only=True),
    MOCK_ARM_NODE['command_timeout'],
    MOCK_ARM_NODE['initial_positions'],
    Spec('physics_rate', float, 1000.0, 'Physics step rate, Hz (MuJoCo timestep = 1 / physics_rate).',
         (10.0, 20000.0), read_only=True),
    Spec('velocity_gain', float, 100.0, 'Velocity servo gain, 1/s: torque kv (w - qdot), kv = gain times the '
         'joint\'s inertia at the start.', (0.1, 10000.0), read_only=True),
    Spec('position_gain', float, 50.0, 'Position servo bandwidth, 1/s: kp = gain^2, kd = 2 gain, times the '
         'joint\'s inertia at the start (critically damped).', (0.1, 1000.0), read_only=True),
    Spec('joint_damping', float, 0.1, 'Viscous damping of every joint, N m s/rad.', (0.0, 1000.0), read_only=True),
    *TRAJECTORY_CONTROLLER,
)


def defaults(specs: Mapping[str, Spec], arm: Arm) -> dict:
    """{name: default} of a table for an arm.

    Args:
        specs: a node's table.
        arm: the arm (per-joint defaults).
    Returns:
        The defaults, in the table's order.
    """
    return {name: spec.default_for(arm) for name, spec in specs.items()}

