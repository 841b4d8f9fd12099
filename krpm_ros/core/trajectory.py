"""Timing of a planned goal move, so that an arm can be driven along it at its rate limits."""

from typing import NamedTuple

import numpy as np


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
                   min_segment: float = 1e-3) -> TimedPath:
    """Times for joint waypoints: each segment as fast as its slowest joint allows.

    Segment j lasts max(max_i |q_(j+1),i - q_j,i| / (speed_scale vmax_i), min_segment).

    Args:
        positions: (k, n) joint waypoints, rad.
        velocity_limits: (n,) largest joint rates, rad/s.
        speed_scale: the share of the velocity limits planned (the rest is left to feedback).
        min_segment: the shortest segment, s.

    Returns:
        The TimedPath.

    Example:

    >>> path = time_waypoints([[0.0, 0.0], [0.5, 0.1], [0.5, 0.1]], [1.0, 1.0])
    >>> print(path.times, path.sample(0.5)[0])
    [0.    1.    1.001] [0.25 0.05]
    """
    positions = np.asarray(positions, dtype=float)
    steps = np.abs(np.diff(positions, axis=0)) / (speed_scale * np.asarray(velocity_limits, dtype=float))
    durations = np.maximum(steps.max(axis=1, initial=0.0), min_segment)
    return TimedPath(positions, np.concatenate([[0.0], np.cumsum(durations)]))
