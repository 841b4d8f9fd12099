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

import numpy as np

from krpm_ros.core.kernels import as_floats, compiled

# The paper's values (Figure 4): ABIG = 100 and a tolerance zone of 10 degrees.
ABIG = 100.0
TOLERANCE = float(np.radians(10.0))


@compiled
def fixed_weights(q, values):
    """Algorithm 0, no avoidance: A = I (no values), or the fixed per-joint values (Figure 3)."""
    return np.ones(len(q)) if len(values) == 0 else values.copy()


@compiled
def tolerance_weights(q, direction, lower, upper, abig, tolerance, release):
    """Algorithms 1 and 2: A_ii = ABIG while joint i is within `tolerance` of a reach limit, else 1.

    release (algorithm 2): A_ii = 1 while joint i moves away from the limit it is near.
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
def graded_weights(q, direction, lower, upper, abig):
    """Algorithm 3: A_ii graded linearly from 1 at mid-range to ABIG at either limit, and 1
    while joint i moves toward mid-range.  No tolerance zone; continuous joints stay at 1."""
    A = np.ones(len(q))
    for i in range(len(q)):
        if not (np.isfinite(lower[i]) and np.isfinite(upper[i])):
            continue
        mid, half = (lower[i] + upper[i]) / 2.0, (upper[i] - lower[i]) / 2.0
        offset = q[i] - mid
        if not direction[i] * offset < 0:
            A[i] = 1.0 + (abig - 1.0) * min(abs(offset) / half, 1.0)
    return A


# Kernel numbers of the algorithms, for the compiled goal-move loop (not TOLERANCE: that is the zone width).
FIXED_KERNEL, TOLERANCE_KERNEL, TOLERANCE_RELEASE_KERNEL, GRADED_KERNEL = range(4)


@compiled
def algorithm_weights(kernel, params, q, direction, lower, upper):
    """The diagonal of A from algorithm number `kernel` with its parameters `params`."""
    if kernel == TOLERANCE_KERNEL or kernel == TOLERANCE_RELEASE_KERNEL:
        return tolerance_weights(q, direction, lower, upper, params[0], params[1], kernel == TOLERANCE_RELEASE_KERNEL)
    if kernel == GRADED_KERNEL:
        return graded_weights(q, direction, lower, upper, params[0])
    return fixed_weights(q, params)


class _Weighting:
    """weights() for the dataclasses below, through their compiled kernel."""

    def weights(self, q, direction, lower, upper):
        """The diagonal of A (n,) for joint angles q, last motion directions, and reach limits."""
        return algorithm_weights(self.kernel, self.params, *as_floats(q, direction, lower, upper))


@dataclass(frozen=True)
class FixedWeights(_Weighting):
    """Algorithm 0, no avoidance: A = I, or fixed per-joint weights (as in Figure 3)."""

    values: tuple = None

    name = 'none'
    kernel = FIXED_KERNEL

    @cached_property
    def params(self):
        """The kernel's parameters: the fixed weights (none: empty)."""
        return np.array(self.values or (), dtype=float)


@dataclass(frozen=True)
class ToleranceWeights(_Weighting):
    """Algorithm 1: A_ii = ABIG when joint i is within `tolerance` of a reach limit, else 1."""

    abig: float = ABIG
    tolerance: float = TOLERANCE

    name = 'tolerance'
    kernel = TOLERANCE_KERNEL

    @cached_property
    def params(self):
        """The kernel's parameters: ABIG, tolerance."""
        return np.array([self.abig, self.tolerance])


@dataclass(frozen=True)
class ToleranceReleaseWeights(ToleranceWeights):
    """Algorithm 2: as algorithm 1, but A_ii = 1 while joint i moves away from the limit it is near."""

    name = 'tolerance_release'
    kernel = TOLERANCE_RELEASE_KERNEL


@dataclass(frozen=True)
class GradedWeights(_Weighting):
    """Algorithm 3: A_ii graded linearly from 1 at mid-range to ABIG at either limit,
    and 1 while joint i moves toward mid-range.  No tolerance zone."""

    abig: float = ABIG

    name = 'graded'
    kernel = GRADED_KERNEL

    @cached_property
    def params(self):
        """The kernel's parameters: ABIG."""
        return np.array([self.abig])


ALGORITHMS = {cls.name: cls for cls in (FixedWeights, ToleranceWeights, ToleranceReleaseWeights, GradedWeights)}


def make_weighting(name, abig=ABIG, tolerance=TOLERANCE, fixed_weights=None):
    """The weighting algorithm `name` with its parameters, checked.

    Raises ValueError with a message naming the bad value.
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
