"""Slowing down before a singular configuration, for the undamped RRL of the servo.

Undamped, eq. 8 asks for ever larger joint rates as the arm nears a singular
configuration (the paper's arm stretched out: condition of J A^-1 J^T about
110 / d^2 at d rad from it).  Scaled to the velocity limits, the joints then
move at full speed, a control period jumps past the singular configuration to
its mirror image, and the arm chatters between the two at its velocity limits:
the singular_condition test of optimal_rrl never sees the ~1e-3 rad band where
it would stop it.  So, as MoveIt Servo does, the servo's rates are scaled down
while they drive the arm toward a singular configuration.

The measure is g = condition^-1/2, which falls in proportion to the distance
from the singular configuration.  A probe step along the rates gives how fast
it falls; the rates are scaled so that g would reach STOP_AT of the singular
threshold no sooner than `horizon` seconds from now.  Held to that, g approaches the
threshold exponentially with time constant `horizon` and never jumps past it
(a control period of 0.01 s moves 1/20 of the way at horizon 0.2 s): the arm
slows and stops short of the singular configuration; moving away is never
slowed.  numpy only, like the core.
"""

from typing import NamedTuple

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.kinematics import jacobian
from krpm_ros.core.rrl import optimal_rrl

HORIZON = 0.2  # s: the time constant of the approach to singular_condition
PROBE = 1e-3   # s: the probe step along the rates
# The probe (a second Jacobian and condition) runs only above this share of
# singular_condition: 1e-5 of 1e8 is about 0.3 rad from the paper arm's stretched-out
# configuration, where a full-speed approach is still over a second away.
PROBE_FROM = 1e-5
# The approach ends at this share of singular_condition, short of it: past it, the undamped
# optimal_rrl returns zero rates whatever the command, and the arm could not be driven out again.
STOP_AT = 0.25


class Approach(NamedTuple):
    """scale: factor in [0, 1] for the rates; seconds: time to the singular threshold at the unscaled rates."""

    scale: float
    seconds: float


def condition(arm: Arm, q: np.ndarray, weights: np.ndarray) -> float:
    """Condition number of J A^-1 J^T at q, as the RRL (eq. 8) finds it.

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.
        weights: (n,) the diagonal of A.

    Returns:
        The condition number (inf when J A^-1 J^T is not invertible).
    """
    return optimal_rrl(jacobian(arm, q), np.zeros(arm.m), weights).condition


def approach(arm: Arm, q: np.ndarray, rates: np.ndarray, weights: np.ndarray, condition_now: float,
             singular_condition: float, horizon: float = HORIZON) -> Approach:
    """How much to slow `rates` so that g = condition^-1/2 nears the threshold no faster than `horizon`.

    With g_stop = (STOP_AT singular_condition)^-1/2 and dg/dt from a probe step of PROBE s along
    the rates: seconds = (g - g_stop) / (-dg/dt), scale = min(1, seconds / horizon); scale 1 when
    the rates do not lower g or the condition is below PROBE_FROM singular_condition.

    Args:
        arm: the arm.
        q: (n,) joint angles, rad.
        rates: (n,) the commanded joint rates, rad/s.
        weights: (n,) the diagonal of A they were resolved with.
        condition_now: the condition number of J A^-1 J^T at q.
        singular_condition: the RRL's threshold.
        horizon: the time constant of the approach, s.

    Returns:
        Approach: the scale in [0, 1] and the seconds to the threshold at the unscaled rates.
    """
    if condition_now < PROBE_FROM * singular_condition:  # first: the test of almost every period, one float's
        return Approach(1.0, np.inf)
    rates = np.asarray(rates, dtype=float)
    if not np.any(rates):
        return Approach(1.0, np.inf)
    g_goal = STOP_AT ** -0.5 * singular_condition ** -0.5
    g = condition_now ** -0.5
    falling = (g - condition(arm, np.asarray(q, dtype=float) + PROBE * rates, weights) ** -0.5) / PROBE
    if not falling > 0.0:  # moving away from (or along) the singular configuration: never slowed
        return Approach(1.0, np.inf)
    if g <= g_goal:
        return Approach(0.0, 0.0)
    seconds = (g - g_goal) / falling
    return Approach(min(1.0, seconds / horizon), seconds)
