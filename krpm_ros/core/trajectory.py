"""Timing of a planned goal move, so that an arm can be driven along it at its rate limits."""

from typing import NamedTuple

import numpy as np


class TimedPath(NamedTuple):
    """Joint waypoints (k, n) and the time (k,) at which each is reached, from 0."""

    positions: np.ndarray
    times: np.ndarray

    @property
    def duration(self):
        """Time of the last waypoint, s."""
        return float(self.times[-1])

    def sample(self, t):
        """The reference joint angles and rates at time t (linear between waypoints, still after the end)."""
        if t >= self.times[-1]:
            return self.positions[-1], np.zeros(self.positions.shape[1])
        i = int(np.searchsorted(self.times, t, side='right')) - 1
        i = max(i, 0)
        dt = self.times[i + 1] - self.times[i]
        rate = (self.positions[i + 1] - self.positions[i]) / dt
        return self.positions[i] + rate * (t - self.times[i]), rate


def time_waypoints(positions, velocity_limits, speed_scale=0.5, min_segment=1e-3):
    """Times for joint waypoints: each segment as fast as its slowest joint allows at
    speed_scale times the velocity limits (the rest left to feedback), at least min_segment s."""
    positions = np.asarray(positions, dtype=float)
    steps = np.abs(np.diff(positions, axis=0)) / (speed_scale * np.asarray(velocity_limits, dtype=float))
    durations = np.maximum(steps.max(axis=1, initial=0.0), min_segment)
    return TimedPath(positions, np.concatenate([[0.0], np.cumsum(durations)]))
