"""The compiled core: numba settings and the array layout its functions take.

The per-step kernels (kinematics, RRL, weights, the goal-move loop) are
compiled by numba to machine code at first use and cached next to the
sources (__pycache__; NUMBA_CACHE_DIR moves it), so a step costs
microseconds instead of the tens of microseconds of separate numpy calls
on 3x3..6x7 arrays.  scripts/setup.sh compiles them once (krpm_ros.compiled
run as a script).
"""

import numpy as np
from numba import njit

# error_model='numpy': a division by zero gives inf or nan (caught by the callers' checks) as in
# numpy, never an exception from inside a control step.
compiled = njit(cache=True, error_model='numpy')


def as_floats(*arrays):
    """Contiguous float64 arrays, the one layout the compiled functions are built for."""
    return [np.ascontiguousarray(a, dtype=float) for a in arrays]


def main():
    """Compile (or load from the cache) every kernel, for a planar and a spatial arm."""
    import time
    from pathlib import Path

    from krpm_ros.arm_file import load_arm
    from krpm_ros.goal_move import goal_move
    from krpm_ros.kinematics import forward_kinematics
    from krpm_ros.servo import Servo, ServoSettings
    from krpm_ros.weighting import ALGORITHMS, make_weighting

    start = time.perf_counter()
    config = Path(__file__).resolve().parents[1] / 'config'
    if not config.is_dir():  # an installed package: share/krpm_ros/config
        from ament_index_python.packages import get_package_share_directory
        config = Path(get_package_share_directory('krpm_ros')) / 'config'
    for name in ('krpm4.yaml', 'panda.yaml'):
        arm = load_arm(config / name)
        target = forward_kinematics(arm, (arm.lower + arm.upper) / 2.0 + 0.1)
        for algorithm in ALGORITHMS:
            goal_move(arm, arm.default_positions, target, 5, make_weighting(algorithm))
        servo = Servo(arm, ServoSettings(arm.velocity_limits, make_weighting('graded')))
        servo.twist(arm.default_positions, np.full(arm.m, 0.01))
        servo.pose(arm.default_positions, target)
    print(f'[krpm_ros] compiled core ready in {time.perf_counter() - start:.1f} s')


if __name__ == '__main__':
    main()
