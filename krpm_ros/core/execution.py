"""A move_to plan driven to its end: one at a time, when it has arrived, how it ended (no ROS in it).

The control loop drives the arm along the executing plan's reference (Controller._control asks
`reference`, the servo tracks it) and asks `ending` each period once the plan's time is up; ~/stop,
~/pause and a lost arm end it from their threads (`finish`: the first end counts, `finished` is called once).
A plan executed by a trajectory controller's action ends with the controller's result (controller_end),
which the node hands to `finish`.
"""

import threading
from dataclasses import dataclass
from typing import Callable

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.kinematics import Pose
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import TimedPath

RESULT_GRACE = 1.0  # s after the deadline a trajectory controller's result may take (it sends it at its own rate)


@dataclass
class Execution:
    """A move_to being driven: its timed plan, target, and how it ended."""

    path: TimedPath
    target: Pose
    start: float
    deadline: float
    finished: Callable[[], None]  # called once when it ends, from the thread that ends it
    code: Code = Code.OK
    message: str = ''
    arm: Arm | None = None  # the arm with the task axes the target is reached in (None: the caller's)
    by_controller: bool = False  # the trajectory controller's result ends it (the deadline only without one)

    def reference(self, now: float) -> tuple[np.ndarray, np.ndarray, float]:
        """The plan's joint angles and rates at `now` (node clock, s), and the time since its start, s."""
        t = now - self.start
        return (*self.path.sample(t), t)

    def ahead(self, now: float) -> np.ndarray:
        """The plan's joint angles from `now` (node clock, s) on: the reference of the moment, then the rows
        still to come, (k, n)."""
        t = now - self.start
        return np.vstack([self.path.sample(t)[0], self.path.positions[self.path.times > t]])

    def ending(self, now: float, errors: tuple[float, float], tolerances: tuple[float, float],
               speed: float = 0.0, stopped: float = np.inf) -> tuple[Code, str] | None:
        """How the execution ends this period, or None while it goes on.

        Once the plan's time is up it ends OK when the hand is within the goal tolerances of the target
        and the arm is stopped there (joint_trajectory_controller's goal check): a hand that crosses the
        target still moving would go on past it as the rates ramp down.  EXECUTION_FAILED when it is not
        by the deadline (the plan's duration plus execution_timeout).  By a controller: only
        EXECUTION_FAILED, when its result has not come RESULT_GRACE after the deadline.

        Args:
            now: node clock, s.
            errors: the hand's distance, m, and rotation, rad, from the target.
            tolerances: goal_position_tolerance, m, and goal_orientation_tolerance, rad.
            speed: the largest joint rate commanded last, rad/s.
            stopped: goal_stopped_velocity, rad/s.
        Returns:
            (code, message) of the end, or None.
        """
        t = now - self.start
        if t < self.path.duration:
            return None
        if self.by_controller:  # its goal_time_tolerance is execution_timeout: the result comes by the deadline
            if now > self.deadline + RESULT_GRACE:
                return Code.EXECUTION_FAILED, f'no result from the trajectory controller {t:.3f} s after the start'
            return None
        (linear, angular), (position_tolerance, orientation_tolerance) = errors, tolerances
        if linear <= position_tolerance and angular <= orientation_tolerance and speed <= stopped:
            return Code.OK, f'reached the target in {t:.3f} s'
        if now > self.deadline:
            moving = f', still moving at {speed:.3g} rad/s' if speed > stopped else ''
            return Code.EXECUTION_FAILED, (f'not at the target {t:.3f} s after the start: errors {linear:.3g} m, '
                                           f'{angular:.3g} rad{moving}')
        return None

    def elapsed_share(self, now: float) -> float:
        """The share of the plan's duration elapsed at `now`, 0..1."""
        elapsed = now - self.start
        return 1.0 if elapsed >= self.path.duration else max(elapsed, 0.0) / self.path.duration


def controller_end(accepted: bool, status: str, code: str, words: str) -> tuple[Code, str]:
    """How a plan executed by a trajectory controller ended, from its FollowJointTrajectory answer.

    Args:
        accepted: whether it took the goal (a rejected one has no result; its log says why).
        status: the goal's final status (SUCCEEDED, ABORTED, CANCELED).
        code, words: the result's error_code, by name, and error_string.
    Returns:
        (code, message) of the move_to.

    Example:

    >>> controller_end(True, 'ABORTED', 'PATH_TOLERANCE_VIOLATED', 'Aborted due to path tolerance violation')[1]
    'the trajectory controller aborted the plan: PATH_TOLERANCE_VIOLATED, Aborted due to path tolerance violation'
    """
    if not accepted:
        return Code.EXECUTION_FAILED, 'the trajectory controller rejected the plan (its log says why)'
    if status == 'SUCCEEDED' and code == 'SUCCESSFUL':
        return Code.OK, f'the trajectory controller reached the end of the plan ({words or code})'
    return Code.EXECUTION_FAILED, (f'the trajectory controller {status.lower()} the plan: {code}, '
                                   f'{words or "no reason given"}')


class ExecutionSlot:
    """The one executing move_to (or none), started and ended from several threads."""

    def __init__(self):
        self.current: Execution | None = None
        self._lock = threading.Lock()  # the loop and ~/stop may both end it

    def start(self, path: TimedPath, target: Pose, now: float, timeout: float,
              finished: Callable[[], None], arm: Arm | None = None, by_controller: bool = False) -> Execution | None:
        """Begin executing a plan.

        Args:
            path: the timed plan.  target: the hand pose it must reach.  now: node clock, s.
            timeout: s it may take past the plan's duration to settle (execution_timeout).
            finished: called once when it ends, with its code and message set on the Execution.
            arm: the arm with the task axes the target is reached in.
            by_controller: a trajectory controller's result ends it.
        Returns:
            The Execution, or None when one is running already (BUSY).
        """
        with self._lock:
            if self.current is not None:
                return None
            self.current = Execution(path, target, now, now + path.duration + timeout, finished, arm=arm,
                                     by_controller=by_controller)
            return self.current

    def finish(self, code: Code, message: str, ex: Execution | None = None) -> bool:
        """End the executing move_to (only `ex`, when given) and tell whoever waits for it.

        Returns:
            Whether one was ended.
        """
        with self._lock:
            current = self.current
            if current is None or (ex is not None and current is not ex):
                return False
            current.code, current.message = code, message
            self.current = None
        current.finished()
        return True
