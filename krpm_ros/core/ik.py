"""Inverse kinematics inside the reach limits: the goal move's joint-space fallback.

The paper's straight line fails where the line itself forces a joint past a
reach limit or through a singularity, whatever the weighting (about 40% of
random reachable targets on the Panda and on the 4-joint arm).  The hand can
still get there: find joint angles inside the limits that put the hand on
the target, then move the joints along a straight line, which stays inside
the limits because the box lower <= q <= upper is convex.

The search is Newton-Raphson with the weighted RRL (the trim of eq. 13),
each iterate projected back into the limits, from a few seeds: the straight
line's last joint angles, the start, then seeded random joint vectors.
"""

from typing import Sequence

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.kernels import LOWER, ROWS, TRANSLATION_DIM, UPPER, as_floats, compiled
from krpm_ros.core.kinematics import Pose, clamp_parts_kernel, part_norms_kernel, pose_and_jacobian_kernel, task_error_kernel
from krpm_ros.core.rrl import SINGULAR_CONDITION, optimal_rrl_kernel
from krpm_ros.core.weighting import Weighting, algorithm_weights

# Damping of the search: bounded steps through the singular configurations a
# random seed may start near; at the solution the damped step is still zero,
# so the search converges to the exact target (linearly instead of quadratically).
SEARCH_DAMPING = 1e-3


@compiled
def _projected_newton(arm, weighting, q_seed, target_position, target_rotation, max_step, tolerance,
                      max_iterations):
    """Newton-Raphson from q_seed with every iterate clipped into the limits.
    Returns the joint angles, whether they reach the target, and the iterations."""
    lower, upper = arm[LOWER], arm[UPPER]
    q, direction = np.minimum(np.maximum(q_seed, lower), upper), np.zeros(len(q_seed))
    for iteration in range(max_iterations + 1):
        position, rotation, J = pose_and_jacobian_kernel(arm, q)
        dx = task_error_kernel(position, rotation, target_position, target_rotation, arm[ROWS])
        errors = part_norms_kernel(dx, arm[TRANSLATION_DIM])
        if max(errors) <= tolerance:
            return q, True, iteration
        if iteration == max_iterations:
            break
        # far from the target the linearisation is poor
        dx = clamp_parts_kernel(dx, arm[TRANSLATION_DIM], max_step[0], max_step[1])
        A = algorithm_weights(weighting, q, direction, lower, upper)
        rates, _, _ = optimal_rrl_kernel(J, dx, A, SEARCH_DAMPING, SINGULAR_CONDITION)  # damped: never zeroed
        moved = np.minimum(np.maximum(q + rates, lower), upper)
        direction = np.sign(moved - q)
        q = moved
    return q, False, max_iterations


def limited_ik(arm: Arm, target: Pose, seeds: Sequence[np.ndarray], weighting: Weighting, tolerance: float = 1e-9,
               restarts: int = 40, max_iterations: int = 60, seed: int = 0) -> tuple:
    """Joint angles inside the reach limits that put the hand at `target` within `tolerance`.

    From each seed, projected Newton-Raphson with the weighted RRL (eq. 13 with the whole error):
    q <- clip(q + [RRL] clamp(Delta x), lower, upper), Delta x = task_error(f(q), target) with each
    part cut to a quarter of the arm's reach and 0.5 rad, and damping SEARCH_DAMPING.

    Args:
        arm: the arm.
        target: the hand pose to reach.
        seeds: joint vectors (n,) to start from, in order; then `restarts` random ones
            (uniform in the limits, from numpy's generator seeded with `seed`, so
            a plan is reproducible).
        weighting: the algorithm of A in the search.
        tolerance: m and rad, as goal_move's.
        restarts: the random seeds after `seeds`.
        max_iterations: Newton-Raphson iterations per seed.
        seed: of the random seeds.

    Returns:
        (q, attempts, iterations): q (n,) or None when no seed converged, the seeds tried,
        the iterations of all of them.
    """
    finite = np.isfinite(arm.lower) & np.isfinite(arm.upper)
    low, high = np.where(finite, arm.lower, -np.pi), np.where(finite, arm.upper, np.pi)
    rng = np.random.default_rng(seed)
    candidates = list(seeds) + [rng.uniform(low, high) for _ in range(restarts)]
    max_step = np.array([0.25 * arm.reach(), 0.5])  # m, rad per iteration
    total = 0
    for attempt, q_seed in enumerate(candidates, start=1):
        q, reached, iterations = _projected_newton(
            arm.layout, weighting.kernel, *as_floats(q_seed, *target), max_step, float(tolerance),
            int(max_iterations))
        total += iterations
        if reached:
            return q, attempt, total
    return None, len(candidates), total
