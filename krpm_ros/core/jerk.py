"""Jerk-limited motion, by ruckig (Berscheid & Kroeger 2021): the next period of the servo's rates, and the
time scaling of a planned path.

Without jerk limits the servo's rates change by one factor within the acceleration limits
(core/servo.py limit_rate_change) and a plan speeds up and slows down along a trapezoid
(core/trajectory.py ramped_in_and_out): the acceleration jumps.  With them, ruckig's time-optimal profiles
bring the acceleration up and down at most at the jerk limit: for the servo its velocity interface with
phase synchronization (the joints' changes stay in proportion where their accelerations allow it; else
ruckig synchronizes them in time, and the hand may leave its line while a ramp runs), for a plan its
one-axis profile of the path parameter.

L. Berscheid and T. Kroeger, "Jerk-limited real-time trajectory generation with arbitrary target states",
Robotics: Science and Systems XVII, 2021.
"""

import numpy as np

# ruckig takes finite limits only: an unlimited joint gets one far above any arm's (rad/s^2, rad/s^3)
UNLIMITED_ACCELERATION = 1e6
UNLIMITED_JERK = 1e9


def finite_limits(limits: np.ndarray, unlimited: float) -> list:
    """The limits with inf replaced by `unlimited`, as ruckig takes them (a list of floats)."""
    return np.where(np.isfinite(limits), limits, unlimited).tolist()


class JerkLimitedRates:
    """The servo's next rates on the way to the ones wanted, within acceleration and jerk limits.

    Example: from rest toward 1 rad/s at a jerk of 100 rad/s^3, the first 10 ms reach 100 * 0.01^2 / 2.

    >>> rates, acceleration = JerkLimitedRates(1).next(np.zeros(1), np.zeros(1), np.ones(1), np.array([10.0]),
    ...                                                np.array([100.0]), 0.01)
    >>> print(np.round(rates, 6), np.round(acceleration, 6))
    [0.005] [1.]
    """

    def __init__(self, n: int):
        from ruckig import ControlInterface, InputParameter, Ruckig, Synchronization, Trajectory
        self.generator, self.trajectory = Ruckig(n), Trajectory(n)
        self.input = InputParameter(n)
        self.input.control_interface = ControlInterface.Velocity
        self.input.synchronization = Synchronization.Phase  # falls back to Time where the phases cannot match
        self.input.current_position = [0.0] * n  # (the velocity interface does not use it)
        self.input.target_acceleration = [0.0] * n

    def next(self, rates: np.ndarray, acceleration: np.ndarray, wanted: np.ndarray, acceleration_limits: np.ndarray,
             jerk_limits: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The rates dt after `rates` on ruckig's time-optimal profile to `wanted` (reached at rest, zero
        acceleration), and their acceleration then.

        Args:
            rates, acceleration: (n,) the rates now, rad/s, and their rate of change, rad/s^2.
            wanted: (n,) the rates to reach, rad/s.
            acceleration_limits, jerk_limits: (n,) rad/s^2 and rad/s^3 (inf: none).
            dt: s, > 0.
        Returns:
            ((n,) the rates to command, rad/s; (n,) their acceleration, rad/s^2).
        """
        inp = self.input
        accelerations = finite_limits(acceleration_limits, UNLIMITED_ACCELERATION)
        inp.current_velocity = rates.tolist()
        inp.current_acceleration = np.clip(acceleration, -np.array(accelerations), accelerations).tolist()
        inp.target_velocity = wanted.tolist()
        inp.max_acceleration = accelerations
        inp.max_jerk = finite_limits(jerk_limits, UNLIMITED_JERK)
        self.generator.calculate(inp, self.trajectory)
        _, velocity, acceleration = self.trajectory.at_time(dt)
        return np.array(velocity), np.array(acceleration)


def jerk_limited_times(length: float, speed: float, alpha: float, beta: float, at: np.ndarray) -> np.ndarray:
    """When a path parameter tau, from rest at 0 to rest at `length`, at most `speed`, `alpha` and `beta`
    in its first three derivatives (ruckig's time-optimal one-axis profile), passes the values `at`.

    Args:
        length: the end of tau, > 0.
        speed, alpha, beta: the largest tau', tau'' and tau''' (> 0).
        at: (k,) values of tau in [0, length], increasing.
    Returns:
        (k,) the times, s.

    Example: a path of 1 at a speed of at most 1, alpha 1, beta 10: too short to reach the speed (speeding up
    to 1 and slowing down would take 0.55 each), the profile takes 2.10 s, half of it to the middle.

    >>> print(np.round(jerk_limited_times(1.0, 1.0, 1.0, 10.0, np.array([0.0, 0.5, 1.0])), 4))
    [0.     1.0512 2.1025]
    """
    from ruckig import InputParameter, Ruckig, Trajectory
    inp, trajectory = InputParameter(1), Trajectory(1)
    inp.current_position, inp.target_position = [0.0], [length]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [speed], [alpha], [beta]
    Ruckig(1).calculate(inp, trajectory)
    times = [trajectory.get_first_time_at_position(0, float(tau)) for tau in np.clip(at[1:-1], 0.0, length)]
    return np.array([0.0, *[t if t is not None else np.nan for t in times], trajectory.duration])
