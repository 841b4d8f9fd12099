"""Hard limits on the joint rates: one scale to the velocity limits, and the rates from which every joint
can still stop on its reach limit.

The paper's weights (eqs. 14-16) make motion near a limit expensive, nothing forbids it: a twist that
needs a joint past its limit drives it there.  These bounds forbid it, on every path of the servo (the
RRL solved without the joints that reach them, core/rrl.py bounded_rrl_kernel; a jog; the last stage of
the pipeline, core/pipeline.py ReachLimit).  An extension of the paper, as MoveIt Servo's
joint_limit_margins and pink's configuration limits are of theirs.
"""

import numpy as np

from krpm_ros.core.kernels import compiled


@compiled
def scale_to_limits(rates: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, float]:
    """Joint rates scaled by one factor, so that every |w_i| <= limit_i and the direction is kept.

    w' = w / max(1, max_i |w_i| / limit_i): per-joint clipping would change the direction of w,
    and so the hand motion J w of eq. 3.

    Args:
        rates: (n,) joint rates w, rad/s (float arrays, as every kernel takes).
        limits: (n,) largest joint rates, rad/s (> 0).
    Returns:
        (the scaled rates, the factor in (0, 1] applied).

    Example:
        >>> rates, factor = scale_to_limits(np.array([2.0, -1.0]), np.array([1.0, 1.0]))
        >>> rates, float(factor)
        (array([ 1. , -0.5]), 0.5)
    """
    ratio = 0.0
    for i in range(rates.shape[0]):
        ratio = np.maximum(ratio, abs(rates[i]) / limits[i])  # np.maximum: a NaN rate makes the ratio NaN
    if ratio <= 1.0:
        return rates, 1.0
    return rates / ratio, 1.0 / ratio


@compiled
def stopping_rate(distance: float, acceleration: float, period: float) -> float:
    """The largest rate toward a limit `distance` away from which a joint still stops on it, braking by at
    most a T a period, and allowing the arm a period of lag.

    A drive follows its command late (the simulated arm's velocity servos by 1 / velocity_gain, a real
    arm's by its controller's period), so after the command at v the joint may go on at v one period
    more; then, slowed by a T a step from v = (K + f) a T (0 <= f < 1), it moves at v, v - a T, ...,
    f a T.  In all a distance D(v) = T ((K + 2) v - a T K (K + 1) / 2), whose inverse at d is

        K = floor((sqrt(9 + 8 d / (a T^2)) - 3) / 2),   v = (d / T + a T K (K + 1) / 2) / (K + 2),

    so following this bound brakes by exactly a T each period and ends on the limit, a period's lag
    included; K = 0 (or no acceleration limit) is d / (2 T): the joint closes half the gap a period.
    0 at the limit or past it (held there, not pushed back: another controller may have put it there).

    Args:
        distance: d, rad from the joint to its limit (<= 0: at it or past it).
        acceleration: a, the joint's largest change of rate, rad/s^2 (> 0; inf: none).
        period: T, s, the control period.
    Returns:
        The rate, rad/s (>= 0).

    Example: 0.01 rad from its limit at 100 Hz, a joint may move at 0.32 rad/s if it brakes at 10 rad/s^2
    (0.32 for the lag, then 0.32, 0.22, 0.12, 0.02 rad/s: 0.01 rad), at 0.5 rad/s if it stops at once:

    >>> round(stopping_rate(0.01, 10.0, 0.01), 6), round(stopping_rate(0.01, np.inf, 0.01), 6)
    (0.32, 0.5)
    """
    if distance <= 0.0:
        return 0.0
    if not np.isfinite(acceleration):
        return 0.5 * distance / period
    step = acceleration * period  # a T, rad/s
    k = np.floor(0.5 * (np.sqrt(9.0 + 8.0 * distance / (step * period)) - 3.0))
    return (distance / period + 0.5 * step * k * (k + 1.0)) / (k + 2.0)


@compiled
def braking_bounds(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, accelerations: np.ndarray,
                   period: float) -> tuple[np.ndarray, np.ndarray]:
    """Each joint's rate bounds at angles q: lowest_i <= w_i <= highest_i keeps it inside its reach limits
    (stopping_rate toward each; -inf, inf for an unlimited joint); 0 always lies within them.

    Args:
        q: (n,) joint angles, rad (float arrays, as every kernel takes).
        lower, upper: (n,) reach limits, rad.
        accelerations: (n,) acceleration limits, rad/s^2 (inf: none).
        period: the control period, s.
    Returns:
        (lowest (n,) <= 0, highest (n,) >= 0), rad/s.

    Example: a joint 0.005 rad below its upper limit may not move up more than 0.25 rad/s at 100 Hz:

    >>> lowest, highest = braking_bounds(np.array([0.995]), -np.ones(1), np.ones(1), np.full(1, np.inf), 0.01)
    >>> lowest.round(3), highest.round(3)
    (array([-99.75]), array([0.25]))
    """
    n = q.shape[0]
    lowest, highest = np.empty(n), np.empty(n)
    for i in range(n):
        lowest[i] = -stopping_rate(q[i] - lower[i], accelerations[i], period) if np.isfinite(lower[i]) else -np.inf
        highest[i] = stopping_rate(upper[i] - q[i], accelerations[i], period) if np.isfinite(upper[i]) else np.inf
    return lowest, highest


@compiled
def within_bounds(rates: np.ndarray, lowest: np.ndarray, highest: np.ndarray) -> bool:
    """Whether every rate lies within its bounds, to rounding (1e-12 rad/s); a zero bound (a joint on its
    limit, or past it) exactly: not even rounding moves a joint further out."""
    for i in range(rates.shape[0]):
        low = lowest[i] - 1e-12 if lowest[i] != 0.0 else 0.0
        high = highest[i] + 1e-12 if highest[i] != 0.0 else 0.0
        if not low <= rates[i] <= high:
            return False
    return True


@compiled
def largest_share(base: np.ndarray, change: np.ndarray, lowest: np.ndarray, highest: np.ndarray) -> float:
    """The largest t in [0, 1] with lowest <= base + t change <= highest, for rates `base` within the bounds.

    Args:
        base: (n,) rates within the bounds, rad/s.
        change: (n,) the change wanted, rad/s.
        lowest, highest: (n,) the bounds.
    Returns:
        t.

    Example:
        >>> float(largest_share(np.array([0.5, 0.0]), np.array([1.0, -1.0]), np.full(2, -0.25), np.ones(2)))
        0.25
    """
    share = 1.0
    for i in range(base.shape[0]):
        if base[i] + change[i] > highest[i]:
            share = min(share, max(0.0, (highest[i] - base[i]) / change[i]))
        elif base[i] + change[i] < lowest[i]:
            share = min(share, max(0.0, (lowest[i] - base[i]) / change[i]))
    return share


@compiled
def brake_to_reach(rates: np.ndarray, last: np.ndarray, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   accelerations: np.ndarray, period: float, dt: float) -> tuple[np.ndarray, bool]:
    """Joint rates brought back within their braking_bounds, each braking by at most its acceleration limit
    from the last rates sent, and never so fast that the next period ends past its reach limit.

    The braking bounds are the plan (the RRL's and a jog's); one factor for all joints' change (the
    acceleration limit's), an arm that lags its commands or a tick that comes late can leave a joint
    faster than its bound.  It brakes on its own, at up to a dt, back onto its bound; the one-period
    bound (the next period ends on the limit, no lag allowed for) is what no command may pass.

    Args:
        rates: (n,) joint rates, rad/s.  last: (n,) the rates sent last, rad/s.  q: (n,) joint angles, rad.
        lower, upper, accelerations, period: as braking_bounds'.  dt: s since the last rates were sent.
    Returns:
        (the rates: `rates` itself when none is changed, a new array otherwise; whether any was).

    Example: a joint 0.001 rad from its upper limit, at 100 Hz with no acceleration limit, may move up at
    0.05 rad/s (half the gap a period, for the drive's lag), no faster:

    >>> brake_to_reach(np.array([0.5, 0.5]), np.array([0.5, 0.5]), np.array([0.999, 0.0]), -np.ones(2),
    ...                np.ones(2), np.full(2, np.inf), 0.01, 0.01)
    (array([0.05, 0.5 ]), True)
    """
    lowest, highest = braking_bounds(q, lower, upper, accelerations, period)
    if within_bounds(rates, lowest, highest):
        return rates, False
    out = rates.copy()
    for i in range(q.shape[0]):
        step = accelerations[i] * dt
        if out[i] > highest[i]:
            out[i] = min(out[i], max(highest[i], last[i] - step))
        elif out[i] < lowest[i]:
            out[i] = max(out[i], min(lowest[i], last[i] + step))
        # the next period ends on the limit at most
        out[i] = min(max(out[i], min(0.0, (lower[i] - q[i]) / period)), max(0.0, (upper[i] - q[i]) / period))
    return out, True
