"""The paper's figures by the core alone (no ROS): the numbers to hold next to the paper.

    python bench/paper_numbers.py

Prints, for each maneuver of krpm_ros.demo.maneuvers: the joint extremes the paper
talks about, the final hand error, NR iterations and the path deviation; then
the step-size study and the 7-joint Panda over 200 random reachable targets.
"""

import time
from pathlib import Path

import numpy as np

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.kinematics import forward_kinematics, planar_pose
from krpm_ros.demo.maneuvers import MANEUVERS
from krpm_ros.core.weighting import make_weighting

CONFIG = Path(__file__).resolve().parents[1] / 'config'


def main():
    arms = {}
    print(f"{'maneuver':24} {'code':14} {'j2 moved':>8} {'j3 min':>7} {'j3 end':>7} {'j4 max':>7} "
          f"{'pos err':>9} {'NR':>3} {'deviation':>9}")
    for m in MANEUVERS:
        arm = arms.setdefault(m.arm_file, load_arm(CONFIG / m.arm_file))
        weighting = make_weighting(m.algorithm, m.abig, np.radians(m.tolerance), list(m.fixed_weights) or None)
        r = goal_move(arm, np.radians(m.start), planar_pose(m.target[0], m.target[1], np.radians(m.target[2])),
                      m.steps, weighting)
        q = np.degrees(r.positions)
        print(f'{m.name:24} {r.code.name:14} {abs(q[-1, 1] - q[0, 1]):8.2f} {q[:, 2].min():7.2f} {q[-1, 2]:7.2f} '
              f'{q[:, 3].max():7.2f} {r.position_error:9.1e} {r.nr_iterations:3d} {r.max_path_deviation:9.5f}')
    panda = load_arm(CONFIG / 'panda.yaml')
    rng = np.random.default_rng(2026)
    codes, inside, times = {}, 0, []
    for _ in range(200):
        target = forward_kinematics(panda, rng.uniform(panda.lower, panda.upper))
        t = time.perf_counter()
        r = goal_move(panda, panda.default_positions, target, 80, make_weighting('graded'), hard_limits=True)
        times.append(time.perf_counter() - t)
        codes[r.code.name] = codes.get(r.code.name, 0) + 1
        inside += bool(np.all(r.limit_margins >= 0))
    print(f'panda, 200 random targets (seed 2026), graded, hard limits: {codes}; inside the limits '
          f'throughout: {inside}; median goal move {np.median(times) * 1e3:.1f} ms')


if __name__ == '__main__':
    main()
