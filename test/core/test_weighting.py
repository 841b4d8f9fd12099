"""The reach-avoidance weighting algorithms, one unit each."""

import numpy as np
import pytest

from conftest import deg
from krpm_ros.core.weighting import (ABIG, ALGORITHMS, FixedWeights, GradedWeights, ToleranceReleaseWeights,
                                     ToleranceWeights, make_weighting)
from krpm_ros.core.weighting import TOLERANCE as TOL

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
        assert np.all(np.isfinite(A)) and np.all(A >= 1.0) and np.all(A <= ABIG)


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
