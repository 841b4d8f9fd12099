"""Null-space objectives (core/objectives.py): a preferred posture, manipulability and distance from the
reach limits move the arm without moving the hand (J w = 0 for their part), each objective improves,
with any weighting, and a held pose turns the elbow onto the posture asked for."""

import numpy as np
import pytest

from conftest import deg
from test_weighting import null_space_projector
from krpm_ros.core.controller import Controller
from krpm_ros.core.kinematics import forward_kinematics, jacobian, task_error
from krpm_ros.core.objectives import NullSpaceObjectives, log_manipulability, manipulability_direction
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.rrl import SINGULAR_CONDITION, rrl_step
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import make_weighting

ALGORITHMS = ('none', 'graded', 'weighted_least_norm', 'tolerance_release')


def random_configurations(arm, count, seed=0):
    rng = np.random.default_rng(seed)
    return arm.lower + (arm.upper - arm.lower) * rng.uniform(0.1, 0.9, (count, arm.n))


def objective_gradient(arm, name, posture):
    """dH/dq of each objective as an outside reader writes it from its definition (numpy only), and the
    sign of the change that improves it (-1: H goes down)."""
    if name == 'posture':
        return (lambda q: q - posture), -1.0
    if name == 'manipulability':
        def gradient(q, h=1e-6):
            def log_m(q):
                J = jacobian(arm, q)
                return 0.5 * np.log(np.linalg.det(J @ J.T))
            return np.array([(log_m(q + h * e) - log_m(q - h * e)) / (2 * h) for e in np.eye(arm.n)])
        return gradient, 1.0
    span = arm.upper - arm.lower
    return (lambda q: span ** 2 * (2 * q - arm.upper - arm.lower) / (4 * (arm.upper - q) ** 2 * (q - arm.lower) ** 2)
            ), -1.0


def objectives_of(name, posture):
    gains = {'posture': dict(posture_gain=1.0, posture=tuple(posture)), 'manipulability': dict(manipulability_gain=1.0),
             'limit_distance': dict(limit_distance_gain=1.0)}
    return NullSpaceObjectives(**gains[name])


def test_log_manipulability_is_yoshikawas_measure_and_its_gradient_the_derivative(panda):
    for q in random_configurations(panda, 20):
        J = jacobian(panda, q)
        assert log_manipulability(J) == pytest.approx(np.log(np.sqrt(np.linalg.det(J @ J.T))), rel=1e-10)
        expected = objective_gradient(panda, 'manipulability', None)[0](q)
        np.testing.assert_allclose(manipulability_direction(panda.layout, q), expected,
                                   atol=1e-4 * np.abs(expected).max())
    assert log_manipulability(np.array([[1.0, 0.0], [2.0, 0.0]])) == -np.inf  # singular: m = 0


def test_a_posture_weight_counts_that_joints_error_as_many_times(krpm4):
    q, posture = np.zeros(4), np.array([0.1, 0.2, 0.1, 0.3])
    weighted = NullSpaceObjectives(posture_gain=1.0, posture=tuple(posture), posture_weights=(1.0, 1.0, 3.0, 1.0))
    np.testing.assert_allclose(weighted.motion(krpm4, q), [0.1, 0.2, 0.3, 0.3])
    far = NullSpaceObjectives(posture_gain=0.5, posture=(3.0, 0.0, 4.0, 0.0))  # 5 rad away: at the gain, 0.5 rad/s
    np.testing.assert_allclose(far.motion(krpm4, q), [0.3, 0.0, 0.4, 0.0])


@pytest.mark.parametrize('algorithm', ALGORITHMS)
@pytest.mark.parametrize('name', ['posture', 'manipulability', 'limit_distance'])
def test_the_objectives_leave_the_hand_alone_and_improve(panda, algorithm, name):
    rng = np.random.default_rng(1)
    weighting = make_weighting(algorithm)
    posture = panda.default_positions
    gradient, improving = objective_gradient(panda, name, posture)
    objectives = objectives_of(name, posture)
    rates_of_change = []
    for q in random_configurations(panda, 30):
        direction = rng.choice([-1.0, 0.0, 1.0], panda.n)
        v = rng.normal(0.0, 0.05, panda.m)
        task, _ = rrl_step(panda, weighting, q, direction, v)
        both, _ = rrl_step(panda, weighting, q, direction, v, objectives=objectives)
        J, null = jacobian(panda, q), both.rates - task.rates
        np.testing.assert_allclose(J @ both.rates, v, atol=1e-9)  # the twist done exactly, objectives on
        assert np.abs(J @ null).max() <= 1e-9 * max(1.0, np.abs(null).max())
        rates_of_change.append(improving * gradient(q) @ null)
    rates_of_change = np.array(rates_of_change)
    scale = np.abs(rates_of_change).max()
    print(f'{name}, {algorithm}: d(objective)/dt improving in {np.mean(rates_of_change > 0):.0%}, '
          f'median {np.median(rates_of_change):.3g}')
    assert np.all(rates_of_change >= -1e-9 * scale), 'an objective got worse'
    assert np.mean(rates_of_change > 1e-6 * scale) > 0.9


def test_the_objectives_fade_out_toward_a_singular_configuration(krpm4):
    # README: "it fades out toward a singular configuration": times 1 - log cond / log singular_condition (cond of
    # J J^T, A = I), none at singular_condition; the paper's arm stretching out (joints 2-4 toward 0), the
    # posture's pull within its gain of 1 rad/s, by numpy
    posture = deg(0, 30, 30, 30)
    objectives = NullSpaceObjectives(posture_gain=1.0, posture=tuple(posture))
    fades = []
    for bend in deg(40, 10, 3, 1, 0.3, 0.1, 0.03):
        q = np.array([0.3, bend, -bend, bend])
        solution, _ = rrl_step(krpm4, make_weighting('none'), q, np.zeros(4), np.zeros(3), objectives=objectives)
        J, pull = jacobian(krpm4, q), posture - q
        fade = max(0.0, 1.0 - np.log(np.linalg.cond(J @ J.T)) / np.log(SINGULAR_CONDITION))
        expected = fade * null_space_projector(J) @ pull / max(1.0, np.linalg.norm(pull))
        np.testing.assert_allclose(solution.rates, expected, atol=1e-9)
        fades.append(fade)
    assert fades[0] > 0.6 and np.all(np.diff(fades) < 0.0) and fades[-1] == 0.0


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def hold_hand(arm, q, seconds, stream='pose', **parameters):
    """A controller holding the hand where it is at q for `seconds`, with a pose_cmd stream of that pose or a
    twist_cmd stream of zeros (`stream`), the arm going where it is commanded.

    Returns:
        (joint angles (ticks, n), codes, the target pose).
    """
    clock = Clock()
    values = {**defaults(RRL_NODE, arm), **parameters}
    controller = Controller(arm, values, clock, clock)
    period = 1.0 / values['rate']
    target, angles, codes = forward_kinematics(arm, q), [], []
    q = q.copy()
    for _ in range(round(seconds / period)):
        controller.joint_state(q.copy(), None, 0.0)
        held = controller.pose(target, None) if stream == 'pose' else controller.twist(np.zeros(arm.m), None)
        assert held is None
        tick = controller.next_command(clock.t)
        q = np.clip(q + np.asarray(tick.rates) * period, arm.lower, arm.upper)
        angles.append(q.copy())
        codes.append(controller.last.code)
        clock.t += period
    return np.array(angles), codes, target


def self_motion(arm, q, arc):
    """The joint angles `arc` rad along the self-motion of the arm from q (the null space of J followed)."""
    q = q.copy()
    steps = 2000
    for _ in range(steps):
        null = np.linalg.svd(jacobian(arm, q))[2][-1]  # the arm has one redundant joint: one null direction
        q += arc / steps * null * np.sign(null[0])
    return q


# graded's weights (20-60 here, the joints moving outward) slow the null-space motion as they slow the task's
# (A^-1 z): the same pull takes a ten times larger gain.  README: "A zero twist, or a pose stream at its target,
# holds the hand while the arm moves to the posture"
@pytest.mark.parametrize('stream', ['pose', 'twist'])
@pytest.mark.parametrize('algorithm, gain', [('none', 2.0), ('graded', 20.0)])
def test_a_held_hand_turns_the_arm_onto_the_preferred_posture(krpm4, algorithm, gain, stream):
    q = np.radians([20.0, -40.0, 60.0, -30.0])
    posture = self_motion(krpm4, q, 0.6)  # the same hand pose, the joints elsewhere
    angles, codes, target = hold_hand(krpm4, q, 5.0, stream, algorithm=algorithm, posture_gain=gain,
                                      posture=posture.tolist())
    hand_error = max(np.abs(task_error(krpm4, forward_kinematics(krpm4, a), target)).max() for a in angles)
    print(f'{stream}, {algorithm}: from {np.linalg.norm(q - posture):.3f} rad to '
          f'{np.linalg.norm(angles[-1] - posture):.2g} rad of the posture, the hand at most {hand_error:.2g} off '
          'its pose')
    assert np.linalg.norm(angles[-1] - posture) < 0.01
    assert hand_error < 1e-3
    assert set(codes) <= {Code.OK, Code.VELOCITY_LIMITED}


def test_a_posture_on_a_reach_limit_is_approached_and_the_limit_kept(panda):
    # The posture asks joint 1 onto its upper limit (and hardly minds the others): the null-space motion
    # pauses at the braking bound, so the joint stops on the limit, and no joint is said to be held (the
    # task does not need one)
    q = panda.default_positions.copy()
    q[0] = panda.upper[0] - 0.1
    posture = q.copy()
    posture[0] = panda.upper[0]
    angles, codes, _ = hold_hand(panda, q, 4.0, posture_gain=3.0, posture=posture.tolist(), algorithm='none',
                                 posture_weights=[100.0] + [0.01] * 6)
    assert np.all(angles <= panda.upper) and np.all(angles >= panda.lower)
    print(f'joint 1 from {panda.upper[0] - q[0]:.3f} to {panda.upper[0] - angles[-1, 0]:.2g} rad of its limit')
    assert panda.upper[0] - angles[-1, 0] < 0.01
    assert Code.JOINT_BOUND not in codes


def test_a_posture_message_sets_the_named_joints_and_a_bad_one_is_refused_in_words(panda):
    clock = Clock()
    controller = Controller(panda, defaults(RRL_NODE, panda), clock, clock)
    posture, warning = controller.posture(['panda_joint4', 'panda_joint2'], np.array([-2.0, 0.3]))
    assert warning is None
    expected = panda.default_positions.copy()
    expected[[3, 1]] = -2.0, 0.3
    np.testing.assert_allclose(posture, expected)
    assert controller.posture(['elbow'], np.array([0.1])) == (
        None, "posture ignored: unknown joints ['elbow'] (the arm's: " + ', '.join(panda.joint_names) + ')')
    with pytest.raises(ValueError, match='posture .*panda_joint4 outside the reach limits'):
        controller.settings_for({**controller.parameters, 'posture': [0.0, 0.0, 0.0, 0.5, 0.0, 1.0, 0.0]})


def test_with_graded_a_pull_takes_about_ten_times_the_gain_it_takes_with_none(krpm4):
    # README: "about ten times": over the same 5 s, none at 2 and graded at 20 reach the posture; a tenth of
    # each (none at 0.2, graded at 2) leaves the arm well short of it
    q = np.radians([20.0, -40.0, 60.0, -30.0])
    posture = self_motion(krpm4, q, 0.6)

    def left(algorithm, gain):
        angles, _, _ = hold_hand(krpm4, q, 5.0, 'twist', algorithm=algorithm, posture_gain=gain,
                                 posture=posture.tolist())
        return np.linalg.norm(angles[-1] - posture)
    reached = {(a, g): left(a, g) for a, g in (('none', 2.0), ('graded', 20.0), ('none', 0.2), ('graded', 2.0))}
    print(', '.join(f'{a} at {g:g}: {d:.3f} rad left' for (a, g), d in reached.items()))
    assert reached['none', 2.0] < 0.01 and reached['graded', 20.0] < 0.01
    assert reached['none', 0.2] > 0.2 and reached['graded', 2.0] > 0.2
