"""Jerk limits (rrl_node's jerk_limits, core/jerk.py): servo commands and their stops change acceleration at
most at the jerk limit, with the hand's direction kept, and a plan is timed within a stated share of
ruckig's time-optimal one.  ruckig is the runtime here and the judge: the judge's numbers are computed
from the commands (second differences), and its own offline profile for the plan."""

import numpy as np
import pytest
from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

from krpm_ros.core import jerk as jerk_module
from krpm_ros.core.controller import Controller
from krpm_ros.core.goal_move import joint_move
from krpm_ros.core.jerk import JerkLimitedRates
from krpm_ros.core.kinematics import forward_kinematics, planar_pose, task_vector
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import time_waypoints

JERK = 40.0  # rad/s^3: the paper's arm reaches its acceleration limit (15.7 rad/s^2) in 0.4 s
TARGET = planar_pose(3.0, 0.0, 0.0)  # Figure 4's


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def twist_and_stop(arm, q, v, seconds, lateness=0.0, **parameters):
    """A controller streaming the twist v for `seconds` and then none (it times out and the arm stops), the
    arm going where it is commanded, each tick up to `lateness` periods late or early; the commanded rates
    (ticks, n), their joint angles and times."""
    clock, rng = Clock(), np.random.default_rng(0)
    values = {**defaults(RRL_NODE, arm), **parameters}
    controller = Controller(arm, values, clock, clock)
    period = 1.0 / values['rate']
    q, rates, angles, times, start = q.copy(), [], [], [], clock.t
    while clock.t < start + seconds + 2.0:
        controller.joint_state(q.copy(), None, 0.0)
        if clock.t < start + seconds:
            assert controller.twist(v, None) is None
        tick = controller.next_command(clock.t)
        rates.append(np.asarray(tick.rates, dtype=float))
        angles.append(q.copy())
        times.append(clock.t)
        dt = period * (1.0 + lateness * rng.uniform(-1.0, 1.0))
        q = q + rates[-1] * dt
        clock.t += dt
    return np.array(rates), np.array(angles), np.array(times)


def derivatives(rates, times):
    """The acceleration and jerk of the commanded rates, by divided differences at their times (each
    command holds until the next: the arm sees the rates change at these times)."""
    rates, times = np.vstack([np.zeros(rates.shape[1]), rates]), np.r_[times[0] - (times[1] - times[0]), times]
    acceleration = np.diff(rates, axis=0) / np.diff(times)[:, None]
    middle = (times[1:] + times[:-1]) / 2.0
    return acceleration, np.diff(acceleration, axis=0) / np.diff(middle)[:, None]


@pytest.mark.parametrize('lateness', [0.0, 0.3])
def test_a_twist_and_its_stop_keep_the_jerk_limit_and_the_line(krpm4, lateness):
    # With ticks up to 30% late or early too: the profile runs in time, so a late tick steps further along it
    q = np.radians([90.0, 0.0, -90.0, 0.0])
    v = np.array([0.4, 0.0, 0.0])
    jerked, angles, times = twist_and_stop(krpm4, q, v, 1.0, lateness, jerk_limits=[JERK] * 4)
    plain, _, plain_times = twist_and_stop(krpm4, q, v, 1.0, lateness)
    acceleration, jerk = derivatives(jerked, times)
    _, plain_jerk = derivatives(plain, plain_times)
    print(f'largest jerk {np.abs(jerk).max():.1f} rad/s^3 (limit {JERK}; {np.abs(plain_jerk).max():.0f} without), '
          f'acceleration {np.abs(acceleration).max():.2f} rad/s^2 (limit {krpm4.acceleration_limits.max():.2f})')
    assert np.abs(jerk).max() <= JERK * (1 + 1e-6)
    assert np.abs(acceleration).max() <= krpm4.acceleration_limits.max() * (1 + 1e-6)
    assert np.abs(plain_jerk).max() > 10 * JERK  # the test tests something: without the limit the jerk is far above
    assert np.abs(jerked[-1]).max() == 0.0 and np.abs(jerked).max() > 0.1  # it moved, and it stopped
    # The hand stays near its line while the rates ramp up and down (phase-synchronized where the joints'
    # accelerations allow, else time-synchronized); the profile restarted from each period's average
    # acceleration would leave it by about 19 mm
    hand = np.array([task_vector(krpm4, forward_kinematics(krpm4, a)) for a in angles])
    off, turned = np.abs(hand[:, 1] - hand[0, 1]).max(), np.abs(hand[:, 2] - hand[0, 2]).max()
    print(f'{hand[-1, 0] - hand[0, 0]:.3f} m along x, {off * 1e3:.2f} mm off the line, '
          f'turned {np.degrees(turned):.3f} deg')
    assert off < 4e-3 and turned < np.radians(0.1)


def test_a_profile_ruckig_refuses_falls_back_to_the_acceleration_limit(krpm4, monkeypatch):
    # ruckig raises on what it cannot meet (a zero jerk limit here); the tick then takes the acceleration-only
    # step from the last rates, never a stale profile's nor the rates wanted at once
    assert JerkLimitedRates(1).next(np.zeros(1), np.zeros(1), np.ones(1), np.array([10.0]), np.zeros(1), 0.01) is None
    monkeypatch.setattr(jerk_module, 'calculated', lambda *args: False)
    q, v = np.radians([90.0, 0.0, -90.0, 0.0]), np.array([0.4, 0.0, 0.0])
    refused, _, _ = twist_and_stop(krpm4, q, v, 1.0, jerk_limits=[JERK] * 4)
    plain, _, _ = twist_and_stop(krpm4, q, v, 1.0)
    np.testing.assert_allclose(refused, plain, atol=1e-12)  # ramped as without jerk limits
    assert np.abs(plain).max() > 0.1


def test_a_joint_goal_is_timed_as_ruckigs_time_optimal_move(panda):
    jerks = np.full(panda.n, 50.0)
    q0 = panda.default_positions
    goal = q0 + np.array([0.5, -0.3, 0.4, 0.6, -0.5, 0.3, 0.8])
    scale = 0.5
    path = time_waypoints(joint_move(panda, q0, goal, 20).positions, panda.velocity_limits, scale,
                          acceleration_limits=panda.acceleration_limits, jerk_limits=jerks)
    inp, optimal = InputParameter(panda.n), Trajectory(panda.n)
    inp.current_position, inp.target_position = q0.tolist(), goal.tolist()
    inp.max_velocity = (scale * panda.velocity_limits).tolist()
    inp.max_acceleration, inp.max_jerk = panda.acceleration_limits.tolist(), jerks.tolist()
    inp.synchronization = Synchronization.Phase  # a straight line in joint space, as ours
    assert Ruckig(panda.n).calculate(inp, optimal) == Result.Working
    print(f'timed {path.duration:.4f} s, ruckig time-optimal {optimal.duration:.4f} s')
    assert path.duration == pytest.approx(optimal.duration, rel=1e-4)  # README: within 0.01%
    # ...and the plan's own samples keep the limits: at most the jerk between its (linear) waypoints
    rates = np.diff(path.positions, axis=0) / np.diff(path.times)[:, None]
    assert np.all(np.abs(rates) <= scale * panda.velocity_limits * (1 + 1e-6))


def test_a_bad_jerk_limit_is_refused_in_words(krpm4):
    clock = Clock()
    controller = Controller(krpm4, defaults(RRL_NODE, krpm4), clock, clock)
    with pytest.raises(ValueError, match=r'jerk_limits must be 4 numbers \(.inf: no limit\) > 0'):
        controller.settings_for({**controller.parameters, 'jerk_limits': [10.0, 0.0, 10.0, 10.0]})


@pytest.mark.parametrize('delay', [0, 2])
def test_a_plan_executed_at_full_speed_with_jerk_limits_arrives_within_them(krpm4, delay):
    """Figure 4's move, timed at the whole velocity limits: the plan's joint path bends faster than a jerk
    limit lets the rates follow, so the arm falls behind; a tracking gain around a jerk-limited filter then
    circles the target until the deadline.  Tracked by its reference state instead, the arm arrives, the
    joint_states `delay` ticks old as a loaded machine delivers them."""
    clock = Clock()
    values = {**defaults(RRL_NODE, krpm4), 'trajectory_speed_scale': 1.0, 'fallback': 'none',
              'jerk_limits': [JERK] * 4}
    controller = Controller(krpm4, values, clock, clock)
    q = np.radians([90.0, 0.0, -90.0, 0.0])
    controller.joint_state(q.copy(), None, 0.0)
    result, code, message = controller.plan(TARGET, None, 80)
    assert result is not None, message
    path, ended = controller.timed(result), []
    execution = controller.execute(path, TARGET, lambda: ended.append(clock.t))
    measured, rates, times = [q.copy()] * (delay + 1), [], []
    period = 1.0 / values['rate']
    while not ended and clock.t < 1000.0 + path.duration + values['execution_timeout'] + 1.0:
        controller.joint_state(measured[-1 - delay].copy(), None, 0.0)
        rates.append(np.asarray(controller.next_command(clock.t).rates, dtype=float))
        times.append(clock.t)
        q = q + rates[-1] * period
        measured.append(q.copy())
        clock.t += period
    acceleration, jerk = derivatives(np.array(rates), np.array(times))
    print(f'plan {path.duration:.2f} s; {execution.message}; largest jerk {np.abs(jerk).max():.1f} rad/s^3 '
          f'(limit {JERK}), acceleration {np.abs(acceleration).max():.2f} rad/s^2')
    assert execution.code == Code.OK, execution.message
    assert ended[0] - 1000.0 < path.duration + 1.5  # settled soon after the plan's end (5 s allowed)
    assert np.abs(jerk).max() <= JERK * (1 + 1e-6)
    assert np.abs(acceleration).max() <= krpm4.acceleration_limits.max() * (1 + 1e-6)
