"""The compiled core: numba settings and the array layout its functions take.

The per-step kernels (kinematics, RRL, weights, the goal-move loop) are
compiled by numba to machine code at first use and cached next to the
sources (__pycache__; NUMBA_CACHE_DIR moves it), so a step costs
microseconds instead of the tens of microseconds of separate numpy calls
on 3x3..6x7 arrays.  scripts/setup.sh compiles them once (krpm_ros.compiled
run as a script); rrl_node runs `warm_up` before its loop starts.
"""

import numpy as np
from numba import njit

# error_model='numpy': a division by zero gives inf or nan (caught by the callers' checks) as in
# numpy, never an exception from inside a control step.
compiled = njit(cache=True, error_model='numpy')


def as_floats(*arrays):
    """Contiguous float64 arrays, the one layout the compiled functions are built for."""
    return [np.ascontiguousarray(a, dtype=float) for a in arrays]


def warm_up(arm):
    """Run every kernel once with `arm` (compiling them, or loading them from the cache).

    A node calls it before its control loop starts, so that no control period waits for the
    compiler: after an install or an edit of the core the first run compiles for ~10 s.
    Returns the seconds it took.
    """
    import time

    from krpm_ros.goal_move import goal_move
    from krpm_ros.ik import limited_ik
    from krpm_ros.kinematics import forward_kinematics
    from krpm_ros.servo import Servo, ServoSettings
    from krpm_ros.weighting import make_weighting

    start = time.perf_counter()
    finite = np.isfinite(arm.lower) & np.isfinite(arm.upper)
    target = forward_kinematics(arm, np.where(finite, (arm.lower + arm.upper) / 2.0, 0.0) + 0.1)
    graded = make_weighting('graded')  # every algorithm runs through the same compiled dispatch
    goal_move(arm, arm.default_positions, target, 5, graded)
    limited_ik(arm, target, [arm.default_positions], graded, restarts=0)
    servo = Servo(arm, ServoSettings(arm.velocity_limits, graded))
    servo.twist(arm.default_positions, np.full(arm.m, 0.01))
    servo.pose(arm.default_positions, target)
    return time.perf_counter() - start


def main():
    """Compile (or load from the cache) every kernel: scripts/setup.sh runs this once."""
    from pathlib import Path

    from krpm_ros.arm_file import load_arm

    seconds = warm_up(load_arm(Path(__file__).resolve().parent.parent / 'config' / 'krpm4.yaml'))
    print(f'[krpm_ros] compiled core ready in {seconds:.1f} s')


if __name__ == '__main__':
    main()
