"""Reach-avoidance weighting: the diagonal of A in eq. 8, recomputed every step.

Each algorithm is a small object with `weights(q, direction, lower, upper)`:
q the joint angles, direction the sign of each joint's last motion (0 when
unknown), lower/upper the reach limits.  A large A_ii makes joint i move less
(eq. 7 penalises a_ii w_i^2), so the other joints make up the hand motion.
A new algorithm is a new class registered in ALGORITHMS.
"""

from dataclasses import dataclass

import numpy as np


def _margins(q, lower, upper):
    """Distance to the lower and to the upper limit of each joint."""
    return q - lower, upper - q


@dataclass(frozen=True)
class FixedWeights:
    """Algorithm 0, no avoidance: A = I, or fixed per-joint weights (as in Figure 3)."""

    values: tuple = None

    name = 'none'

    def weights(self, q, direction, lower, upper):
        """A_ii = the fixed values (1 when none are given)."""
        return np.ones(len(q)) if self.values is None else np.array(self.values, dtype=float)


@dataclass(frozen=True)
class ToleranceWeights:
    """Algorithm 1: A_ii = ABIG when joint i is within `tolerance` of a reach limit, else 1."""

    abig: float = 100.0
    tolerance: float = np.radians(10.0)

    name = 'tolerance'

    def _near(self, q, lower, upper):
        to_lower, to_upper = _margins(q, lower, upper)
        return to_lower < self.tolerance, to_upper < self.tolerance

    def weights(self, q, direction, lower, upper):
        """The paper's first reach-avoidance algorithm."""
        near_lower, near_upper = self._near(q, lower, upper)
        return np.where(near_lower | near_upper, self.abig, 1.0)


@dataclass(frozen=True)
class ToleranceReleaseWeights(ToleranceWeights):
    """Algorithm 2: as algorithm 1, but A_ii = 1 while joint i moves away from the limit it is near."""

    name = 'tolerance_release'

    def weights(self, q, direction, lower, upper):
        """The paper's second reach-avoidance algorithm."""
        near_lower, near_upper = self._near(q, lower, upper)
        held = (near_lower & ~(direction > 0)) | (near_upper & ~(direction < 0))
        return np.where(held, self.abig, 1.0)


@dataclass(frozen=True)
class GradedWeights:
    """Algorithm 3: A_ii graded linearly from 1 at mid-range to ABIG at either limit,
    and 1 while joint i moves toward mid-range.  No tolerance zone."""

    abig: float = 100.0

    name = 'graded'

    def weights(self, q, direction, lower, upper):
        """The paper's third reach-avoidance algorithm."""
        finite = np.isfinite(lower) & np.isfinite(upper)  # continuous joints have no limit to avoid
        lower, upper = np.where(finite, lower, -1.0), np.where(finite, upper, 1.0)
        mid, half = (lower + upper) / 2.0, (upper - lower) / 2.0
        offset = q - mid
        ratio = np.where(finite, np.minimum(np.abs(offset) / half, 1.0), 0.0)
        toward_mid = direction * offset < 0
        return np.where(toward_mid, 1.0, 1.0 + (self.abig - 1.0) * ratio)


ALGORITHMS = {cls.name: cls for cls in (FixedWeights, ToleranceWeights, ToleranceReleaseWeights, GradedWeights)}


def make_weighting(name, abig=100.0, tolerance=np.radians(10.0), fixed_weights=None):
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
