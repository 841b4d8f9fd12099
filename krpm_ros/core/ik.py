"""Inverse kinematics inside the reach limits: the goal move's joint-space fallback and its trim's step.

The paper's straight line fails where the line itself forces a joint past a
reach limit or through a singularity, whatever the weighting (about 40% of
random reachable targets on the Panda and on the 4-joint arm).  The hand can
still get there: find joint angles inside the limits that put the hand on
the target, then move the joints along a straight line, which stays inside
the limits because the box lower <= q <= upper is convex.

The search (from the straight line's last joint angles, the start, then
seeded random joint vectors), and the goal move's trim where J A^-1 J^T is
singular or damped, take the Levenberg-Marquardt step with the adaptive
damping of Sugihara (2011): the damping is the squared error, so it vanishes
at the target and the step becomes the Newton-Raphson step of eq. 13 there
(quadratic convergence where J has full rank), while at a singular solution
(the arm at full stretch) or far from the target it stays bounded.  A fixed
damping instead stalls short of a singular solution: at distance d from it
the error is ~d^2 and its row of J ~d, so the damped step ~d^3 / damping^2
dies out before the tolerance is met.

T. Sugihara, "Solvability-unconcerned inverse kinematics by the
Levenberg-Marquardt method", IEEE Transactions on Robotics 27(5), 984-991, 2011.
"""

from typing import Sequence

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.kernels import LOWER, ROWS, TRANSLATION_DIM, UPPER, as_floats, compiled
from krpm_ros.core.kinematics import (Pose, clamp_parts_kernel, part_norms_kernel, pose_and_jacobian_kernel,
                                      task_error_kernel)
from krpm_ros.core.rrl import damped_rrl_kernel
from krpm_ros.core.weighting import Weighting, algorithm_weights

# Sugihara's bias w_N of the damping: keeps J A^-1 J^T + lambda I regular (condition <= ~1e13) at an
# exactly singular J once the error is tiny; small enough that the step stalls only ~1e-6 rad from a
# singular solution, where the error (~d^2) is ~1e-12, below any tolerance asked.
LM_BIAS = 1e-12
# A seed is given up when its error has not fallen below STALL of what it was PATIENCE iterations
# before: stuck against a limit or in a local minimum, where a fresh seed is cheaper.
PATIENCE = 10
STALL = 0.9


@compiled
def lm_step_kernel(J: np.ndarray, dx: np.ndarray, weights: np.ndarray, damping: float) -> np.ndarray:
    """The Levenberg-Marquardt step toward the task error dx with Sugihara's adaptive damping.

    Sugihara (2011): Delta theta = (J^T W_E J + W_N)^-1 J^T W_E dx with W_N = E I + w_N I and
    E = 1/2 dx^T W_E dx; here W_E = I and the damping scaled by the weights A, W_N = lambda A:
        Delta theta = (J^T J + lambda A)^-1 J^T dx = A^-1 J^T (J A^-1 J^T + lambda I)^-1 dx,
        lambda = E + LM_BIAS + damping^2,
    the second form being eq. 8 (the optimal RRL) with damping sqrt(lambda), so the weights of the
    reach-avoidance algorithm shape the step as in the paper.

    Args:
        J: (m, n) task Jacobian.
        dx: (m,) task error, m and rad.
        weights: (n,) the diagonal of A.
        damping: the user's fixed damping (goal_move's `damping`), added to lambda; 0 for none.

    Returns:
        The step Delta theta (n,).
    """
    lam = 0.5 * (dx * dx).sum() + LM_BIAS + damping * damping
    return damped_rrl_kernel(J, dx, weights, np.sqrt(lam))


@compiled
def _projected_lm(arm, weighting, q_seed, target_position, target_rotation, max_step, tolerance, max_iterations):
    """Levenberg-Marquardt from q_seed with every iterate clipped into the limits.
    Returns the joint angles, whether they reach the target, and the iterations."""
    lower, upper = arm[LOWER], arm[UPPER]
    q, direction = np.minimum(np.maximum(q_seed, lower), upper), np.zeros(len(q_seed))
    checkpoint = np.inf
    for iteration in range(max_iterations + 1):
        position, rotation, J = pose_and_jacobian_kernel(arm, q)
        dx = task_error_kernel(position, rotation, target_position, target_rotation, arm[ROWS])
        errors = part_norms_kernel(dx, arm[TRANSLATION_DIM])
        error = max(errors)
        if error <= tolerance:
            return q, True, iteration
        if iteration == max_iterations:
            break
        if iteration % PATIENCE == 0:
            if error > STALL * checkpoint:
                return q, False, iteration
            checkpoint = error
        # far from the target the linearisation is poor
        dx = clamp_parts_kernel(dx, arm[TRANSLATION_DIM], max_step[0], max_step[1])
        A = algorithm_weights(weighting, q, direction, lower, upper)
        rates = lm_step_kernel(J, dx, A, 0.0)
        moved = np.minimum(np.maximum(q + rates, lower), upper)
        direction = np.sign(moved - q)
        q = moved
    return q, False, max_iterations


@compiled
def _search(arm, weighting, seeds, target_position, target_rotation, max_step, tolerance, max_iterations):
    """_projected_lm from each row of seeds in turn until one reaches the target.
    Returns its joint angles, the seeds tried (0 when none reached) and the iterations of all."""
    total = 0
    for attempt in range(len(seeds)):
        q, reached, iterations = _projected_lm(arm, weighting, seeds[attempt], target_position, target_rotation,
                                               max_step, tolerance, max_iterations)
        total += iterations
        if reached:
            return q, attempt + 1, total
    return seeds[0], 0, total


def limited_ik(arm: Arm, target: Pose, seeds: Sequence[np.ndarray], weighting: Weighting, tolerance: float = 1e-9,
               restarts: int = 100, max_iterations: int = 100, seed: int = 0) -> tuple:
    """Joint angles inside the reach limits that put the hand at `target` within `tolerance`.

    From each seed, projected Levenberg-Marquardt (lm_step_kernel) weighted by the algorithm:
    q <- clip(q + Delta theta(clamp(Delta x)), lower, upper), Delta x = task_error(f(q), target) with
    each part cut to a quarter of the arm's reach and 0.5 rad; a seed whose error has not fallen
    below STALL of itself in PATIENCE iterations is given up for the next.

    Args:
        arm: the arm.
        target: the hand pose to reach.
        seeds: joint vectors (n,) to start from, in order; then `restarts` random ones
            (uniform in the limits, from numpy's generator seeded with `seed`, so
            a plan is reproducible).
        weighting: the algorithm of A in the search.
        tolerance: m and rad, as goal_move's.
        restarts: the random seeds after `seeds`.
        max_iterations: iterations per seed.
        seed: of the random seeds.

    Returns:
        (q, attempts, iterations): q (n,) or None when no seed converged, the seeds tried,
        the iterations of all of them.
    """
    low, high = arm.search_limits()
    candidates = np.concatenate([np.reshape(seeds, (-1, arm.n)),
                                 np.random.default_rng(seed).uniform(low, high, (restarts, arm.n))])
    max_step = np.array([0.25 * arm.reach(), 0.5])  # m, rad per iteration
    q, attempt, total = _search(arm.layout, weighting.kernel, *as_floats(candidates, *target), max_step,
                                float(tolerance), int(max_iterations))
    return (q, attempt, total) if attempt else (None, len(candidates), total)
