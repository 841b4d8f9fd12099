"""The paper's maneuvers (Figures 2 to 6 and the step-size study) and what the paper says of each, and the
servo's twist past an obstacle (the redundancy against slowing down).

Plain data and numpy: the demo drives the nodes through them, the plots and
the table judge the recorded data with `claim` / `holds`.  Angles in degrees,
as the paper quotes them.
"""

from dataclasses import dataclass, field

import numpy as np

from krpm_ros.core.parameters import RRL_NODE

JERK_WINDOW = 0.1  # s: commanded_jerk's averaging window
JERK_SLACK = 1.1  # the estimate's share over the limit that still holds: ticks 7-12 ms apart, each held that long


@dataclass(frozen=True)
class Maneuver:
    """One goal move of the paper, and the paper's statement about it.

    name: unique label (also published on /krpm_demo/maneuver while it runs).
    figure: which figure it reproduces.
    arm_file: the arm file (config/) both nodes use.
    start: joint angles, deg.  target: hand state (X m, Z m, P deg) of a planar arm, or the hand
        position (x, y, z) m of a spatial one (its orientation: the start's).
    execute: drive the arm (false: plan only, for runs without avoidance that
        pass a limit the mock arm's hard stops would not let it pass).
    fixed_weights: diagonal of A for algorithm none (Figure 3).
    arm_node: the arm node that runs it ('': the demo's --arm choice).
    settings: rrl_node parameters beside the defaults, (name, value) pairs (e.g. jerk limits).
    task_axes: the move_to request's task_axes ('': all of them).
    twist: instead of a move_to, this twist streamed to ~/twist_cmd for `seconds`: of a planar arm
        (X m/s, Z m/s, P deg/s).
    obstacle: a ball on collision_object while it runs: ((x, y, z) m in the base frame, radius m).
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
    arm_node: str = ''
    settings: tuple = ()
    task_axes: str = ''
    twist: tuple = ()
    seconds: float = 0.0
    obstacle: tuple = ()
    claim: str = ''
    holds: object = field(default=None, compare=False, repr=False)


@dataclass
class Trace:
    """What a maneuver did, from the recorded data.

    joints: (k, n) joint angles, deg, start to end.
    hand: (k, 3) hand states (X, Z, P deg) along the way; of a spatial arm, hand positions (x, y, z) m.
    position_error, orientation_error: final hand errors (m, rad).
    path_deviation: largest distance from the straight line, m.
    reached: the service said the target was reached.
    command_times, commands: rrl_node's ~/joint_command while it ran: stamps (s) and joint rates (k, n) rad/s
        (empty when planned only).
    turn: the angle the hand turned from start to end, deg (spatial arms; 0 for planar ones).
    margin: the smallest limit margin of the plan, deg (negative: it passes a limit).
    completed: of a twist, the share of the commanded hand path the hand went (nan for a move_to).
    clearance: of a maneuver with an obstacle, the arm's smallest distance to it, m (nan without).
    """

    joints: np.ndarray
    hand: np.ndarray
    position_error: float
    orientation_error: float
    path_deviation: float
    reached: bool
    command_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    commands: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    turn: float = 0.0
    margin: float = np.nan
    completed: float = np.nan
    clearance: float = np.nan


def commanded_jerk(times, rates, window=JERK_WINDOW):
    """The largest jerk of commanded joint rates, rad/s^3: the slope of their acceleration, fitted over
    `window` s.

    A tick runs a few ms after the joint_states it is stamped with, and not always as long after; a
    second difference over one 10 ms period turns that jitter into jerk (1 ms off at 15 rad/s^2 reads as
    150 rad/s^3).  Over a window the jitter averages out (to a few %), while a step of acceleration (no
    jerk limit) still reads as its height over the window.

    Args:
        times: (k,) stamps, s, increasing.
        rates: (k, n) joint rates, rad/s.

    Returns:
        (times of the estimates (m,), jerk (m, n)) and nothing for fewer than two windows of data.
    """
    times, rates = np.asarray(times, dtype=float), np.asarray(rates, dtype=float)
    if len(times) < 3 or times[-1] - times[0] < 2 * window:
        return np.zeros(0), np.zeros((0, rates.shape[1] if rates.ndim == 2 else 0))
    keep = np.concatenate(([True], np.diff(times) > 0))  # a repeated stamp: the same joint_states
    times, rates = times[keep], rates[keep]
    grid = np.arange(times[0], times[-1], window / 4)
    velocity = np.column_stack([np.interp(grid, times, column) for column in rates.T])
    lag = 4  # grid points per window
    acceleration = (velocity[lag:] - velocity[:-lag]) / window
    jerk = (acceleration[lag:] - acceleration[:-lag]) / window
    return grid[lag:-lag], jerk


def _moved(trace, joint):
    return abs(trace.joints[-1, joint - 1] - trace.joints[0, joint - 1])


def _at_target(trace):
    return trace.reached and trace.position_error < 1e-6 and trace.orientation_error < 1e-6


def _in_limits(trace, limit=160.0):
    return bool(np.all(np.abs(trace.joints) <= limit + 1e-9))


FIG2_STARTS = [(90, -90, 0, 0), (90, 0, -90, 0), (45, 45, -45, -45), (-30, 60, 30, -60)]
FIG3_WEIGHTS = [1.0, 2.0, 10.0, 100.0]
FIG4_JERK = 50.0  # rad/s^3 per joint: 0.3 s to reach the arm file's 15.7 rad/s^2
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


def _largest_jerk(trace):
    return float(np.abs(commanded_jerk(trace.command_times, trace.commands)[1]).max(initial=0.0))


def _fig4_jerk(limited):
    """Figure 4's graded move executed on the simulated arm, with acceleration limits only or also jerk limits."""
    def holds(trace, others):
        keeps = _at_target(trace) and trace.joints[:, 2].min() >= -100.0 - 1e-6 and len(trace.commands) > 0
        return keeps and (_largest_jerk(trace) <= JERK_SLACK * FIG4_JERK) == limited
    claim = f'joint 3 keeps >= -100; commanded jerk {"within" if limited else "over"} {FIG4_JERK:g} rad/s^3 ' + (
        f'(+{JERK_SLACK - 1:.0%}: the estimate over {JERK_WINDOW * 1000:.0f} ms)' if limited else
        '(acceleration steps)')
    return Maneuver('figure4_sim_' + ('jerk' if limited else 'acceleration'), 'Figure 4, jerk', 'krpm4_fig4.yaml',
                    (90, 0, -90, 0), (3.0, 0.0, 0.0), algorithm='graded', arm_node='sim_arm_node',
                    settings=(('jerk_limits', (FIG4_JERK,) * 4),) if limited else (), claim=claim, holds=holds)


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


PANDA_READY = (0, -45, 0, -135, 0, 90, 45)  # Franka's "ready" pose, deg
PANDA_TARGET = (0.1, 0.3, 0.1)  # m: low beside the base, the hand pointing down as at the start


def _panda(task_axes):
    if not task_axes:
        return Maneuver('panda_pose', 'Task axes', 'panda.yaml', PANDA_READY, PANDA_TARGET, algorithm='graded',
                        execute=False, claim="the full pose (the start's orientation) passes a reach limit",
                        holds=lambda t, o: t.margin < 0)
    return Maneuver('panda_position', 'Task axes', 'panda.yaml', PANDA_READY, PANDA_TARGET, algorithm='graded',
                    task_axes=task_axes,
                    claim='position only: reached with every joint over 10 deg inside its limits, the hand turned',
                    holds=lambda t, o: _at_target(t) and t.margin > 10.0 and t.turn > 5.0)


# The hand of Figure 4's start, (2, -2), driven 0.9 m toward the base: the elbow's link swings toward a ball
COLLISION_TWIST, COLLISION_SECONDS = (-0.3, 0.0, 0.0), 3.0
COLLISION_BALL = ((-0.45, 0.0, -1.1), 0.1)
HALT_DISTANCE = RRL_NODE['collision_halt_distance'].default  # m


def _collision(avoidance):
    """The twist past the ball with collision_avoidance `avoidance`: redundancy steers the arm clear with the
    hand on its line, slow_down (Servo's behaviour) halts before the ball."""
    if avoidance == 'redundancy':
        claim = 'the hand goes >= 90% of its path on its line (< 1 mm off), no nearer than the halt distance'
        def holds(trace, others):
            return trace.completed >= 0.9 and trace.path_deviation < 1e-3 and trace.clearance >= HALT_DISTANCE * 0.9
    else:
        claim = 'halts before the ball: < 70% of the path, no nearer than the halt distance'
        def holds(trace, others):
            return trace.completed < 0.7 and trace.clearance >= HALT_DISTANCE * 0.9
    return Maneuver(f'collision_{avoidance}', 'Collisions', 'krpm4.yaml', (90, 0, -90, 0), (), algorithm='graded',
                    settings=(('collision_avoidance', avoidance), ('command_timeout', 1.0)), twist=COLLISION_TWIST,
                    seconds=COLLISION_SECONDS, obstacle=COLLISION_BALL, claim=claim, holds=holds)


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
             + [_fig4_jerk(limited) for limited in (False, True)]
             + [_fig5(a) for a in ('none', 'graded')] + [_fig6(a) for a in ('none', 'graded')]
             + [_step_size(s) for s in (1, 10, 80)] + [_panda(axes) for axes in ('', 'position')]
             + [_collision(avoidance) for avoidance in ('redundancy', 'slow_down')])

BY_NAME = {m.name: m for m in MANEUVERS}
