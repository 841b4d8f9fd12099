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


def calculated(generator, inp, trajectory) -> bool:
    """Whether ruckig computed a profile of the input into `trajectory` (it refuses inputs it cannot meet by
    raising, or by an error result): the callers then take the acceleration-only step rather than a stale
    profile."""
    from ruckig import Result, RuckigError
    try:
        return generator.calculate(inp, trajectory) in (Result.Working, Result.Finished)
    except RuckigError:
        return False


def set_limits(inp, acceleration: np.ndarray, acceleration_limits: np.ndarray, jerk_limits: np.ndarray) -> None:
    """Fill ruckig's input with the acceleration and jerk limits (finite) and the current acceleration,
    clipped to them (ruckig refuses a start outside its limits)."""
    accelerations = finite_limits(acceleration_limits, UNLIMITED_ACCELERATION)
    inp.current_acceleration = np.clip(acceleration, -np.array(accelerations), accelerations).tolist()
    inp.max_acceleration = accelerations
    inp.max_jerk = finite_limits(jerk_limits, UNLIMITED_JERK)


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
            ((n,) the rates to command, rad/s; (n,) their acceleration, rad/s^2), or None when ruckig finds no
            profile (see calculated).
        """
        inp = self.input
        inp.current_velocity = rates.tolist()
        inp.target_velocity = wanted.tolist()
        set_limits(inp, acceleration, acceleration_limits, jerk_limits)
        if not calculated(self.generator, inp, self.trajectory):
            return None
        _, velocity, acceleration = self.trajectory.at_time(dt)
        return np.array(velocity), np.array(acceleration)


# s: how fast the profile's own angles are pulled onto the measured ones (an arm that does not follow its
# commands exactly, a late joint_states: the arm still settles where it is told); a measurement a few ms
# late then only bends the profile, as the lag of a tracking gain 1 / SETTLE would.
SETTLE = 0.1


class JerkLimitedTracking:
    """The servo's next rates toward a moving reference state (a timed plan's angles and rates), within
    velocity, acceleration and jerk limits: ruckig's position interface from the state the profile put
    the arm in.

    Why not the rates of a tracking law through JerkLimitedRates: a feedback gain around a jerk-limited
    filter (10/s against the 0.4 s a joint needs to turn its rate around at 50 rad/s^3) oscillates once
    the arm lags the plan; ruckig's time-optimal state-to-state profile reaches the reference without
    overshoot, however far behind the arm is.  The profile starts from its own state (where its last
    commands took the arm, held for the time they were), pulled onto the measured angles over SETTLE: a
    measured state a few ms old would restart it behind the arm every tick, and circle the target.  The
    rates commanded are the profile's mean over the next period: an arm that holds each command for the
    period lands where the profile does.

    Example: at rest 0.1 rad short of a reference at rest, the first 10 ms move 100 * 0.01^3 / 6 rad.

    >>> tracking = JerkLimitedTracking(1)
    >>> rates = tracking.next(np.zeros(1), np.zeros(1), np.zeros(1), np.array([0.1]), np.zeros(1),
    ...                       np.array([1.0]), np.array([10.0]), np.array([100.0]), 0.01, 0.01)
    >>> print(np.round(rates * 0.01, 8))
    [1.667e-05]
    """

    def __init__(self, n: int):
        from ruckig import InputParameter, Ruckig, Synchronization, Trajectory
        self.generator, self.trajectory = Ruckig(n), Trajectory(n)
        self.input = InputParameter(n)
        self.input.synchronization = Synchronization.No  # each joint onto its own reference: no lag for others
        self.input.target_acceleration = [0.0] * n
        self.last = None  # (the rates returned, the profile's angles they started from)

    def next(self, q: np.ndarray, rates: np.ndarray, acceleration: np.ndarray, q_ref: np.ndarray,
             w_ref: np.ndarray, velocity_limits: np.ndarray, acceleration_limits: np.ndarray,
             jerk_limits: np.ndarray, elapsed: float, period: float) -> np.ndarray:
        """The mean rates over the next period of ruckig's time-optimal profile to the reference's state.

        Args:
            q: (n,) the measured joint angles, rad.
            rates, acceleration: (n,) the rates commanded last, rad/s, and their rate of change, rad/s^2
                (used when those rates are not the ones this returned last: the profile starts anew).
            q_ref, w_ref: (n,) the reference's angles and rates now, rad and rad/s.
            velocity_limits, acceleration_limits, jerk_limits: (n,) rad/s, rad/s^2, rad/s^3 (inf: none).
            elapsed: s since the last rates were commanded.  period: s until the next (expected), > 0.
        Returns:
            (n,) the rates to command, rad/s; None when ruckig finds no profile (see calculated).
        """
        inp = self.input
        if self.last is not None and np.array_equal(self.last[0], rates):  # the profile goes on
            _, rates, acceleration = self.trajectory.at_time(elapsed)
            at = self.last[1] + self.last[0] * elapsed
            at += (q - at) * min(1.0, elapsed / SETTLE)
        else:
            at = np.asarray(q, dtype=float)
        velocities = np.asarray(velocity_limits, dtype=float)
        inp.current_position = at.tolist()
        inp.current_velocity = np.clip(rates, -velocities, velocities).tolist()
        inp.target_position = q_ref.tolist()
        inp.target_velocity = np.clip(w_ref, -velocities, velocities).tolist()
        inp.max_velocity = velocities.tolist()
        set_limits(inp, acceleration, acceleration_limits, jerk_limits)
        if not calculated(self.generator, inp, self.trajectory):
            self.last = None
            return None
        mean = (np.array(self.trajectory.at_time(period)[0]) - at) / period
        self.last = (mean, at)
        return mean

    def acceleration(self, period: float) -> np.ndarray:
        """The profile's acceleration at the end of the period commanded last, rad/s^2."""
        return np.array(self.trajectory.at_time(period)[2])

    def reset(self) -> None:
        self.last = None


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
