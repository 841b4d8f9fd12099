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


# Kernel numbers of the algorithms, the first of a weighting's `kernel` pair
# (KERNEL_ prefix: TOLERANCE is the paper's tolerance zone above).
KERNEL_FIXED, KERNEL_TOLERANCE, KERNEL_TOLERANCE_RELEASE, KERNEL_GRADED = range(4)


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
    return fixed_weights(q, params)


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


ALGORITHMS = {cls.name: cls for cls in (FixedWeights, ToleranceWeights, ToleranceReleaseWeights, GradedWeights)}


def make_weighting(name: str, abig: float = ABIG, tolerance: float = TOLERANCE,
                   fixed_weights: Optional[Sequence[float]] = None) -> Weighting:
    """The weighting algorithm `name` with its parameters, checked.

    Args:
        name: one of ALGORITHMS ('none', 'tolerance', 'tolerance_release', 'graded').
        abig: the largest weight, >= 1 (algorithms 1-3).
        tolerance: width of the zone near a limit, rad >= 0 (algorithms 1-2).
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
    return ALGORITHMS[name](abig, tolerance)
