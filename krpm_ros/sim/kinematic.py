"""A kinematic arm that does exactly what it is commanded (mock_arm_node's model; the MuJoCo one is simulator.py).

- velocity: the rates are integrated, until the command is older than command_timeout (then it holds
  still, as a ros2_control velocity interface with a watchdog);
- position: the joints are at the commanded angles at once;
- trajectory: the received path is followed exactly (krpm_ros.core.joint_commands.reference).
It stops on its reach limits like on hard stops (hard_stop_step, compiled: a step of mock_arm_node is
one call where numpy takes one per operation).
"""

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.joint_commands import reference
from krpm_ros.core.kernels import compiled
from krpm_ros.core.trajectory import TimedPath


@compiled
def hard_stop_step(q, base, rates, dt, lower, upper, velocities):
    """One step of an arm that goes where it is commanded and stops on its reach limits (mock_arm_node).

        q' = min(max(base + rates dt, lower), upper),   velocities = (q' - q) / dt,   q = q'

    all (n,) float64 arrays, written in place (base may be q itself), in one call where numpy takes
    one per operation; velocities are zero for dt <= 0.

    Args:
        q: (n,) the angles before the step, rad; after it on return.
        base, rates: (n,) where the step starts, rad, and the rates it integrates for dt s, rad/s.
        dt: s.
        lower, upper: (n,) the reach limits, rad.
        velocities: (n,) out: the rates of the step, rad/s.

    Example: a joint at 0.1 rad driven at 1 rad/s for 0.01 s toward its upper limit at 0.105 rad stops on it:

    >>> q, velocities = np.array([0.1]), np.zeros(1)
    >>> hard_stop_step(q, q, np.array([1.0]), 0.01, np.array([-1.0]), np.array([0.105]), velocities)
    >>> print(q.round(6), velocities.round(6))
    [0.105] [0.5]
    """
    for i in range(q.shape[0]):
        p = min(max(base[i] + rates[i] * dt, lower[i]), upper[i])
        velocities[i] = (p - q[i]) / dt if dt > 0.0 else 0.0
        q[i] = p


def warm_up_kernels(arm: Arm) -> None:
    """Compile (or load) this module's kernels for `arm` (krpm_ros.core.warm_up runs it with the core's)."""
    q = arm.default_positions.copy()
    hard_stop_step(q, q, np.zeros(arm.n), 0.01, arm.lower, arm.upper, np.empty(arm.n))


class KinematicArm:
    """The arm's joint angles and rates, stepped up to the node's clock.

    arm: the limits.  q: the start angles, rad.  period: the nominal step, s (the first step's length).
    command_timeout: s, a velocity command older than this is zero.
    """

    def __init__(self, arm: Arm, q: np.ndarray, period: float, command_timeout: float):
        self.arm, self.period, self.command_timeout = arm, period, command_timeout
        self.q, self.velocity, self.still = np.array(q, dtype=float), np.zeros(arm.n), np.zeros(arm.n)
        self.stamp = None  # node clock of the last step, s
        self._hold(self.q)
        # a step of no time: loads (or compiles) the kernel before the first step needs it
        hard_stop_step(self.q, self.q, self.still, 0.0, arm.lower, arm.upper, self.velocity)

    def _hold(self, q):
        """Hold still at q: no velocity command, no path."""
        self.w, self.w_stamp, self.target, self.path = self.still, -np.inf, np.array(q, dtype=float), None

    def reference(self) -> np.ndarray:
        """Where the arm is, rad (what a trajectory's first point is measured from)."""
        return self.q.copy()

    def command_velocity(self, w: np.ndarray, now: float) -> None:
        """Integrate joint rates `w`, rad/s (velocity_controller/commands), received at `now`, s."""
        # A copy: an array of its own (a view of a message's bytes is another layout for the kernel: a compile)
        self.w, self.w_stamp, self.target, self.path = np.array(w, dtype=float), now, None, None

    def command_position(self, q: np.ndarray) -> None:
        """Be at joint angles `q`, rad (position_controller/commands), from the next step."""
        self._hold(q)

    def command_trajectory(self, path: TimedPath, start: float) -> None:
        """Follow a received path (its times from `start`, node clock s)."""
        self.target, self.path, self.path_start = None, path, start

    def reset(self, q: np.ndarray) -> None:
        """Put the arm at rest at `q` and hold it there."""
        self.q[:] = q
        self.velocity[:] = 0.0
        self._hold(q)

    def advance(self, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Step to the node's clock `now`, s; returns (angles rad, rates rad/s), the arm's own arrays (copy to keep).

        The step integrates the time that really passed (a late step must not slow the arm: a real arm
        keeps moving), but no longer than a command stays fresh, so a stall is no leap.
        """
        timeout = self.command_timeout
        dt = self.period if self.stamp is None else min(now - self.stamp, timeout)
        self.stamp = now
        if self.path is not None:
            base, rates = reference(self.path, now - self.path_start)[0], self.still
        elif self.target is not None:
            base, rates = self.target, self.still
        else:
            base, rates = self.q, (self.w if now - self.w_stamp <= timeout else self.still)
        hard_stop_step(self.q, base, rates, dt, self.arm.lower, self.arm.upper, self.velocity)
        return self.q, self.velocity
