"""The reach-avoidance study: every weighting on several arms over one fixed, seeded maneuver set.

Arms: the paper's planar arm with 4 joints and with 7 (links of 4/7 m, the same reach; +-160 deg), the
Panda, the UR5 and the xArm7 (config/README.md says where their files come from).  Maneuvers,
from each arm's default pose: the paper's Figures 5 and 6 on the 4-joint arm, then targets = the
hand poses of joint vectors drawn from numpy's default_rng(seed): uniform inside the limits, near a
limit (one joint within 5% of its range of it), and near a singular configuration (the worst-conditioned
J J^T of 20 candidates each).  Each goal move is the paper's straight line
(s = 80 and the trim, no hard limits, no fallback), so what a weighting does is what is measured.
The spatial arms run the same targets a second time with their position alone controlled (task_axes
position: rows "<arm> position"), the orientation left free for the weights to use.
"""

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from krpm_ros.core.arm import SPATIAL, Arm, planar_arm
from krpm_ros.core.arm_file import arm_from_urdf, find_arm_file, load_arm
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.kinematics import forward_kinematics, jacobian, planar_pose
from krpm_ros.core.weighting import ALGORITHMS, TOLERANCE, make_weighting

STEPS = 80
PAPER_ALGORITHMS = ('tolerance', 'tolerance_release', 'graded')  # the paper's 1, 2, 3


def study_arms(config: Path) -> dict:
    """The study's arms by name.

    Args:
        config: the package's config directory (arm files and URDFs).

    Returns:
        {name: Arm}.
    """
    limit = np.radians(160.0)
    arms = {'krpm4': load_arm(config / 'krpm4.yaml'),
            'krpm7': planar_arm([4.0 / 7.0] * 7, [-limit] * 7, [limit] * 7, [np.pi / 2] * 7,
                                np.radians([90.0, -30.0, -30.0, -30.0, -30.0, -30.0, 0.0]), name='krpm7'),
            'panda': load_arm(config / 'panda.yaml')}
    for name, base, tip in (('ur5', 'base_link', 'tool0'), ('xarm7', 'link_base', 'link7')):
        path = config / f'{name}.urdf'
        arms[name] = arm_from_urdf(path.read_text(), base, tip, str(path))
    return arms


def maneuvers(arm: Arm, count: int, seed: int) -> list:
    """The study's maneuvers on `arm`: (label, start, target) triples, the same for every weighting.

    Args:
        arm: the arm.
        count: random targets of each kind (uniform, near a limit, near a singular configuration).
        seed: of numpy's default_rng.

    Returns:
        [(label, start (n,), target Pose)].
    """
    rng = np.random.default_rng(seed)
    start = arm.default_positions
    found = []
    if arm.name == 'krpm4':  # the paper's Figures 5 and 6 (Figure 4 needs its own limit of joint 3)
        found += [('figure5', np.radians([90.0, 0.0, -135.0, 90.0]), planar_pose(-0.1, -2.0, np.radians(90))),
                  ('figure6', np.radians([30.0, 90.0, -150.0, -60.0]), planar_pose(0.0, -0.2, np.radians(115)))]
    low, high = np.maximum(arm.lower, -2 * np.pi), np.minimum(arm.upper, 2 * np.pi)
    for _ in range(count):
        found.append(('uniform', start, forward_kinematics(arm, rng.uniform(low, high))))
    for _ in range(count):
        q = rng.uniform(low, high)
        joint, span = rng.integers(arm.n), high - low
        q[joint] = low[joint] + 0.05 * span[joint] * rng.uniform() if rng.uniform() < 0.5 else \
            high[joint] - 0.05 * span[joint] * rng.uniform()
        found.append(('near_limit', start, forward_kinematics(arm, q)))
    # Near a singular configuration: the worst-conditioned of 20 candidates per target, drawn uniformly
    # and near q = 0 (a stretched arm, singular for the planar arm and the UR5).
    candidates = [rng.uniform(low, high) for _ in range(10 * count)]
    candidates += [np.clip(np.clip(0.0, low, high) + rng.normal(0.0, 0.05, arm.n), low, high)
                   for _ in range(10 * count)]
    conditions = [np.linalg.cond(J @ J.T) for J in (jacobian(arm, q) for q in candidates)]
    for k in np.argsort(conditions)[::-1][:count]:
        found.append(('near_singular', start, forward_kinematics(arm, candidates[k])))
    return found


@dataclass
class Row:
    """One arm x weighting of the study: what its moves did."""

    arm: str
    algorithm: str
    moves: int
    reached_inside: float  # share of moves that reached the target with every row inside the limits
    violations: int  # moves that reached the target on a path past a limit
    stopped: int  # moves that ended SINGULAR or NOT_CONVERGED (not in the columns below)
    smallest_margin_deg: float  # over every row of every move that reached the target
    path_deviation_mm: float  # median of each move's largest distance from the straight line
    peak_joint_step_deg: float  # largest joint change of one straight-line step, over the moves
    redundancy_left: float  # median over moves of min_i (distance of joint i from its nearer limit / half range)
    time_ms: float  # median time of one goal move


def study_row(name: str, arm: Arm, algorithm: str, moves: list) -> Row:
    """Every move of `moves` with the weighting `algorithm`, summed up.

    Args:
        name: the arm's name in the study.
        arm: the arm.
        algorithm: a key of ALGORITHMS.
        moves: from maneuvers().

    Returns:
        The Row.
    """
    weighting = make_weighting(algorithm)
    half = np.minimum((arm.upper - arm.lower) / 2.0, 2 * np.pi)
    reached = violations = 0
    margins, deviations, steps, left, times = [], [], [], [], []
    for _, start, target in moves:
        began = time.perf_counter()
        result = goal_move(arm, start, target, STEPS, weighting)
        times.append(time.perf_counter() - began)
        if not result.reached:  # SINGULAR or NOT_CONVERGED: its path says nothing of the weighting
            continue
        inside = bool(np.all(result.limit_margins >= 0.0))
        reached += inside
        violations += not inside
        margins.append(result.limit_margins.min())
        deviations.append(result.max_path_deviation)
        steps.append(np.abs(np.diff(result.positions[:STEPS + 1], axis=0)).max(initial=0.0))
        end = result.final_positions
        left.append(float(np.min(np.minimum(end - arm.lower, arm.upper - end) / half)))
    stopped = len(moves) - len(margins)
    if not margins:
        margins = deviations = steps = left = [np.nan]
    return Row(name, algorithm, len(moves), reached / len(moves), violations, stopped,
               float(np.degrees(min(margins))), float(np.median(deviations) * 1e3),
               float(np.degrees(max(steps))), float(np.median(left)), float(np.median(times) * 1e3))


def run_study(config: Path, count: int = 50, seed: int = 2026,
              progress: Callable[[str], None] = print) -> list:
    """The whole study: every arm x every weighting.

    Args:
        config: the config directory.
        count: random targets of each kind per arm.
        seed: of the maneuvers.
        progress: called with a line after each arm x weighting.

    Returns:
        [Row].
    """
    rows = []
    for name, arm in study_arms(config).items():
        moves = maneuvers(arm, count, seed)
        variants = [(name, arm)] + ([(f'{name} position', arm.controlling('position'))] if arm.kind == SPATIAL else [])
        for label, controlled in variants:
            for algorithm in ALGORITHMS:
                rows.append(study_row(label, controlled, algorithm, moves))
                r = rows[-1]
                progress(f'{label:15} {algorithm:20} {100 * r.reached_inside:5.1f}% reached inside the limits, '
                         f'{r.violations} passed a limit, {r.stopped} stopped, {r.time_ms:.2f} ms per move')
    return rows


COLUMNS = ('arm', 'algorithm', 'moves', 'reached inside limits %', 'passed a limit', 'stopped', 'smallest margin deg',
           'path deviation mm (median)', 'peak joint step deg', 'redundancy left (median)', 'time ms (median)')


def markdown_table(rows: list) -> str:
    """The rows as a markdown table.

    Args:
        rows: [Row].

    Returns:
        The table, one line per row.
    """
    lines = ['| ' + ' | '.join(COLUMNS) + ' |', '|' + ' --- |' * len(COLUMNS)]
    for r in rows:
        lines.append(f'| {r.arm} | {r.algorithm} | {r.moves} | {100 * r.reached_inside:.1f} | {r.violations} | {r.stopped} | '
                     f'{r.smallest_margin_deg:.1f} | {r.path_deviation_mm:.2f} | {r.peak_joint_step_deg:.1f} | '
                     f'{r.redundancy_left:.2f} | {r.time_ms:.2f} |')
    return '\n'.join(lines)


def findings(rows: list) -> str:
    """A few sentences of what the numbers say, from the numbers.

    Args:
        rows: [Row].

    Returns:
        Markdown text.
    """
    by = {(r.arm, r.algorithm): r for r in rows}
    arms = sorted({r.arm for r in rows}, key=[r.arm for r in rows].index)
    lines = []
    for arm in arms:
        best = max((by[arm, a] for a in ALGORITHMS), key=lambda r: (r.reached_inside, r.smallest_margin_deg))
        plain = by[arm, 'none']
        lines.append(f'- {arm}: without avoidance {100 * plain.reached_inside:.0f}% of the moves stay inside the '
                     f'limits; the most, {100 * best.reached_inside:.0f}%, with {best.algorithm} (smallest '
                     f'margin {best.smallest_margin_deg:.1f} deg, redundancy left {best.redundancy_left:.2f}).')
    return '\n'.join(lines)


def plot(rows: list, path: Path) -> None:
    """A bar chart of the share reached inside the limits, per arm and weighting, to `path` (png).

    Args:
        rows: [Row].
        path: the file to write.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    arms = list(dict.fromkeys(r.arm for r in rows))
    width = 0.8 / len(ALGORITHMS)
    fig, ax = plt.subplots(figsize=(12, 4))
    for k, algorithm in enumerate(ALGORITHMS):
        shares = [100 * next(r.reached_inside for r in rows if r.arm == a and r.algorithm == algorithm)
                  for a in arms]
        ax.bar(np.arange(len(arms)) + k * width, shares, width, label=algorithm)
    ax.set_xticks(np.arange(len(arms)) + 0.4 - width / 2, arms, rotation=15, fontsize=8)
    ax.set_ylabel('reached inside the limits, %')
    ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# Figure 4: joint 3 starts on the edge of the 10 deg zone (-90 of -100), dips 6 deg past the limit
# without avoidance and ends 3 deg out of the zone (-87).  Alike: a dip of more than 3 deg into the
# zone, an end 0.5 to 5 deg out of it.
FIGURE4_DIP = np.radians(3.0)
FIGURE4_END = (np.radians(0.5), np.radians(5.0))


def figure4_like(arm: Arm, seed: int = 0, tries: int = 2000) -> Optional[tuple]:
    """A maneuver like the paper's Figure 4 on `arm`: one joint starts on the edge of the tolerance
    zone of its lower limit; without avoidance the straight line takes it into the zone (FIGURE4_DIP)
    and ends just out of it (FIGURE4_END).

    Args:
        arm: the arm.
        seed: of the search (numpy's default_rng).
        tries: random start/target pairs tried.

    Returns:
        (joint, start, target), or None when none of the tries is such a maneuver.
    """
    rng = np.random.default_rng(seed)
    low, high = np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi)
    none = make_weighting('none')
    for _ in range(tries):
        joint = int(rng.integers(arm.n))
        start, goal = rng.uniform(low, high), rng.uniform(low, high)
        start[joint] = arm.lower[joint] + TOLERANCE
        goal[joint] = arm.lower[joint] + TOLERANCE + rng.uniform(*FIGURE4_END)
        plain = goal_move(arm, start, forward_kinematics(arm, goal), STEPS, none)
        path = plain.positions[:, joint] - arm.lower[joint]
        if (plain.reached and 0.0 < path.min() < TOLERANCE - FIGURE4_DIP
                and FIGURE4_END[0] < path[-1] - TOLERANCE < FIGURE4_END[1]):
            return joint, start, forward_kinematics(arm, goal)
    return None


def ends_in_zone(arm: Arm, maneuver: tuple, algorithm: str) -> Optional[bool]:
    """Whether the maneuver's joint ends inside the tolerance zone with `algorithm` (None: not reached).

    Args:
        arm: the arm.
        maneuver: from figure4_like.
        algorithm: a key of ALGORITHMS.

    Returns:
        True / False, or None when the goal move did not reach the target.
    """
    joint, start, target = maneuver
    result = goal_move(arm, start, target, STEPS, make_weighting(algorithm))
    if not result.reached:
        return None
    return bool(result.final_positions[joint] - arm.lower[joint] < TOLERANCE)


def figure4_findings(arms: dict, seeds: range) -> dict:
    """The paper's Figure 4 finding on each arm: how many Figure-4-like maneuvers end with the joint
    inside its zone, per paper algorithm (the paper: algorithm 1 does, 2 and 3 do not).

    Args:
        arms: {name: Arm}.
        seeds: of figure4_like, one maneuver each.

    Returns:
        {name: (maneuvers found, {algorithm: ended in the zone})}.
    """
    found = {}
    for name, arm in arms.items():
        maneuvers_found = [m for m in (figure4_like(arm, seed) for seed in seeds) if m is not None]
        found[name] = (len(maneuvers_found), {a: sum(bool(ends_in_zone(arm, m, a)) for m in maneuvers_found)
                                              for a in PAPER_ALGORITHMS})
    return found


def figure4_text(found: dict) -> str:
    """figure4_findings as markdown lines."""
    lines = ['| arm | Figure-4-like maneuvers | ' + ' | '.join(f'{a}: ends in the zone' for a in PAPER_ALGORITHMS)
             + ' |', '|' + ' --- |' * (2 + len(PAPER_ALGORITHMS))]
    for name, (count, inside) in found.items():
        lines.append(f'| {name} | {count} | ' + ' | '.join(str(inside[a]) for a in PAPER_ALGORITHMS) + ' |')
    return '\n'.join(lines)


def write_study(rows: list, out: Path, found: dict, command: str) -> Path:
    """table.md (the tables and the findings) and reached.png in `out`.

    Args:
        rows: [Row].
        out: the directory (created).
        found: figure4_findings.
        command: the command line that ran the study (the table says how it was made, and when).

    Returns:
        The path of table.md.
    """
    out.mkdir(parents=True, exist_ok=True)
    table = out / 'table.md'
    made = f'`{command}`, {time.strftime("%Y-%m-%d")}.\n\n'
    table.write_text('# Reach-avoidance study\n\n' + made + (__doc__ or '') + '\n' + markdown_table(rows) +
                     '\n\n## What the numbers say\n\n' + findings(rows) +
                     '\n\n## The paper\'s Figure 4 finding on each arm\n\n' + figure4_text(found) + '\n')
    plot(rows, out / 'reached.png')
    return table


def default_config() -> Path:
    """The config directory the installed package (or the source tree) ships."""
    return find_arm_file('krpm4.yaml').parent
