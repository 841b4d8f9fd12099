"""Compile (or load from the cache) every kernel of the core before a control loop needs it.

At the top of the core: it imports the modules whose kernels it runs, none of
which imports it.  rrl_node calls `warm_up` before its loop starts;
scripts/setup.sh runs this module once after an install (`python -m
krpm_ros.core.warm_up`), so the nodes load the cached kernels instead of compiling.
"""

import time

import numpy as np

from krpm_ros.core.arm import Arm
from krpm_ros.core.arm_file import find_arm_file, load_arm
from krpm_ros.core.frames import pose_to_base
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.ik import limited_ik
from krpm_ros.core.kinematics import forward_kinematics
from krpm_ros.core.rotations import matrix_quaternion, matrix_quaternions
from krpm_ros.core.servo import Servo, ServoSettings, limit_rate_change
from krpm_ros.core.weighting import make_weighting


def warm_up(arm: Arm) -> float:
    """Run every kernel once with `arm` (compiling them, or loading them from the cache).

    A node calls it before its control loop starts, so that no control period waits for the
    compiler, which after an install or an edit of the core takes far longer than a period.

    Args:
        arm: the arm the kernels will serve.

    Returns:
        The seconds it took.
    """
    start = time.perf_counter()
    finite = np.isfinite(arm.lower) & np.isfinite(arm.upper)
    target = forward_kinematics(arm, np.where(finite, (arm.lower + arm.upper) / 2.0, 0.0) + 0.1)
    graded = make_weighting('graded')  # every algorithm runs through the same compiled dispatch
    goal_move(arm, arm.default_positions, target, 5, graded)
    limited_ik(arm, target, [arm.default_positions], graded, restarts=0)
    servo = Servo(arm, ServoSettings(arm.velocity_limits, graded))
    servo.twist(arm.default_positions, np.full(arm.m, 0.01))
    servo.pose(arm.default_positions, target)
    limit_rate_change(np.zeros(arm.n), np.ones(arm.n), arm.acceleration_limits, 0.01)  # each control period
    pose_to_base(arm, arm.default_positions, len(arm.frames) - 1, target)  # the chain's frames (twist_to_base too)
    matrix_quaternion(target.rotation)  # the poses a node publishes
    matrix_quaternions(target.rotation[None])
    return time.perf_counter() - start


def main() -> None:
    """Compile (or load from the cache) every kernel: scripts/setup.sh runs this once."""
    seconds = warm_up(load_arm(find_arm_file()))
    print(f'[krpm_ros] compiled core ready in {seconds:.1f} s')


if __name__ == '__main__':
    main()
