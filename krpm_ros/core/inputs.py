"""The checks of rrl_node's inputs, without ROS: joint_states stamps, joint jogs, move_to request fields,
and the count and throttled warnings of what is refused (core/controller.py takes what passes)."""

import time
from typing import Callable, Mapping, NamedTuple, Sequence

import numpy as np

from krpm_ros.core.goal_move import MAX_STEPS
from krpm_ros.core.parameters import RRL_NODE
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import Weighting, make_weighting

WARN_PERIOD = 2.0  # s: at most one warning per input topic in this time; the next says how many it left out


class Reading(NamedTuple):
    """What a joint_states message said: its joint angles (rad, or None when unreadable, with the
    problem), its header stamp (s of the node's clock; 0: unstamped) and, when the middleware told,
    the system clock when it was sent and received (s; 0: unknown)."""

    q: np.ndarray | None
    problem: str | None
    stamp: float
    sent: float = 0.0
    received: float = 0.0


def stamp_problem(reading: Reading, latest: float, now: float, taken: float, timeout: float) -> str | None:
    """Why a joint_states message cannot be taken for its stamp, or None: more than `timeout` old or in the
    future when it arrived, or older than `latest` (the stamp before it).  Unstamped (0) is judged by arrival.

    It arrived at now - (taken - received) of the node's clock: the time it then waited in this node's
    own queue (a loaded machine holding the loop back) is not counted against it.

    Args:
        reading: the message.
        latest: the stamp it must not be older than, s (-inf: none).
        now: the node's clock, s.
        taken: the system clock when it was taken from the queue, s (0: unknown: judged now).
        timeout: joint_state_timeout, s.
    Returns:
        The problem, or None.

    Example:
        >>> stamp_problem(Reading(None, None, 9.0), -np.inf, 10.0, 0.0, 0.5)
        'stamp 1.000 s old > joint_state_timeout 0.5 s when it arrived (late, or the clocks of the hosts disagree)'
    """
    stamp = reading.stamp
    if stamp == 0.0:
        return None
    arrived = now - max(taken - reading.received, 0.0) if reading.received and taken else now
    if arrived - stamp > timeout:
        where = ''
        if reading.sent and reading.received:  # whose the delay is: the publisher's or the middleware's
            where = f'; the middleware received it {reading.received - reading.sent:.3f} s after it was sent'
        return (f'stamp {arrived - stamp:.3f} s old > joint_state_timeout {timeout} s when it arrived '
                f'(late, or the clocks of the hosts disagree{where})')
    if stamp - arrived > timeout:
        return f'stamp {stamp - arrived:.3f} s in the future (the clocks of the hosts disagree)'
    if stamp < latest:
        return 'stamp older than the last joint_states (out of order: two publishers?)'
    return None


def named_joint_values(joint_names: Sequence[str], names: list[str], values: np.ndarray, others: np.ndarray,
                       what: str = 'velocities') -> tuple[np.ndarray | None, str]:
    """One value per joint of the arm from a message that names some of them (MoveIt Servo's JointJog, a
    JointState): the named joints' values, `others` for the rest.

    Args:
        joint_names: the arm's joints, in order.
        names, values: the message's joints and their values.
        others: (n,) the values of the joints not named (a jog: 0; a posture: the current one).
        what: what the values are, for the problem's words.
    Returns:
        (the (n,) values, ''), or (None, the problem): unknown or repeated names, a count of values
        other than of names, NaN or infinite values.

    Example:
        >>> named_joint_values(['a', 'b'], ['b'], np.array([0.5]), np.zeros(2))
        (array([0. , 0.5]), '')
    """
    unknown = [name for name in names if name not in joint_names]
    if unknown:
        return None, f"unknown joints {unknown} (the arm's: {', '.join(joint_names)})"
    if len(set(names)) != len(names):
        return None, f'repeated joint names {sorted({n for n in names if names.count(n) > 1})}'
    if len(values) != len(names):
        return None, f'{len(names)} names but {len(values)} {what}'
    if not np.all(np.isfinite(values)):
        return None, f'NaN or infinite {what}'
    result = np.array(others, dtype=float)
    result[[list(joint_names).index(name) for name in names]] = values
    return result, ''


def unitless_scaled(values: np.ndarray, scales: np.ndarray) -> tuple[np.ndarray | None, str]:
    """A unitless command (command_in_type unitless: each component in [-1, 1], a joystick's axes) in speed
    units: each component times its scale (scale_linear, scale_rotational, scale_joint).

    Args:
        values: the command's components.
        scales: (same length) the speed of each at 1.
    Returns:
        (the scaled command, ''), or (None, the problem): a component outside [-1, 1].

    Example:
        >>> unitless_scaled(np.array([0.5, -1.0]), np.array([0.2, 0.8]))
        (array([ 0.1, -0.8]), '')
    """
    if np.any(np.abs(values) > 1.0):
        return None, f'unitless components must be within [-1, 1] (command_in_type unitless; got {values.tolist()})'
    return values * scales, ''


def request_weighting(parameters: Mapping[str, object], steps: int, algorithm: str, abig: float,
                      tolerance: float) -> tuple[Weighting | None, Code, str]:
    """The weighting of a move_to request, its fields checked ('' or 0: the parameter's value).

    Args:
        parameters: rrl_node's values.
        steps: s, the straight-line steps (1..MAX_STEPS).
        algorithm, abig, tolerance: the request's weighting fields.
    Returns:
        (the Weighting, OK, ''), or (None, INVALID_REQUEST, why).
    """
    if not 1 <= steps <= MAX_STEPS:
        return None, Code.INVALID_REQUEST, (f'steps must be 1..{MAX_STEPS} (got {steps}; '
                                            'the paper: 80 for a straight path)')
    for name, value in (('abig', abig), ('tolerance', tolerance)):
        if not np.isfinite(value) or value < 0:
            return None, Code.INVALID_REQUEST, f'{name} must be >= 0, 0 for the parameter (got {value})'
        high = RRL_NODE[name].range[1]
        if value > high:
            return None, Code.INVALID_REQUEST, (f'{name} must be at most {high:g}, the range of the '
                                                f'parameter (got {value:g})')
    p = parameters
    try:
        weighting = make_weighting(algorithm or p['algorithm'], abig or p['abig'], tolerance or p['tolerance'],
                                   p['fixed_weights'])
    except ValueError as e:
        return None, Code.INVALID_REQUEST, str(e)
    return weighting, Code.OK, ''


class Refusals:
    """The inputs refused so far: their count, the last one, and the warnings to log, at most one per
    WARN_PERIOD per topic, each saying how many it left out.

    monotonic: the clock of the throttle, s.
    """

    def __init__(self, monotonic: Callable[[], float] = time.monotonic):
        self.monotonic = monotonic
        self.count = 0
        self.last = (-np.inf, '')  # monotonic time and text of the last refused input
        self.warned = {}  # input topic -> (monotonic time of its last warning, refusals left unsaid since)

    def reject(self, topic: str, problem: str) -> str | None:
        """Count a refused input; the warning to log, at most one per WARN_PERIOD per topic.

        Args:
            topic: the input it came on.
            problem: why it was refused.
        Returns:
            The text to log (saying how many went unsaid since the last one), or None.
        """
        self.count += 1
        self.last = (self.monotonic(), f'{topic} ignored: {problem}')
        return self.throttled(topic, self.last[1])

    def throttled(self, topic: str, text: str) -> str | None:
        """`text` to log, or None when a warning about `topic` was logged less than WARN_PERIOD ago."""
        now = self.monotonic()
        last, unsaid = self.warned.get(topic, (-np.inf, 0))
        if now - last < WARN_PERIOD:
            self.warned[topic] = (last, unsaid + 1)
            return None
        self.warned[topic] = (now, 0)
        more = f' ({unsaid} more ignored since the last warning)' if unsaid else ''
        return f'{text}{more}'
