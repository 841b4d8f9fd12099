"""The reach-avoidance weighting algorithms, one unit each."""

import numpy as np
import pytest

from conftest import deg
from test_controller import Clock
from krpm_ros.core.controller import Controller
from krpm_ros.core.weighting import (ABIG, ALGORITHMS, MAX_WEIGHT, ClampWeights, FixedWeights, GradedWeights,
                                     GradientProjection, ToleranceReleaseWeights, ToleranceWeights,
                                     WeightedLeastNormWeights, joint_limit_gradient, make_weighting)
from krpm_ros.core.weighting import TOLERANCE as TOL
from krpm_ros.core.kinematics import forward_kinematics, jacobian
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.rrl import SINGULAR_CONDITION, null_space_motion_kernel, optimal_rrl, rrl_step
from krpm_ros.core.status import Code

LOWER, UPPER = deg(-100, -100, -100, -100), deg(100, 100, 100, 100)


def test_none_is_identity_or_the_fixed_weights():
    q = deg(0, 95, -95, 0)
    assert np.all(FixedWeights().weights(q, np.zeros(4), LOWER, UPPER) == 1.0)
    np.testing.assert_array_equal(FixedWeights((1, 2, 1, 1)).weights(q, np.zeros(4), LOWER, UPPER), [1, 2, 1, 1])


def test_tolerance_weights_joints_inside_the_zone_of_either_limit():
    q = deg(0, 91, -95, 89)
    for direction in (np.ones(4), -np.ones(4), np.zeros(4)):  # algorithm 1 ignores the direction
        np.testing.assert_array_equal(ToleranceWeights(ABIG, TOL).weights(q, direction, LOWER, UPPER),
                                      [1, ABIG, ABIG, 1])


def test_tolerance_release_frees_a_joint_moving_away_from_its_limit():
    q = deg(95, 95, -95, -95)
    direction = np.array([-1.0, 1.0, 1.0, -1.0])  # away, toward, away, toward
    np.testing.assert_array_equal(ToleranceReleaseWeights(ABIG, TOL).weights(q, direction, LOWER, UPPER),
                                  [1, ABIG, 1, ABIG])
    # not moving (the first step): held like algorithm 1
    np.testing.assert_array_equal(ToleranceReleaseWeights(ABIG, TOL).weights(q, np.zeros(4), LOWER, UPPER),
                                  [ABIG] * 4)


def test_graded_runs_from_one_at_mid_range_to_abig_at_a_limit():
    q = deg(0, 50, -100, 130)
    np.testing.assert_allclose(GradedWeights(ABIG).weights(q, np.ones(4) * np.sign(q), LOWER, UPPER),
                               [1, (1 + ABIG) / 2, ABIG, ABIG])
    # moving toward mid-range: unity
    np.testing.assert_array_equal(GradedWeights(ABIG).weights(q, -np.sign(q), LOWER, UPPER)[1:], [1, 1, 1])


def test_graded_uses_each_joints_own_mid_range():
    lower, upper = deg(-100, 0), deg(160, 20)
    np.testing.assert_allclose(GradedWeights(11.0).weights(deg(30, 15), np.ones(2), lower, upper), [1, 6])


def test_continuous_joints_are_never_weighted():
    inf = np.full(2, np.inf)
    for w in (ToleranceWeights(), ToleranceReleaseWeights(), GradedWeights()):
        np.testing.assert_array_equal(w.weights(np.array([5.0, -50.0]), np.ones(2), -inf, inf), [1, 1])


@pytest.mark.parametrize('name', sorted(ALGORITHMS))
def test_weights_are_finite_and_at_least_one(name):
    rng = np.random.default_rng(0)
    w = make_weighting(name, ABIG, TOL)
    for _ in range(200):
        A = w.weights(rng.uniform(-2, 2, 4), rng.choice([-1.0, 0.0, 1.0], 4), LOWER, UPPER)
        largest = MAX_WEIGHT if name in ('weighted_least_norm', 'clamp') else ABIG
        assert np.all(np.isfinite(A)) and np.all(A >= 1.0) and np.all(A <= largest)


@pytest.mark.parametrize('args, message', [
    (('chan_dubey',), "unknown weighting algorithm 'chan_dubey': use one of none, tolerance"),
    (('graded', 0.5), 'abig must be a finite number >= 1 (got 0.5)'),
    (('graded', float('nan')), 'abig must be a finite number >= 1'),
    (('tolerance', 100.0, -0.1), 'tolerance must be a finite angle >= 0 rad'),
    (('none', 100.0, 0.1, [1, 0, 1, 1]), 'fixed weights must be finite and > 0'),
])
def test_bad_parameters_are_refused(args, message):
    with pytest.raises(ValueError) as error:
        make_weighting(*args)
    assert message in str(error.value)


def test_make_weighting_passes_parameters():
    assert make_weighting('tolerance_release', 50.0, 0.2) == ToleranceReleaseWeights(50.0, 0.2)
    assert make_weighting('graded', 7.0) == GradedWeights(7.0)
    assert make_weighting('none', fixed_weights=[1, 2]) == FixedWeights((1.0, 2.0))
    assert make_weighting('none', fixed_weights=[]) == FixedWeights()


def chan_dubey_criterion(q, lower, upper):
    """H(q) of Chan & Dubey (1995), written out here to check its gradient against."""
    return float(np.sum((upper - lower) ** 2 / (4.0 * (upper - q) * (q - lower))))


def test_joint_limit_gradient_is_the_gradient_of_chan_dubeys_criterion():
    q = deg(0, 60, -95, 30)
    assert chan_dubey_criterion(np.zeros(4), LOWER, UPPER) == pytest.approx(4.0)  # 1 per joint at mid-range
    h = 1e-7
    numeric = [(chan_dubey_criterion(q + h * e, LOWER, UPPER) - chan_dubey_criterion(q - h * e, LOWER, UPPER))
               / (2 * h) for e in np.eye(4)]
    np.testing.assert_allclose(joint_limit_gradient(q, LOWER, UPPER), numeric, rtol=1e-6)
    assert joint_limit_gradient(q, LOWER, UPPER)[0] == 0.0  # mid-range: no weight


def test_weighted_least_norm_weights_only_joints_moving_toward_a_limit():
    q = deg(0, 95, 95, -60)
    gradient = joint_limit_gradient(q, LOWER, UPPER)
    assert gradient[1] == pytest.approx(114.52, abs=0.01)  # 200^2 * 190 / (4 * 5^2 * 195^2) per deg, in rad
    direction = np.array([1.0, 1.0, -1.0, -1.0])  # -, toward +100, back toward 0, toward -100
    np.testing.assert_allclose(WeightedLeastNormWeights().weights(q, direction, LOWER, UPPER),
                               [1.0, 1.0 + gradient[1], 1.0, 1.0 - gradient[3]], rtol=1e-12)
    # at (or past) a limit the weight is capped, finite: README, at most 1e6
    assert WeightedLeastNormWeights().weights(deg(100, 0, 0, 0), np.ones(4), LOWER, UPPER)[0] == 1e6


def test_clamp_removes_a_joint_at_its_limit_until_the_motion_frees_it():
    q = deg(95, 95, -50, 0)  # joints 1 and 2 within 10 deg of +100
    direction = np.array([1.0, -1.0, 1.0, 0.0])  # joint 1 pushes on, joint 2 moves back
    np.testing.assert_array_equal(ClampWeights(TOL).weights(q, direction, LOWER, UPPER),
                                  [MAX_WEIGHT, 1.0, 1.0, 1.0])
    assert ClampWeights(TOL).weights(q, np.zeros(4), LOWER, UPPER)[1] == MAX_WEIGHT  # unknown: held


def test_gradient_projection_moves_toward_mid_range_without_moving_the_hand(krpm4):
    gp = GradientProjection()
    q = deg(150, -20, -140, 30)
    np.testing.assert_array_equal(gp.weights(q, np.zeros(4), krpm4.lower, krpm4.upper), 1.0)  # eq. 9: A = I
    J = jacobian(krpm4, q)
    z = gp.null_space_preference(q, krpm4.lower, krpm4.upper)
    motion = null_space_motion_kernel(J, np.ones(4), z)
    assert np.abs(J @ motion).max() < 1e-12  # the hand stays still
    # an orthogonal projection of z (A = I), so down the distance from mid-range: motion . z = |motion|^2 > 0
    assert motion @ z == pytest.approx(motion @ motion, rel=1e-9) and motion @ motion > 1e-4
    # in the servo's step: the pseudo-inverse's rates plus that motion, faded toward a singular
    # configuration (1 - log cond / log singular_condition: all of it at cond 1, none when singular)
    v = np.array([0.1, 0.0, 0.0])
    solution, _ = rrl_step(krpm4, gp, q, np.zeros(4), v)
    fade = 1.0 - np.log(solution.condition) / np.log(SINGULAR_CONDITION)
    assert 0.5 < fade < 1.0
    np.testing.assert_allclose(solution.rates, optimal_rrl(J, v).rates + fade * motion, atol=1e-12)
    np.testing.assert_allclose(J @ solution.rates, v, atol=1e-12)
    stretched = deg(0, 0.1, -0.1, 150)  # nearly singular (cond ~2e7): a tenth of the motion is left
    solution, _ = rrl_step(krpm4, gp, stretched, np.zeros(4), v)
    J = jacobian(krpm4, stretched)
    motion = null_space_motion_kernel(J, np.ones(4), gp.null_space_preference(stretched, krpm4.lower, krpm4.upper))
    fade = (solution.rates - optimal_rrl(J, v).rates) @ motion / (motion @ motion)
    assert fade == pytest.approx(1.0 - np.log(solution.condition) / np.log(SINGULAR_CONDITION), abs=1e-6)
    assert fade < 0.1


def mid_range_descent(arm, q, gain):
    """-gain dH/dq of Liegeois' distance from mid-range, H = 1/n sum_i ((q_i - mid_i) / half_i)^2, by numpy."""
    mid, half = (arm.upper + arm.lower) / 2, (arm.upper - arm.lower) / 2
    return -gain * 2 * (q - mid) / (arm.n * half ** 2)


def null_space_projector(J):
    """I - J^+ J, by numpy."""
    return np.eye(J.shape[1]) - np.linalg.pinv(J) @ J


def test_gradient_projection_pulls_30_dh_dq_over_a_goal_move_and_3_dh_dq_per_second_in_the_servo(krpm4):
    # README: "-30 dH/dq over a goal move, -3 dH/dq rad/s in the servo, faded out toward a singular configuration
    # (times 1 - log cond / log `singular_condition`)", A = I, the gains written here, not imported
    clock = Clock()
    controller = Controller(krpm4, {**defaults(RRL_NODE, krpm4), 'algorithm': 'gradient_projection',
                                    'acceleration_limits': [np.inf] * krpm4.n}, clock, clock)
    q = deg(20, -40, 60, -30)
    controller.joint_state(q, None, 0.0)
    controller.twist(np.zeros(3), None)  # the hand held: the rates are the pull alone
    J = jacobian(krpm4, q)
    fade = 1.0 - np.log(np.linalg.cond(J @ J.T)) / np.log(RRL_NODE['singular_condition'].default)
    np.testing.assert_allclose(controller.next_command(clock()).rates,
                               fade * null_space_projector(J) @ mid_range_descent(krpm4, q, 3.0), atol=1e-12)
    # A goal move to the hand's own pose: its s straight-line steps do nothing but the pull, spread over them
    steps = 10
    plan, code, _ = controller.plan(forward_kinematics(krpm4, q), None, steps)
    rows = [q]
    for _ in range(steps):
        rows.append(rows[-1] + null_space_projector(jacobian(krpm4, rows[-1])) @ mid_range_descent(
            krpm4, rows[-1], 30.0) / steps)
    assert code == Code.OK and np.linalg.norm(rows[-1] - q) > 0.5  # rad: a pull, not rounding
    np.testing.assert_allclose(plan.positions[:steps + 1], rows, atol=1e-12)


def test_unknown_algorithm_names_every_valid_one():
    with pytest.raises(ValueError) as refused:
        make_weighting('chan-dubey')
    assert str(refused.value) == ("unknown weighting algorithm 'chan-dubey': use one of none, tolerance, "
                                  'tolerance_release, graded, weighted_least_norm, clamp, gradient_projection')
