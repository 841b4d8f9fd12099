"""The paper's maneuvers (Figures 2 to 6 and the step-size study) and what the paper says of each.

Plain data and numpy: the demo drives the nodes through them, the plots and
the table judge the recorded data with `claim` / `holds`.  Angles in degrees,
as the paper quotes them.
"""

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Maneuver:
    """One goal move of the paper, and the paper's statement about it.

    name: unique label (also published on /krpm_demo/maneuver while it runs).
    figure: which figure it reproduces.
    arm_file: the arm file (config/) both nodes use.
    start: joint angles, deg.  target: hand state (X m, Z m, P deg).
    execute: drive the arm (false: plan only, for runs without avoidance that
        pass a limit the mock arm's hard stops would not let it pass).
    fixed_weights: diagonal of A for algorithm none (Figure 3).
    claim: the paper's statement; holds(trace, others) judges it on the data.
    """

    name: str
    figure: str
    arm_file: str
    start: tuple
    target: tuple
    algorithm: str = 'none'
    steps: int = 80
    abig: float = 100.0
    tolerance: float = 10.0
    fixed_weights: tuple = ()
    execute: bool = True
    claim: str = ''
    holds: object = field(default=None, compare=False, repr=False)


@dataclass
class Trace:
    """What a maneuver did, from the recorded data.

    joints: (k, n) joint angles, deg, start to end.
    hand: (k, 3) hand states (X, Z, P deg) along the way.
    position_error, orientation_error: final hand errors (m, rad).
    path_deviation: largest distance from the straight line, m.
    reached: the service said the target was reached.
    """

    joints: np.ndarray
    hand: np.ndarray
    position_error: float
    orientation_error: float
    path_deviation: float
    reached: bool


def _moved(trace, joint):
    return abs(trace.joints[-1, joint - 1] - trace.joints[0, joint - 1])


def _at_target(trace):
    return trace.reached and trace.position_error < 1e-6 and trace.orientation_error < 1e-6


def _in_limits(trace, limit=160.0):
    return bool(np.all(np.abs(trace.joints) <= limit + 1e-9))


FIG2_STARTS = [(90, -90, 0, 0), (90, 0, -90, 0), (45, 45, -45, -45), (-30, 60, 30, -60)]
FIG3_WEIGHTS = [1.0, 2.0, 10.0, 100.0]
FIG6_START, FIG6_TARGET = (30, 90, -150, -60), (0.0, -0.2, 115.0)  # the paper gives no numbers


def _fig2(index):
    def holds(trace, others):
        siblings = [t for name, t in others.items() if name.startswith('figure2_') and t is not trace]
        differ = all(np.abs(trace.joints[-1] - t.joints[-1]).max() > 10.0 for t in siblings)
        return _at_target(trace) and differ
    return Maneuver(f'figure2_start{index + 1}', 'Figure 2', 'krpm4.yaml', FIG2_STARTS[index], (3.0, 0.0, 0.0),
                    claim='ends at (3, 0, 0) with final joints unlike the other starts (> 10 deg)', holds=holds)


def _fig3(index):
    a22 = FIG3_WEIGHTS[index]

    def holds(trace, others):
        if index == 0:
            return _at_target(trace)
        lighter = others.get(f'figure3_a22_{FIG3_WEIGHTS[index - 1]:g}')
        less = lighter is not None and _moved(trace, 2) < _moved(lighter, 2)
        return _at_target(trace) and less and (a22 < 100 or _moved(trace, 2) < 5.0)
    claim = 'reaches (2, 0, 0), joint 2 free' if index == 0 else (
        f'joint 2 moves less than with A(2,2) = {FIG3_WEIGHTS[index - 1]:g}' + (' (< 5 deg)' if a22 == 100 else ''))
    return Maneuver(f'figure3_a22_{a22:g}', 'Figure 3', 'krpm4.yaml', (90, -90, 0, 0), (2.0, 0.0, 0.0),
                    fixed_weights=(1.0, a22, 1.0, 1.0), claim=claim, holds=holds)


def _fig4(algorithm):
    if algorithm == 'none':
        return Maneuver('figure4_none', 'Figure 4', 'krpm4_fig4.yaml', (90, 0, -90, 0), (3.0, 0.0, 0.0),
                        execute=False, claim='joint 3 starts at -90, dips below -100 (paper: -106), ends near -87',
                        holds=lambda t, o: (abs(t.joints[0, 2] + 90) < 1e-6 and t.joints[:, 2].min() < -100
                                            and abs(t.joints[-1, 2] + 87) < 1.0))
    inside = algorithm == 'tolerance'
    return Maneuver(f'figure4_{algorithm}', 'Figure 4', 'krpm4_fig4.yaml', (90, 0, -90, 0), (3.0, 0.0, 0.0),
                    algorithm=algorithm,
                    claim=f"joint 3 keeps >= -100 and ends {'inside' if inside else 'outside'} the 10 deg zone",
                    holds=lambda t, o: (_at_target(t) and t.joints[:, 2].min() >= -100.0 - 1e-6
                                        and (t.joints[-1, 2] < -90.0) == inside))


def _fig5(algorithm):
    start, target = (90, 0, -135, 90), (-0.1, -2.0, 90.0)
    if algorithm == 'none':
        return Maneuver('figure5_none', 'Figure 5', 'krpm4.yaml', start, target, execute=False,
                        claim='joint 3 passes -160 and joint 4 nears +160',
                        holds=lambda t, o: t.joints[:, 2].min() < -160 and t.joints[:, 3].max() > 150)
    return Maneuver(f'figure5_{algorithm}', 'Figure 5', 'krpm4.yaml', start, target, algorithm=algorithm,
                    claim='no joint passes +-160 and the target is reached',
                    holds=lambda t, o: _at_target(t) and _in_limits(t))


def _fig6(algorithm):
    if algorithm == 'none':
        return Maneuver('figure6_none', 'Figure 6', 'krpm4.yaml', FIG6_START, FIG6_TARGET, execute=False,
                        claim='joint 3 passes -160 and goes past -180',
                        holds=lambda t, o: t.joints[:, 2].min() < -180)

    def holds(trace, others):
        plain = others.get('figure6_none')
        swing = np.abs(trace.joints[:, 1] - trace.joints[0, 1]).max()
        plain_swing = np.inf if plain is None else np.abs(plain.joints[:, 1] - plain.joints[0, 1]).max()
        return _at_target(trace) and _in_limits(trace) and swing > 3 * plain_swing
    return Maneuver(f'figure6_{algorithm}', 'Figure 6', 'krpm4.yaml', FIG6_START, FIG6_TARGET, algorithm=algorithm,
                    claim='joint 3 keeps its limit; joint 2 swings out (3x more than without avoidance)',
                    holds=holds)


def _step_size(steps):
    def holds(trace, others):
        distance = np.hypot(*(trace.hand[-1, :2] - trace.hand[0, :2]))
        finer = {s: others.get(f'steps_{s}') for s in (1, 10, 80)}
        if steps == 80:
            return trace.path_deviation < 0.01 * distance
        coarser_ok = finer[{1: 10, 10: 80}[steps]]
        return coarser_ok is not None and trace.path_deviation > coarser_ok.path_deviation
    claim = {1: 'path deviates more than with 10 steps', 10: 'reasonably straight: deviates more than with 80',
             80: 'very good: deviation under 1% of the distance'}[steps]
    return Maneuver(f'steps_{steps}', 'Step size', 'krpm4.yaml', (90, 0, -90, 0), (3.0, 0.0, 0.0), steps=steps,
                    execute=False, claim=claim, holds=holds)


MANEUVERS = ([_fig2(i) for i in range(4)] + [_fig3(i) for i in range(4)]
             + [_fig4(a) for a in ('none', 'tolerance', 'tolerance_release', 'graded')]
             + [_fig5(a) for a in ('none', 'graded')] + [_fig6(a) for a in ('none', 'graded')]
             + [_step_size(s) for s in (1, 10, 80)])

BY_NAME = {m.name: m for m in MANEUVERS}
