"""Null-space objectives: joint motion that leaves the hand still, for what the redundancy can do besides
the task (a preferred posture, manipulability, distance from the reach limits).

Each objective is a scalar H(q) and the motion down (or up) its gradient; rrl_step adds the sum of
them, projected on the null space of J with eq. 8's weights A (krpm_ros.core.rrl's
null_space_motion_kernel), to the rates of the task, with any weighting algorithm:

    w = A^-1 J^T (J A^-1 J^T)^-1 v + (I - A^-1 J^T (J A^-1 J^T)^-1 J) A^-1 z,   z = sum_k gain_k d_k / max(1, |d_k|),

where d_k is objective k's direction.  J of the second term is 0, so the hand does what v says whatever z
is.  The projection is symmetric in eq. 7's metric A, so the objective's rate of change along A^-1 z,
d_k^T (A^-1 - A^-1 J^T (J A^-1 J^T)^-1 J A^-1) d_k, is never negative: each objective alone improves (or
holds, where the null space has no part of it) under any weights; z itself projected would not.

Each direction is bounded (|d_k| / max(1, |d_k|) <= 1): near its optimum z_k is gain_k d_k, a
proportional pull (1/s), and far from it a motion of gain_k rad/s at most, so a far posture or a
barrier's steep gradient near a limit never asks for more than the gain.  An extension of the paper,
as pink's PostureTask and ManipulabilityTask are low-priority tasks of its IK.
"""

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.kernels import LOWER, UPPER, as_floats, compiled
from krpm_ros.core.kinematics import pose_and_jacobian_kernel
from krpm_ros.core.weighting import joint_limit_gradient

# Finite-difference step of the manipulability gradient, rad: its error is of the order of the step
# times the second derivative, 1e-6 of the gradient, far below what a null-space pull needs.
MANIPULABILITY_STEP = 1e-6

(POSTURE, MANIPULABILITY, LIMIT_DISTANCE) = range(3)  # the order of NullSpaceObjectives.kernel's gains


@compiled
def posture_direction(q: np.ndarray, posture: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The descent of the posture objective, pink's PostureTask:
    H(q) = 1/2 sum_i W_i (q_i - q*_i)^2,  -dH/dq_i = W_i (q*_i - q_i).

    Args:
        q: (n,) joint angles, rad.
        posture: (n,) the preferred joint angles q*, rad.
        weights: (n,) W_i >= 0, how much each joint's posture matters.
    Returns:
        -dH/dq, (n,), rad.

    Example: joint 2 is 0.5 rad short of its preferred angle and counts twice.

    >>> posture_direction(np.zeros(3), np.array([0.0, 0.5, -0.1]), np.array([1.0, 2.0, 1.0]))
    array([ 0. ,  1. , -0.1])
    """
    return weights * (posture - q)


@compiled
def log_manipulability(J: np.ndarray) -> float:
    """ln of Yoshikawa's manipulability measure m = sqrt(det(J J^T)) (1985), by the Cholesky factor
    J J^T = L L^T: ln m = sum_i ln L_ii.  -inf where J J^T is singular (m = 0).

    T. Yoshikawa, "Manipulability of robotic mechanisms", The International Journal of Robotics Research
    4(2), 3-9, 1985.

    Args:
        J: (m, n) task Jacobian, m <= n.
    Returns:
        ln m.

    Example: a Jacobian with orthogonal rows of lengths 2 and 3 has m = 6.

    >>> float(np.exp(log_manipulability(np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 3.0]]))))
    6.0
    """
    m = J.shape[0]
    M = np.zeros((m, m))
    for r in range(m):
        for c in range(r + 1):
            for i in range(J.shape[1]):
                M[r, c] += J[r, i] * J[c, i]
    L = np.zeros((m, m))
    total = 0.0
    for j in range(m):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return -np.inf
        L[j, j] = np.sqrt(d)
        total += np.log(L[j, j])
        for i in range(j + 1, m):
            e = M[i, j]
            for k in range(j):
                e -= L[i, k] * L[j, k]
            L[i, j] = e / L[j, j]
    return total


@compiled
def manipulability_direction(arm: tuple, q: np.ndarray) -> np.ndarray:
    """The ascent of the manipulability objective, d ln m / dq (m: log_manipulability's measure of the
    task Jacobian), by forward differences of MANIPULABILITY_STEP; 0 where m = 0.

    The logarithm's gradient, d m/dq / m, does not depend on the units of the task (a scale of a row
    of J multiplies m, not its logarithm's gradient), and it grows without bound toward a singular
    configuration, which the bound of z caps.

    Args:
        arm: the arm's layout (Arm.layout).
        q: (n,) joint angles, rad.
    Returns:
        d ln m / dq, (n,), 1/rad.
    """
    here = log_manipulability(pose_and_jacobian_kernel(arm, q)[2])
    gradient = np.zeros(q.shape[0])
    if not np.isfinite(here):
        return gradient
    moved = q.copy()
    for i in range(q.shape[0]):
        moved[i] = q[i] + MANIPULABILITY_STEP
        there = log_manipulability(pose_and_jacobian_kernel(arm, moved)[2])
        moved[i] = q[i]
        if np.isfinite(there):
            gradient[i] = (there - here) / MANIPULABILITY_STEP
    return gradient


@compiled
def _bounded(direction):
    """direction / max(1, |direction|): itself up to a length of 1, then of length 1."""
    length = np.sqrt(np.sum(direction * direction))
    return direction / length if length > 1.0 else direction


@compiled
def objective_motion(arm: tuple, q: np.ndarray, gains: np.ndarray, posture: np.ndarray,
                     posture_weights: np.ndarray) -> np.ndarray:
    """z = sum_k gain_k d_k / max(1, |d_k|), the joint motion the objectives want (before the projection on
    the null space of J): the posture's descent, the manipulability's ascent, and the descent of the
    joint-limit criterion of Chan & Dubey (krpm_ros.core.weighting.joint_limit_gradient), which
    grows without bound toward a limit.  An objective of gain 0 costs nothing.

    Args:
        arm: the arm's layout (Arm.layout).
        q: (n,) joint angles, rad.
        gains: (3,) the gains of POSTURE, MANIPULABILITY, LIMIT_DISTANCE, rad/s (>= 0).
        posture, posture_weights: (n,) the preferred joint angles and their weights.
    Returns:
        z, (n,), rad/s.
    """
    z = np.zeros(q.shape[0])
    if gains[POSTURE] > 0.0:
        z += gains[POSTURE] * _bounded(posture_direction(q, posture, posture_weights))
    if gains[MANIPULABILITY] > 0.0:
        z += gains[MANIPULABILITY] * _bounded(manipulability_direction(arm, q))
    if gains[LIMIT_DISTANCE] > 0.0:
        z -= gains[LIMIT_DISTANCE] * _bounded(joint_limit_gradient(q, arm[LOWER], arm[UPPER]))
    return z


@dataclass(frozen=True)
class NullSpaceObjectives:
    """The objectives rrl_step pursues in the null space of J, and their gains (rrl_node's posture_gain,
    posture, posture_weights, manipulability_gain, limit_distance_gain); every gain 0 (the default): none.

    posture_gain: rad/s (1/s near the posture), the pull toward `posture`.
    posture: (n,) preferred joint angles, rad; empty: none (posture_gain must then be 0).
    posture_weights: (n,) how much each joint's posture matters (> 0); empty: 1 each.
    manipulability_gain: rad/s, the push up the gradient of ln(Yoshikawa's measure).
    limit_distance_gain: rad/s, the push away from the reach limits (Chan & Dubey's criterion).

    Example: the paper's arm stretched out along its links' 30 deg bends, pulled toward a bent posture; the
    projection leaves the hand still (J z_null = 0) and moves toward the posture (z . (q* - q) > 0).

    >>> from krpm_ros.core.arm_file import load_arm, find_arm_file
    >>> from krpm_ros.core.kinematics import jacobian
    >>> from krpm_ros.core.rrl import null_space_motion_kernel
    >>> arm = load_arm(find_arm_file('krpm4.yaml'))
    >>> q, posture = np.radians([30.0, -30.0, 30.0, -30.0]), np.radians([60.0, -60.0, 60.0, -60.0])
    >>> z = NullSpaceObjectives(posture_gain=1.0, posture=tuple(posture)).motion(arm, q)
    >>> J = jacobian(arm, q)
    >>> z_null = null_space_motion_kernel(J, np.ones(4), z)
    >>> print(np.abs(J @ z_null).max() < 1e-12, float(z_null @ (posture - q)) > 0)
    True True
    """

    posture_gain: float = 0.0
    posture: tuple = ()
    posture_weights: tuple = ()
    manipulability_gain: float = 0.0
    limit_distance_gain: float = 0.0
    gains: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        gains = (self.posture_gain, self.manipulability_gain, self.limit_distance_gain)
        if not all(np.isfinite(g) and g >= 0.0 for g in gains):
            raise ValueError(f'null-space objective gains must be finite and >= 0 (got {gains})')
        if self.posture_gain > 0.0 and not self.posture:
            raise ValueError('posture_gain > 0 needs a posture (joint angles)')
        if self.posture_weights and len(self.posture_weights) != len(self.posture):
            raise ValueError(f'{len(self.posture_weights)} posture_weights for a posture of {len(self.posture)} '
                             'joints')
        object.__setattr__(self, 'gains', np.array(gains, dtype=float))

    @property
    def active(self) -> bool:
        """True when some objective has a gain above 0."""
        return bool(self.gains.max() > 0.0)

    @cached_property
    def kernel(self) -> tuple:
        """(gains (3,), posture (n,), posture_weights (n,)) for objective_motion, contiguous float arrays
        (a posture of no joints: empty)."""
        posture = np.array(self.posture, dtype=float)
        weights = np.array(self.posture_weights, dtype=float) if self.posture_weights else np.ones(len(posture))
        return self.gains, posture, weights

    def motion(self, arm: Arm, q: np.ndarray) -> np.ndarray:
        """z, the joint motion the objectives want at q (objective_motion), rad/s.

        Args:
            arm: the arm.
            q: (n,) joint angles, rad.
        Returns:
            z, (n,).
        """
        return objective_motion(arm.layout, *as_floats(q), *self.kernel)

