"""Timing of a planned goal move, so that an arm can be driven along it at its rate limits."""

from typing import NamedTuple, Optional

import numpy as np

from krpm_ros.core.jerk import UNLIMITED_ACCELERATION, UNLIMITED_JERK, jerk_limited_times


class TimedPath(NamedTuple):
    """Joint waypoints (k, n) and the time (k,) at which each is reached, from 0."""

    positions: np.ndarray
    times: np.ndarray

    @property
    def duration(self) -> float:
        """Time of the last waypoint, s."""
        return float(self.times[-1])

    def sample(self, t: float) -> tuple:
        """The reference joint angles and rates at time t: linear between waypoints, still after the end.

        Args:
            t: s from the start.

        Returns:
            (positions (n,) rad, rates (n,) rad/s).
        """
        if t >= self.times[-1]:
            return self.positions[-1], np.zeros(self.positions.shape[1])
        i = int(np.searchsorted(self.times, t, side='right')) - 1
        i = max(i, 0)
        dt = self.times[i + 1] - self.times[i]
        rate = (self.positions[i + 1] - self.positions[i]) / dt
        return self.positions[i] + rate * (t - self.times[i]), rate


def time_waypoints(positions: np.ndarray, velocity_limits: np.ndarray, speed_scale: float = 0.5,
                   min_segment: float = 1e-3, acceleration_limits: Optional[np.ndarray] = None,
                   jerk_limits: Optional[np.ndarray] = None) -> TimedPath:
    """Times for joint waypoints: each segment as fast as its slowest joint allows, and with
    acceleration limits a start from rest and a stop at rest within them (ramped_in_and_out), with jerk
    limits too.

    Segment j lasts max(max_i |q_(j+1),i - q_j,i| / (speed_scale vmax_i), min_segment).

    Args:
        positions: (k, n) joint waypoints, rad.
        velocity_limits: (n,) largest joint rates, rad/s.
        speed_scale: the share of the velocity limits planned (the rest is left to feedback).
        min_segment: the shortest segment, s.
        acceleration_limits: (n,) largest joint accelerations, rad/s^2 (inf: none); None for none.
        jerk_limits: (n,) largest joint jerks, rad/s^3 (inf: none); None for none.

    Returns:
        The TimedPath.

    Example:

    >>> path = time_waypoints([[0.0, 0.0], [0.5, 0.1], [0.5, 0.1]], [1.0, 1.0])
    >>> print(path.times, path.sample(0.5)[0])
    [0.    1.    1.001] [0.25 0.05]
    >>> print(time_waypoints([[0.0, 0.0], [0.5, 0.1]], [1.0, 1.0], acceleration_limits=[1.0, 1.0]).times)
    [0.  1.5]
    """
    positions = np.asarray(positions, dtype=float)
    steps = np.abs(np.diff(positions, axis=0)) / (speed_scale * np.asarray(velocity_limits, dtype=float))
    durations = np.maximum(steps.max(axis=1, initial=0.0), min_segment)
    path = TimedPath(positions, np.concatenate([[0.0], np.cumsum(durations)]))
    return path if acceleration_limits is None else ramped_in_and_out(path, acceleration_limits, jerk_limits)


def ramped_in_and_out(path: TimedPath, acceleration_limits: np.ndarray,
                      jerk_limits: Optional[np.ndarray] = None) -> TimedPath:
    """The same waypoints, re-timed to start and end at rest within the acceleration (and jerk) limits.

    Time runs through the velocity-timed path as tau(t): its speed tau' rises from 0 to 1 (the
    velocity timing) and falls back to 0 at the end with |tau''| <= alpha, the time-optimal trapezoid
    (a triangle when the path is too short to reach tau' = 1; ruckig's one-axis profile without a jerk
    limit). In a segment q' = (dq/dtau) tau' and q'' = (dq/dtau) tau'', so
        alpha = min_i a_i / max_j |dq_i/dtau|_j
    keeps every joint within its limit a_i while speeding up and slowing down. With jerk limits j_i,
    q''' = (dq/dtau) tau''' on a segment, so beta = min_i j_i / max_j |dq_i/dtau|_j bounds tau''' and
    ruckig's time-optimal one-axis profile gives tau(t) (core/jerk.py jerk_limited_times).  The joint rates
    still change at once at the waypoints inside the path (small for the paper's straight-line steps; one
    segment, a joint goal, has none).

    Args:
        path: a velocity-timed path (time_waypoints).
        acceleration_limits: (n,) rad/s^2 (inf: none).
        jerk_limits: (n,) rad/s^3 (inf: none); None for none.

    Returns:
        The re-timed TimedPath, or `path` itself when no joint is limited or it does not move.
    """
    rates = np.abs(np.diff(path.positions, axis=0)) / np.diff(path.times)[:, None]
    peak = rates.max(axis=0, initial=0.0)
    with np.errstate(divide='ignore'):
        alpha = np.min(np.asarray(acceleration_limits, dtype=float) / peak)
    length = path.duration
    if jerk_limits is not None and np.isfinite(jerk_limits).any() and length > 0.0:
        with np.errstate(divide='ignore'):
            beta = np.min(np.asarray(jerk_limits, dtype=float) / peak)
        alpha = alpha if np.isfinite(alpha) else UNLIMITED_ACCELERATION
        beta = beta if np.isfinite(beta) else UNLIMITED_JERK
        return TimedPath(path.positions, jerk_limited_times(length, 1.0, alpha, beta, path.times))
    if not (np.isfinite(alpha) and length > 0.0):
        return path
    speed = min(1.0, np.sqrt(alpha * length))  # the cruise tau' (below 1: a triangle)
    ramp_length, ramp_time = speed * speed / (2.0 * alpha), speed / alpha
    total = ramp_time * 2.0 + (length - 2.0 * ramp_length) / speed
    tau = path.times
    times = np.where(tau <= ramp_length, np.sqrt(2.0 * tau / alpha),
                     np.where(tau >= length - ramp_length,
                              total - np.sqrt(2.0 * np.maximum(length - tau, 0.0) / alpha),
                              ramp_time + (tau - ramp_length) / speed))
    return TimedPath(path.positions, times)
