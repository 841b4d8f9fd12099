"""The stages after the servo (core/pipeline.py), each on its own with a hand-made tick state."""

import numpy as np
import pytest

from krpm_ros.core.joint_commands import POSITION, TRAJECTORY, VELOCITY, JointCommand, shaper_for
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.collision_avoidance import AvoidCollisions, SlowForCollisions
from krpm_ros.core.pipeline import (AccelerationLimit, Pipeline, RateGuard, ReachGuard, ReachLimit, Step, TickState,
                                    pipeline_for)
from krpm_ros.core.servo import ServoOutput, ServoSettings
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import TimedPath

PERIOD = 0.01


@pytest.fixture
def settings(krpm4):
    # velocity limits from the arm file, acceleration limits 10 rad/s^2: 0.1 rad/s a period
    return ServoSettings.from_parameters({**defaults(RRL_NODE, krpm4), 'acceleration_limits': [10.0] * 4})


def state(settings, tick, q=None, **fields):
    return TickState(q, tick, tick, PERIOD, settings, **fields)


def through(pipeline, settings, tick, out, q=None, **fields):
    """One tick of the pipeline, its state made as the controller makes it (previous, dt, elapsed: since_last)."""
    previous, dt, elapsed = pipeline.since_last(tick, PERIOD)
    return pipeline.rates(state(settings, tick, q, previous=previous, dt=dt, elapsed=elapsed, **fields), out)


def output(rates, message=''):
    n = len(rates)
    return ServoOutput(np.array(rates, dtype=float), np.ones(n), np.ones(n), message=message)


def test_acceleration_limit_ramps_from_rest_at_the_limit_direction_kept(krpm4, settings):
    pipeline = Pipeline([AccelerationLimit()], shaper_for(krpm4, VELOCITY), ReachGuard(krpm4))
    asked = output([1.0, -0.5, 0.0, 0.0])
    out, _ = through(pipeline, settings, 0.0, asked)
    np.testing.assert_allclose(out.rates, [0.1, -0.05, 0.0, 0.0])  # 10 rad/s^2 * 0.01 s on the largest
    assert out.message == 'rate change limited by acceleration_limits'
    out, _ = through(pipeline, settings, 0.05, asked)  # 5 periods late: one period's step
    np.testing.assert_allclose(out.rates, [0.2, -0.1, 0.0, 0.0])
    out, _ = through(pipeline, settings, 0.06, output([0.0] * 4))
    assert out.message == 'ramping down by acceleration_limits' and np.abs(out.rates).max() == pytest.approx(0.1)


def test_acceleration_limit_changes_the_rates_sent_last_by_at_most_a_dt(settings):
    previous = np.array([0.5, 0.0, 0.0, 0.0])
    step = AccelerationLimit()(state(settings, 0.0, previous=previous, dt=0.005), np.array([-1.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(step.rates, [0.45, 0.0, 0.0, 0.0])  # 10 rad/s^2 * 0.005 s
    assert AccelerationLimit()(state(settings, 0.0, previous=previous, dt=0.01, at_once=True), np.zeros(4)) == Step(
        pytest.approx(np.zeros(4)))


def test_after_a_stop_at_once_or_a_reset_the_pipeline_starts_from_rest(krpm4, settings):
    pipeline = Pipeline([AccelerationLimit()], shaper_for(krpm4, VELOCITY), ReachGuard(krpm4))
    for k in range(20):
        through(pipeline, settings, k * PERIOD, output([1.0, 0.0, 0.0, 0.0]))
    out, _ = through(pipeline, settings, 0.2, output([0.0] * 4), at_once=True)
    assert np.all(out.rates == 0.0)
    np.testing.assert_allclose(through(pipeline, settings, 0.21, output([1.0, 0, 0, 0]))[0].rates, [0.1, 0, 0, 0])
    pipeline.reset()
    np.testing.assert_allclose(through(pipeline, settings, 0.22, output([1.0, 0, 0, 0]))[0].rates, [0.1, 0, 0, 0])


def test_a_ramp_starts_from_what_a_later_stage_sent_not_from_its_own_output(krpm4, settings):
    # ReachLimit cuts joint 2 near its limit; the next tick's ramp starts from the cut rate
    pipeline = Pipeline([AccelerationLimit(), ReachLimit(krpm4)], shaper_for(krpm4, VELOCITY), ReachGuard(krpm4))
    q = krpm4.default_positions.copy()
    q[1] = krpm4.upper[1] - 0.0005  # 0.05 rad/s at most for one period
    for k in range(10):
        through(pipeline, settings, k * PERIOD, output([0.0, 1.0, 0.0, 0.0]), krpm4.default_positions)
    out, _ = through(pipeline, settings, 0.1, output([0.0, 1.0, 0.0, 0.0]), q)
    assert out.rates[1] == pytest.approx(0.05) and 'joint2 braking for the reach limit' in out.message
    out, _ = through(pipeline, settings, 0.11, output([0.0, 1.0, 0.0, 0.0]), krpm4.default_positions)
    assert out.rates[1] == pytest.approx(0.15)  # 0.05 + 0.1: not the 1.0 + 0.1 the ramp had reached


@pytest.mark.parametrize('bad', [np.nan, np.inf, 1.01])
def test_rate_guard_turns_rates_not_finite_or_over_the_limits_into_zero_and_says_so(settings, bad):
    rates = np.array([0.0, 0.0, bad * settings.velocity_limits[2] if np.isfinite(bad) else bad, 0.0])
    step = RateGuard()(state(settings, 0.0), rates)
    assert np.all(step.rates == 0.0) and step.refused.startswith('refused to publish rates [')
    good = 0.99 * settings.velocity_limits
    assert RateGuard()(state(settings, 0.0), good) == Step(good)


def test_reach_guard_stops_angles_outside_the_reach_limits_or_nan(krpm4):
    guard, angles = ReachGuard(krpm4), krpm4.default_positions.copy()
    for command in (JointCommand(POSITION, angles), JointCommand(VELOCITY, np.full(4, 1e9)), None):  # rates: not its
        assert guard(command)[0] is command and guard(command)[1] == ''
    angles[1] = krpm4.lower[1] - 1e-9
    command, refused = guard(JointCommand(TRAJECTORY, np.zeros(4), TimedPath(angles[None], np.array([0.01]))))
    assert command is None and 'outside the reach limits or NaN' in refused


def test_the_pipeline_adds_each_stages_note_to_the_status_and_keeps_the_rest(krpm4, settings):
    class Halve:  # a stage made for this test: what a new stage needs is these two calls
        def __call__(self, state, rates):
            return Step(rates / 2, 'halved')

        def reset(self):
            pass

    pipeline = Pipeline([Halve(), AccelerationLimit(), RateGuard()], shaper_for(krpm4, VELOCITY),
                        ReachGuard(krpm4))
    out, refused = through(pipeline, settings, 0.0, output([1.0, 0.0, 0.0, 0.0], 'velocity scaled'))
    np.testing.assert_allclose(out.rates, [0.1, 0.0, 0.0, 0.0])
    assert out.message == 'velocity scaled; halved; rate change limited by acceleration_limits' and refused == ()
    assert out.code == Code.OK and np.all(out.weights == 1.0)


def test_an_output_no_stage_changes_is_passed_on_unchanged(krpm4, settings):
    pipeline = pipeline_for(krpm4, VELOCITY)
    rest = output([0.0] * 4, 'idle')
    out, refused = through(pipeline, settings, 0.0, rest)
    assert out.message == 'idle' and np.all(out.rates == 0.0) and refused == ()
    command, refused = pipeline.command(state(settings, 0.0, q=krpm4.default_positions), out.rates)
    assert command.interface == VELOCITY and np.all(command.values == 0.0) and refused == ()


def test_rrl_nodes_pipeline_is_acceleration_limit_reach_limit_rate_guard_then_the_interfaces_shaper(krpm4):
    pipeline = pipeline_for(krpm4, POSITION)
    assert [type(stage) for stage in pipeline.stages] == [AvoidCollisions, AccelerationLimit, ReachLimit,
                                                          SlowForCollisions, RateGuard]
    assert pipeline.shaper.interface == POSITION and isinstance(pipeline.guard, ReachGuard)
