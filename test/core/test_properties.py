"""Property tests of the core (hypothesis): random planar arms, configurations and hand velocities.

Whatever the arm, the RRL either satisfies J w = v or says it is singular, the weights
are finite and >= 1, nothing is NaN, and a goal move reaches its target or says why not
(never "out of reach" for a target that is the hand pose of joint angles inside the limits).
The examples are seeded (the 'replayable' profile of conftest.py). The goal move's success
floor is checked on the benchmark's own targets (bench/core_bench.py's reach quality).
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from krpm_ros.core.arm import planar_arm
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.kinematics import forward_kinematics, jacobian
from krpm_ros.core.rrl import optimal_rrl
from krpm_ros.core.hard_limits import scale_to_limits
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import ALGORITHMS, make_weighting

FAST = settings(max_examples=6000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=4000, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def arms(draw):
    """A planar arm of 3..10 joints with random links and limits, and a configuration inside them."""
    n = draw(st.integers(3, 10))
    lengths = draw(st.lists(st.floats(0.05, 3.0), min_size=n, max_size=n))
    lower = np.array(draw(st.lists(st.floats(-3.1, -0.05), min_size=n, max_size=n)))
    upper = np.array(draw(st.lists(st.floats(0.05, 3.1), min_size=n, max_size=n)))
    fractions = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=n, max_size=n)))
    q = lower + fractions * (upper - lower)
    return planar_arm(lengths, lower, upper, [1.0] * n, q), q


finite = st.floats(-10.0, 10.0, allow_nan=False)


@FAST
@given(arms(), st.lists(finite, min_size=3, max_size=3), st.sampled_from(sorted(ALGORITHMS)),
       st.floats(1.0, 1e4), st.floats(0.0, 1.0), st.lists(st.sampled_from([-1.0, 0.0, 1.0]), min_size=10,
                                                              max_size=10))
def test_rrl_solves_or_says_singular(arm_q, v, algorithm, abig, tolerance, direction):
    arm, q = arm_q
    A = make_weighting(algorithm, abig, tolerance).weights(q, np.array(direction[:arm.n]), arm.lower, arm.upper)
    assert np.all(np.isfinite(A)) and np.all(A >= 1.0)
    J = jacobian(arm, q)
    solution = optimal_rrl(J, np.array(v), A)
    assert np.all(np.isfinite(solution.rates))
    if not solution.singular:
        scale = max(1.0, np.abs(v).max())
        np.testing.assert_allclose(J @ solution.rates, v, atol=1e-8 * scale)
    else:
        assert np.all(solution.rates == 0.0)


@SLOW
@given(arms(), st.lists(st.floats(0.0, 1.0), min_size=10, max_size=10), st.integers(1, 20),
       st.sampled_from(sorted(ALGORITHMS)))
def test_goal_move_reaches_or_says_why_not(arm_q, fractions, steps, algorithm):
    arm, q = arm_q
    goal = arm.lower + np.array(fractions[:arm.n]) * (arm.upper - arm.lower)
    target = forward_kinematics(arm, goal)  # reachable by construction
    result = goal_move(arm, q, target, steps, make_weighting(algorithm), max_nr_iterations=30)
    assert np.all(np.isfinite(result.positions)) and np.all(np.isfinite(result.hand_path))
    if result.reached:
        assert result.position_error <= 1e-9 and result.orientation_error <= 1e-9
        np.testing.assert_allclose(forward_kinematics(arm, result.final_positions).position, target.position,
                                   atol=1e-8)
    else:
        assert result.code in (Code.NOT_CONVERGED, Code.SINGULAR) and result.message


# Floors from bench/core_bench.py's reach quality (1000 targets, default_rng(2026), the node's
# defaults): 100.0% on krpm4 and 99.8% on the Panda with the joint-space fallback, 60% and 57% by
# the straight line alone.  The floors sit 0.3 points (3 targets) under those figures, so only a
# real loss of reach fails, not a last-digit difference of floating point between machines.
@pytest.mark.parametrize('name, with_fallback, straight_line', [('krpm4', 0.997, 0.57), ('panda', 0.995, 0.54)])
def test_goal_move_success_floor_on_the_benchmark_targets(request, name, with_fallback, straight_line):
    arm = request.getfixturevalue(name)
    graded = make_weighting('graded')
    rng = np.random.default_rng(2026)
    count, reached, by_line = 1000, 0, 0
    for _ in range(count):
        target = forward_kinematics(arm, rng.uniform(arm.lower, arm.upper))
        result = goal_move(arm, arm.default_positions, target, 80, graded, hard_limits=True, fallback='joint_space')
        assert result.code != Code.OUT_OF_REACH, result.message  # reachable by construction
        good = (result.reached and max(result.position_error, result.orientation_error) <= 1e-6
                and bool(np.all(result.limit_margins >= 0.0)))
        reached += good
        by_line += good and result.strategy == 'straight_line'
    assert reached / count >= with_fallback, f'{reached}/{count} reached'
    assert by_line / count >= straight_line, f'{by_line}/{count} reached by the straight line'


@SLOW
@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=10), st.floats(0.01, 10.0))
def test_velocity_scaling_keeps_every_rate_within_its_limit_and_the_direction(rates, limit):
    """scale_to_limits: |w_i| <= limit_i for every joint after one common factor, the direction of w kept, and
    rates already within their limits untouched (a factor of exactly 1)."""
    w = np.array(rates)
    limits = np.full(len(w), limit) * np.linspace(1.0, 2.0, len(w))
    scaled, factor = scale_to_limits(w, limits)
    assert np.all(np.abs(scaled) <= limits * (1 + 1e-12))
    np.testing.assert_allclose(scaled, factor * w, rtol=1e-12, atol=0)
    inside = np.all(np.abs(w) <= limits)
    assert (factor == 1.0) == inside and 0.0 < factor <= 1.0
