"""The study (krpm_ros.demo.study): it runs on every arm x weighting, writes its table and plot, and
measures the paper's Figure 4 finding the way the paper's own maneuver shows it."""

import re
from pathlib import Path

import numpy as np

from conftest import CONFIG, deg
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.kinematics import jacobian
from krpm_ros.core.weighting import make_weighting
from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import planar_pose
from krpm_ros.core.weighting import ALGORITHMS
from krpm_ros.demo.study import (PAPER_ALGORITHMS, ends_in_zone, figure4_findings, maneuvers, run_study, study_arms,
                                 write_study)


def test_the_study_covers_every_arm_and_weighting(tmp_path):
    lines = []
    rows = run_study(CONFIG, count=2, seed=7, progress=lines.append)
    arms = ('krpm4', 'krpm7', 'panda', 'panda position', 'ur5', 'ur5 position', 'xarm7', 'xarm7 position')
    assert [(r.arm, r.algorithm) for r in rows] == [(a, w) for a in arms for w in ALGORITHMS]
    assert len(lines) == len(rows) and 'reached inside the limits' in lines[0]
    for r in rows:
        assert r.moves == (8 if r.arm == 'krpm4' else 6)  # 2 uniform, near a limit, near a singular (+ Figs 5, 6)
        assert 0.0 <= r.reached_inside <= 1.0 and r.violations + r.stopped <= r.moves and r.time_ms > 0.0
    found = figure4_findings({'krpm4': study_arms(CONFIG)['krpm4']}, range(1))
    table = write_study(rows, tmp_path, found, 'study --targets 2 --seed 7').read_text()
    assert table.count('\n| ') >= len(rows) + 2 and 'What the numbers say' in table
    assert '`study --targets 2 --seed 7`' in table  # how it was made
    # the README's columns: share reached inside the limits, moves past a limit, stopped, smallest margin, path
    # deviation, largest joint step, redundancy left, time per move
    assert ('| arm | algorithm | moves | reached inside limits % | passed a limit | stopped | smallest margin deg | '
            'path deviation mm (median) | peak joint step deg | redundancy left (median) | time ms (median) |') in table
    assert (tmp_path / 'reached.png').stat().st_size > 10_000


def test_the_figure4_measure_gives_the_papers_finding_on_figure4():
    """The paper (Figure 4): algorithm 1 ends with joint 3 inside its 10 deg zone, 2 and 3 leave it."""
    arm = load_arm(CONFIG / 'krpm4_fig4.yaml')
    figure4 = (2, deg(90, 0, -90, 0), planar_pose(3, 0, 0))
    assert {a: ends_in_zone(arm, figure4, a) for a in PAPER_ALGORITHMS} == {
        'tolerance': True, 'tolerance_release': False, 'graded': False}


def test_every_arm_has_figure4_like_maneuvers():
    found = figure4_findings(study_arms(CONFIG), range(1))
    assert {name: count for name, (count, _) in found.items()} == dict.fromkeys(found, 1)
    assert all(set(inside) == set(PAPER_ALGORITHMS) for _, inside in found.values())


def test_the_near_singular_targets_are_near_singular_configurations():
    for name, arm in study_arms(CONFIG).items():
        moves = maneuvers(arm, 5, 2026)
        def condition(label):
            # the targets' joint angles are not kept: their hand poses are reached from the start, so
            # judge by the trim's end (the straight line reaches them, or stops SINGULAR near them)
            results = [goal_move(arm, start, target, 80, make_weighting('none')) for l, start, target in moves
                       if l == label]
            return np.median([np.linalg.cond(jacobian(arm, r.final_positions) @ jacobian(arm, r.final_positions).T)
                              for r in results])
        assert condition('near_singular') > 10 * condition('uniform'), name


def test_the_readmes_findings_hold_for_seed_2026(tmp_path):
    # README (Task axes, The study), for the README's seed and counts: controlling the position alone reaches
    # more targets inside the limits than the full pose on every spatial arm under every weighting; no
    # weighting keeps every full-pose line inside them; the UR5 gains little from any; and the paper's
    # Figure 4 finding is not general: on some arm algorithm 2 or 3 also ends in the zone, or 1 does not
    rows = run_study(CONFIG, count=50, seed=2026)
    reached = {(r.arm, r.algorithm): r.reached_inside for r in rows}
    for arm in ('panda', 'ur5', 'xarm7'):
        gains = {a: reached[f'{arm} position', a] - reached[arm, a] for a in ALGORITHMS}
        print(f'{arm}: position only reaches {min(gains.values()):.0%} to {max(gains.values()):.0%} more')
        assert min(gains.values()) > 0.0, gains
    assert max(share for (arm, _), share in reached.items() if 'position' not in arm) < 1.0
    assert max(reached['ur5', a] for a in ALGORITHMS) - reached['ur5', 'none'] <= 0.02
    found = figure4_findings(study_arms(CONFIG), range(2026, 2036))
    assert any(inside['tolerance_release'] or inside['graded'] or inside['tolerance'] < count
               for count, inside in found.values()), found
    # The README links docs/study/table.md (bench.sh writes it): it is what the study gives today, but for the
    # date it was made and its timings (the last column)
    made = write_study(rows, tmp_path, found, 'study --targets 50 --seed 2026').read_text()
    committed = (Path(__file__).resolve().parents[2] / 'docs' / 'study' / 'table.md').read_text()

    def steady(text):
        return [re.sub(r'\| [0-9.]+ \|$', '| |', re.sub(r', \d{4}-\d\d-\d\d\.$', '.', line))
                for line in text.splitlines()]

    assert steady(made) == steady(committed), \
        'docs/study/table.md is stale: python -m krpm_ros.tools.study -o docs/study (a line of scripts/bench.sh)'


def test_the_study_commands_defaults_and_each_move_are_the_readmes(monkeypatch):
    # README: `study [--targets 50] [--seed 2026] [-o out/study-DATE-TIME]`; each move the paper's straight line
    # (s = 80, no fallback)
    import inspect
    import krpm_ros.demo.study as study
    from krpm_ros.tools import study as tool
    seen = {}
    monkeypatch.setattr(tool, 'run_study', lambda config, count, seed, progress: seen.update(count=count, seed=seed)
                        or [])
    monkeypatch.setattr(tool, 'figure4_findings', lambda arms, seeds: seen.update(seeds=list(seeds)) or {})
    monkeypatch.setattr(tool, 'write_study', lambda rows, out, found, command: seen.update(out=out) or out)
    assert tool.main([]) == 0
    assert (seen['count'], seen['seed'], seen['seeds']) == (50, 2026, list(range(2026, 2036)))
    assert re.fullmatch(r'out/study-\d{8}-\d{6}', str(seen['out'])), seen['out']
    moves, plain = [], study.goal_move

    def recorded(*args, **kwargs):
        call = inspect.signature(plain).bind(*args, **kwargs)
        call.apply_defaults()
        moves.append((call.arguments['steps'], call.arguments['fallback'], call.arguments['hard_limits']))
        return plain(*args, **kwargs)
    monkeypatch.setattr(study, 'goal_move', recorded)
    run_study(CONFIG, count=1, seed=7)
    assert len(moves) > 50 and set(moves) == {(80, 'none', False)}
