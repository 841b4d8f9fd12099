"""Reach-avoidance weighting: the diagonal of A in eq. 8, recomputed every step.

Each algorithm is a compiled function of q the joint angles, direction the
sign of each joint's last motion (0 when unknown) and lower/upper the reach
limits, and a small object with `weights(q, direction, lower, upper)` that
calls it.  A large A_ii makes joint i move less (eq. 7 penalises a_ii w_i^2),
so the other joints make up the hand motion.  A new algorithm is a new
function, a kernel number dispatched in `algorithm_weights` (the compiled
goal move calls it), and a class registered in ALGORITHMS.
"""

from dataclasses import dataclass
from functools import cached_property
from typing import Optional, Sequence

import numpy as np

from krpm_ros.core.kernels import as_floats, compiled

# The paper's values (Figure 4): ABIG = 100 and a tolerance zone of 10 degrees.
ABIG = 100.0
TOLERANCE = float(np.radians(10.0))


@compiled
def fixed_weights(q: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Algorithm 0, no avoidance: A = I, or the fixed per-joint values (Figure 3).

    Args:
        q: (n,) joint angles (only their number is used).
        values: (n,) fixed weights, or empty for A = I.

    Returns:
        The diagonal of A, (n,).
    """
    return np.ones(len(q)) if len(values) == 0 else values.copy()


@compiled
def tolerance_weights(q: np.ndarray, direction: np.ndarray, lower: np.ndarray, upper: np.ndarray, abig: float,
                      tolerance: float, release: bool) -> np.ndarray:
    """Algorithms 1 and 2: A_ii = ABIG while joint i is within `tolerance` of a reach limit, else 1.

    Algorithm 1: A_ii = ABIG if q_i - lower_i < tolerance or upper_i - q_i < tolerance, else 1.
    Algorithm 2 (release): as 1, but A_ii = 1 while joint i moves away from the limit it is near
    (direction_i > 0 near lower_i, direction_i < 0 near upper_i).

    Args:
        q, direction, lower, upper: (n,) joint angles, signs of the last motion, reach limits (rad).
        abig: the weight of a joint in the zone (the paper's ABIG).
        tolerance: width of the zone, rad.
        release: algorithm 2 instead of 1.

    Returns:
        The diagonal of A, (n,).
    """
    A = np.ones(len(q))
    for i in range(len(q)):
        near_lower, near_upper = q[i] - lower[i] < tolerance, upper[i] - q[i] < tolerance
        if release:
            near_lower &= not direction[i] > 0
            near_upper &= not direction[i] < 0
        if near_lower or near_upper:
            A[i] = abig
    return A


@compiled
def graded_weights(q: np.ndarray, direction: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   abig: float) -> np.ndarray:
    """Algorithm 3: A_ii graded linearly from 1 at mid-range to ABIG at either limit, 1 toward mid-range.

    With mid_i = (lower_i + upper_i) / 2 and half_i = (upper_i - lower_i) / 2:
    A_ii = 1 + (ABIG - 1) min(|q_i - mid_i| / half_i, 1), unless direction_i (q_i - mid_i) < 0
    (joint i moving toward mid-range), then A_ii = 1.  No tolerance zone; continuous joints
    (an infinite limit) stay at 1.

    Args:
        q, direction, lower, upper: (n,) joint angles, signs of the last motion, reach limits (rad).
        abig: the weight at a limit.

    Returns:
        The diagonal of A, (n,).
    """
    A = np.ones(len(q))
    for i in range(len(q)):
        if not (np.isfinite(lower[i]) and np.isfinite(upper[i])):
            continue
        mid, half = (lower[i] + upper[i]) / 2.0, (upper[i] - lower[i]) / 2.0
        offset = q[i] - mid
        if not direction[i] * offset < 0:
            A[i] = 1.0 + (abig - 1.0) * min(abs(offset) / half, 1.0)
    return A


# Largest weight of the weighted least norm and the weight of a clamped joint: a joint with it moves
# 1e-6 of the others (as the nodes' largest abig), and the weights stay finite in ~/status.
MAX_WEIGHT = 1e6


@compiled
def joint_limit_gradient(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The gradient of the joint-limit performance criterion of Chan & Dubey (1995, after Zghal et al. 1990).

    H(q) = sum_i (upper_i - lower_i)^2 / (4 (upper_i - q_i)(q_i - lower_i)): 1 per joint at mid-range,
    infinite at a limit.
    dH/dq_i = (upper_i - lower_i)^2 (2 q_i - upper_i - lower_i) / (4 (upper_i - q_i)^2 (q_i - lower_i)^2),
    0 at mid-range, growing toward either limit; 0 for a continuous joint (an infinite limit).

    Args:
        q, lower, upper: (n,) joint angles and reach limits, rad.

    Returns:
        dH/dq, (n,).
    """
    gradient = np.zeros(len(q))
    for i in range(len(q)):
        if np.isfinite(lower[i]) and np.isfinite(upper[i]):
            span, to_upper, to_lower = upper[i] - lower[i], upper[i] - q[i], q[i] - lower[i]
            gradient[i] = span * span * (2.0 * q[i] - upper[i] - lower[i]) / (
                4.0 * to_upper * to_upper * to_lower * to_lower)
    return gradient


@compiled
def weighted_least_norm_weights(q: np.ndarray, direction: np.ndarray, lower: np.ndarray,
                                upper: np.ndarray) -> np.ndarray:
    """Chan & Dubey's weighted least norm (1995): A_ii = 1 + |dH/dq_i| while joint i moves
    toward a limit (|dH/dq_i| not decreasing), else 1; at most MAX_WEIGHT.

    |dH/dq_i| grows with the distance from mid-range, so "not decreasing" is direction_i (q_i - mid_i) >= 0
    (an unknown direction, 0, counts as toward).

    Args:
        q, direction, lower, upper: (n,) joint angles, signs of the last motion, reach limits (rad).

    Returns:
        The diagonal of A, (n,).
    """
    gradient = joint_limit_gradient(q, lower, upper)
    A = np.ones(len(q))
    for i in range(len(q)):
        if not direction[i] * gradient[i] < 0:
            A[i] = min(1.0 + abs(gradient[i]), MAX_WEIGHT)
    return A


@compiled
def clamp_weights(q: np.ndarray, direction: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  zone: float) -> np.ndarray:
    """Hard clamp: a joint within `zone` of a limit, not moving away from it, leaves the solution
    (A_ii = MAX_WEIGHT: its column of J A^-1 J^T vanishes and the other joints do the task); it comes
    back once its own (tiny) rate points away from the limit, i.e. when the task would free it.

    A_ii = MAX_WEIGHT if (q_i - lower_i < zone and direction_i <= 0) or (upper_i - q_i < zone and
    direction_i >= 0), else 1.

    Args:
        q, direction, lower, upper: (n,) joint angles, signs of the last motion, reach limits (rad).
        zone: how near a limit a joint is clamped, rad (>= 0).

    Returns:
        The diagonal of A, (n,).
    """
    A = np.ones(len(q))
    for i in range(len(q)):
        if (q[i] - lower[i] < zone and direction[i] <= 0) or (upper[i] - q[i] < zone and direction[i] >= 0):
            A[i] = MAX_WEIGHT
    return A


# Kernel numbers of the algorithms, the first of a weighting's `kernel` pair
# (KERNEL_ prefix: TOLERANCE is the paper's tolerance zone above).
(KERNEL_FIXED, KERNEL_TOLERANCE, KERNEL_TOLERANCE_RELEASE, KERNEL_GRADED, KERNEL_WEIGHTED_LEAST_NORM, KERNEL_CLAMP,
 KERNEL_GRADIENT_PROJECTION) = range(7)


@compiled
def algorithm_weights(weighting: tuple, q: np.ndarray, direction: np.ndarray, lower: np.ndarray,
                      upper: np.ndarray) -> np.ndarray:
    """The diagonal of A of the algorithm `weighting`, for the compiled loops.

    Args:
        weighting: the pair (kernel number, params) of a weighting's `kernel`.
        q, direction, lower, upper: (n,) joint angles, signs of the last motion, reach limits (rad).

    Returns:
        The diagonal of A, (n,).
    """
    number, params = weighting
    if number == KERNEL_TOLERANCE or number == KERNEL_TOLERANCE_RELEASE:
        return tolerance_weights(q, direction, lower, upper, params[0], params[1],
                                 number == KERNEL_TOLERANCE_RELEASE)
    if number == KERNEL_GRADED:
        return graded_weights(q, direction, lower, upper, params[0])
    if number == KERNEL_WEIGHTED_LEAST_NORM:
        return weighted_least_norm_weights(q, direction, lower, upper)
    if number == KERNEL_CLAMP:
        return clamp_weights(q, direction, lower, upper, params[0])
    if number == KERNEL_GRADIENT_PROJECTION:
        return np.ones(len(q))
    return fixed_weights(q, params)


@compiled
def null_space_preference(weighting: tuple, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                          per_move: bool) -> np.ndarray:
    """The joint motion z the algorithm `weighting` wants in the null space of J (krpm_ros.core.rrl's
    null_space_motion_kernel projects it there): gradient projection's -gain dH/dq (Liegeois 1977), zero
    for every other algorithm.

    Args:
        weighting: the pair (kernel number, params) of a weighting's `kernel`.
        q, lower, upper: (n,) joint angles and reach limits (rad).
        per_move: the gain of a whole goal move (rad), else of the servo (rad/s).

    Returns:
        z, (n,).
    """
    number, params = weighting
    if number == KERNEL_GRADIENT_PROJECTION:
        return -params[0 if per_move else 1] * mid_range_gradient(q, lower, upper)
    return np.zeros(len(q))


@compiled
def mid_range_gradient(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The gradient of Liegeois' distance from mid-range (1977):
    H(q) = 1/n sum_i ((q_i - mid_i) / (upper_i - mid_i))^2, dH/dq_i = 2 (q_i - mid_i) / (n half_i^2),
    with mid_i and half_i the middle and half-width of joint i's range; 0 for a continuous joint.

    Args:
        q, lower, upper: (n,) joint angles and reach limits, rad.

    Returns:
        dH/dq, (n,).
    """
    gradient = np.zeros(len(q))
    for i in range(len(q)):
        if np.isfinite(lower[i]) and np.isfinite(upper[i]):
            mid, half = (lower[i] + upper[i]) / 2.0, (upper[i] - lower[i]) / 2.0
            gradient[i] = 2.0 * (q[i] - mid) / (len(q) * half * half)
    return gradient


class Weighting:
    """A reach-avoidance algorithm: its `name` (a key of ALGORITHMS, rrl_node's `algorithm`), its
    `kernel` (kernel number, params) for algorithm_weights, and weights() through that kernel."""

    def weights(self, q: np.ndarray, direction: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """The diagonal of A for joint angles q, last motion directions, and reach limits.

        Args:
            q, direction, lower, upper: (n,) joint angles, signs of the last motion (0 when
                unknown), reach limits (rad).

        Returns:
            The diagonal of A, (n,), every entry >= 1.
        """
        return algorithm_weights(self.kernel, *as_floats(q, direction, lower, upper))


@dataclass(frozen=True)
class FixedWeights(Weighting):
    """Algorithm 0, no avoidance: A = I, or fixed per-joint weights (as in Figure 3).

    Example: the weights do not depend on the joint angles.

    >>> lower, upper = np.radians([-100.0] * 4), np.radians([100.0] * 4)
    >>> q, direction = np.radians([0.0, 95.0, -95.0, 50.0]), np.array([0.0, 1.0, 1.0, -1.0])
    >>> print(FixedWeights().weights(q, direction, lower, upper))
    [1. 1. 1. 1.]
    >>> print(FixedWeights((1.0, 2.0, 1.0, 1.0)).weights(q, direction, lower, upper))
    [1. 2. 1. 1.]
    """

    values: tuple = None

    name = 'none'

    @cached_property
    def kernel(self) -> tuple:
        """(kernel number, params) for algorithm_weights: the fixed weights (none: empty)."""
        return KERNEL_FIXED, np.array(self.values or (), dtype=float)


@dataclass(frozen=True)
class ToleranceWeights(Weighting):
    """Algorithm 1: A_ii = ABIG when joint i is within `tolerance` of a reach limit, else 1.

    Example: the paper's ABIG = 100 and 10 deg; joints 2 and 3 are 5 deg from a limit
    of +-100 deg, whichever way they move.

    >>> lower, upper = np.radians([-100.0] * 4), np.radians([100.0] * 4)
    >>> q, direction = np.radians([0.0, 95.0, -95.0, 50.0]), np.array([0.0, 1.0, 1.0, -1.0])
    >>> ToleranceWeights()
    ToleranceWeights(abig=100.0, tolerance=0.17453292519943295)
    >>> print(ToleranceWeights().weights(q, direction, lower, upper))
    [  1. 100. 100.   1.]
    """

    abig: float = ABIG
    tolerance: float = TOLERANCE

    name = 'tolerance'
    number = KERNEL_TOLERANCE

    @cached_property
    def kernel(self) -> tuple:
        """(kernel number, params) for algorithm_weights: ABIG, tolerance."""
        return self.number, np.array([self.abig, self.tolerance], dtype=float)


@dataclass(frozen=True)
class ToleranceReleaseWeights(ToleranceWeights):
    """Algorithm 2: as algorithm 1, but A_ii = 1 while joint i moves away from the limit it is near.

    Example: joint 3, near its lower limit, moves up (away from it) and is released;
    joint 2 moves on toward its upper limit and stays heavy.

    >>> lower, upper = np.radians([-100.0] * 4), np.radians([100.0] * 4)
    >>> q, direction = np.radians([0.0, 95.0, -95.0, 50.0]), np.array([0.0, 1.0, 1.0, -1.0])
    >>> print(ToleranceReleaseWeights().weights(q, direction, lower, upper))
    [  1. 100.   1.   1.]
    """

    name = 'tolerance_release'
    number = KERNEL_TOLERANCE_RELEASE


@dataclass(frozen=True)
class GradedWeights(Weighting):
    """Algorithm 3: A_ii graded linearly from 1 at mid-range to ABIG at either limit,
    and 1 while joint i moves toward mid-range.  No tolerance zone.

    Example: joint 2 at 95% of its half-range moves on outward, 1 + 99 * 0.95;
    joints 3 and 4 move toward mid-range.

    >>> lower, upper = np.radians([-100.0] * 4), np.radians([100.0] * 4)
    >>> q, direction = np.radians([0.0, 95.0, -95.0, 50.0]), np.array([0.0, 1.0, 1.0, -1.0])
    >>> print(GradedWeights().weights(q, direction, lower, upper))
    [ 1.   95.05  1.    1.  ]
    """

    abig: float = ABIG

    name = 'graded'

    @cached_property
    def kernel(self) -> tuple:
        """(kernel number, params) for algorithm_weights: ABIG."""
        return KERNEL_GRADED, np.array([self.abig], dtype=float)


@dataclass(frozen=True)
class WeightedLeastNormWeights(Weighting):
    """Chan & Dubey's weighted least norm: A_ii = 1 + |dH/dq_i| of the joint-limit criterion H while
    joint i moves toward a limit, else 1 (joint_limit_gradient, weighted_least_norm_weights).

    T. F. Chan and R. V. Dubey, "A weighted least-norm solution based scheme for avoiding joint limits
    for redundant joint manipulators", IEEE Transactions on Robotics and Automation 11(2), 286-292, 1995.

    Example: at mid-range |dH/dq| = 0; joint 2 at 95 of +-100 deg moves on outward:
    dH/dq = 200^2 * 190 / (4 * 5^2 * 195^2) deg^-1 = 1.998 deg^-1 = 114.5 rad^-1, A_22 = 115.5;
    joints 3 and 4 move toward mid-range and keep 1.

    >>> lower, upper = np.radians([-100.0] * 4), np.radians([100.0] * 4)
    >>> q, direction = np.radians([0.0, 95.0, -95.0, 50.0]), np.array([0.0, 1.0, 1.0, -1.0])
    >>> print(np.round(WeightedLeastNormWeights().weights(q, direction, lower, upper), 2))
    [  1.   115.52   1.     1.  ]
    """

    name = 'weighted_least_norm'

    @cached_property
    def kernel(self) -> tuple:
        """(kernel number, params) for algorithm_weights: no params."""
        return KERNEL_WEIGHTED_LEAST_NORM, np.empty(0)


@dataclass(frozen=True)
class ClampWeights(Weighting):
    """Hard clamp: a joint within `zone` of a limit and not moving away leaves the solution
    (A_ii = MAX_WEIGHT) until the task moves it away from the limit (clamp_weights).

    The joint clamping of inverse-kinematics solvers (P. Baerlocher and R. Boulic, "An inverse
    kinematics architecture enforcing an arbitrary number of strict priority levels", The Visual
    Computer 20(6), 402-417, 2004), as a weighting: the limit ABIG -> infinity of algorithm 2, a zone
    because discrete steps must stop before a limit, not after it.

    Example: joint 2, 5 deg from +100 and moving on toward it, is clamped; joint 3, 5 deg from -100,
    moves away and is free.

    >>> lower, upper = np.radians([-100.0] * 4), np.radians([100.0] * 4)
    >>> q, direction = np.radians([0.0, 95.0, -95.0, 50.0]), np.array([0.0, 1.0, 1.0, -1.0])
    >>> print(ClampWeights().weights(q, direction, lower, upper))
    [1.e+00 1.e+06 1.e+00 1.e+00]
    """

    zone: float = TOLERANCE

    name = 'clamp'

    @cached_property
    def kernel(self) -> tuple:
        """(kernel number, params) for algorithm_weights: the zone."""
        return KERNEL_CLAMP, np.array([self.zone], dtype=float)


# Gains of gradient projection's null-space motion -gain dH/dq: over a whole goal move (the smallest
# of 3, 10, 30 that keeps the limits on the paper's Figures 4-6), and per second in the servo, where at
# a limit of the paper's arm it is 3 * 0.18 = 0.54 rad/s, within its velocity limits (1.57 rad/s).
MOVE_GAIN = 30.0
RATE_GAIN = 3.0


@dataclass(frozen=True)
class GradientProjection(Weighting):
    """Gradient projection: the pseudo-inverse (A = I, eq. 9) plus motion in the null space of J down
    the gradient of the distance from mid-range (null_space_preference, mid_range_gradient):
        w = J^+ v + (I - J^+ J) z,  z = -gain dH/dq,
    gain = move_gain over a goal move (spread over its straight-line steps), rate_gain per second in
    the servo, where the motion fades out toward a singular configuration (krpm_ros.core.rrl's step).

    A. Liegeois, "Automatic supervisory control of the configuration and behavior of multibody
    mechanisms", IEEE Transactions on Systems, Man, and Cybernetics 7(12), 868-871, 1977.

    Example: A = I whatever the joint angles; the null-space motion pulls joint 2 (95 deg) and
    joint 3 (-95 deg) back toward 0 and joint 4 (50 deg) less (servo: rad/s).

    >>> lower, upper = np.radians([-100.0] * 4), np.radians([100.0] * 4)
    >>> q, direction = np.radians([0.0, 95.0, -95.0, 50.0]), np.array([0.0, 1.0, 1.0, -1.0])
    >>> print(GradientProjection().weights(q, direction, lower, upper))
    [1. 1. 1. 1.]
    >>> print(np.round(GradientProjection().null_space_preference(q, lower, upper), 3))
    [-0.    -0.816  0.816 -0.43 ]
    """

    move_gain: float = MOVE_GAIN
    rate_gain: float = RATE_GAIN

    name = 'gradient_projection'

    @cached_property
    def kernel(self) -> tuple:
        """(kernel number, params) for algorithm_weights: the gains of a goal move and of the servo."""
        return KERNEL_GRADIENT_PROJECTION, np.array([self.move_gain, self.rate_gain], dtype=float)

    def null_space_preference(self, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                              per_move: bool = False) -> np.ndarray:
        """z = -gain dH/dq, the joint motion wanted in the null space of J.

        Args:
            q, lower, upper: (n,) joint angles and reach limits (rad).
            per_move: the gain of a goal move (rad), else the servo's (rad/s).

        Returns:
            z, (n,).
        """
        return null_space_preference(self.kernel, *as_floats(q, lower, upper), per_move)


ALGORITHMS = {cls.name: cls for cls in (FixedWeights, ToleranceWeights, ToleranceReleaseWeights, GradedWeights,
                                        WeightedLeastNormWeights, ClampWeights, GradientProjection)}


def make_weighting(name: str, abig: float = ABIG, tolerance: float = TOLERANCE,
                   fixed_weights: Optional[Sequence[float]] = None) -> Weighting:
    """The weighting algorithm `name` with its parameters, checked.

    Args:
        name: one of ALGORITHMS ('none', 'tolerance', 'tolerance_release', 'graded', the paper's;
            'weighted_least_norm', 'clamp', 'gradient_projection').
        abig: the largest weight, >= 1 (algorithms 1-3).
        tolerance: width of the zone near a limit, rad >= 0 (algorithms 1-2, and clamp's zone).
        fixed_weights: (n,) weights > 0 of algorithm 0 ('none'); None or empty for A = I.

    Returns:
        The Weighting.

    Raises:
        ValueError: with a message naming the bad value.
    """
    if name not in ALGORITHMS:
        raise ValueError(f"unknown weighting algorithm '{name}': use one of {', '.join(ALGORITHMS)}")
    if not (np.isfinite(abig) and abig >= 1.0):
        raise ValueError(f'abig must be a finite number >= 1 (got {abig})')
    if not (np.isfinite(tolerance) and tolerance >= 0.0):
        raise ValueError(f'tolerance must be a finite angle >= 0 rad (got {tolerance})')
    if name == FixedWeights.name:
        if fixed_weights is not None and len(fixed_weights) > 0:
            w = np.asarray(fixed_weights, dtype=float)
            if not np.all(np.isfinite(w) & (w > 0)):
                raise ValueError(f'fixed weights must be finite and > 0 (got {list(w)})')
            return FixedWeights(tuple(w))
        return FixedWeights()
    if name == GradedWeights.name:
        return GradedWeights(abig)
    if name == ClampWeights.name:
        return ClampWeights(tolerance)
    if name in (WeightedLeastNormWeights.name, GradientProjection.name):
        return ALGORITHMS[name]()
    return ALGORITHMS[name](abig, tolerance)
