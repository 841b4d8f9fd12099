"""acceleration_limits: the commanded rates change no faster than the limits, with the hand's direction kept;
stops ramp down within them (a lost arm stops at once); a twist into a reach limit does not chatter.

A kinematic arm integrates the Controller's commands each period, as mock_arm_node does (the reach
limits are hard stops).  ruckig, the library MoveIt Servo limits jerk with, is the reference for the
ramp and for the stopping distance.
"""

import numpy as np
import pytest
from ruckig import ControlInterface, InputParameter, Result, Ruckig, Synchronization, Trajectory

from krpm_ros.core.controller import Controller
from krpm_ros.core.kinematics import forward_kinematics, hand_errors, jacobian
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.servo import limit_rate_change
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import time_waypoints
from krpm_ros.core.weighting import ALGORITHMS

RATE = RRL_NODE['rate'].default
PERIOD = 1.0 / RATE
SPIN = np.array([0.0, 0.0, 5.0])  # planar task (dX, dZ, dP): the hand turns, the joints at their velocity limits
INTO_LIMIT = np.array([-0.06, 0.29, 1.0])  # takes joint 4 to its reach limit and holds it there for seconds
CHATTER_LIMIT = 1.0  # sign changes per second of a joint's rate near its reach limit


def ruckig_profile(previous, desired, limits):
    """ruckig's time-optimal change of the rates from `previous` to `desired`: velocity interface, phase
    synchronised (one straight line in rate space), acceleration-limited (no jerk limit)."""
    n = len(previous)
    inp = InputParameter(n)
    inp.control_interface, inp.synchronization = ControlInterface.Velocity, Synchronization.Phase
    inp.current_velocity, inp.target_velocity = list(previous), list(desired)
    inp.max_velocity, inp.max_jerk, inp.max_acceleration = [np.inf] * n, [np.inf] * n, list(limits)
    trajectory = Trajectory(n)
    assert Ruckig(n).calculate(inp, trajectory) == Result.Working
    return trajectory


class Clock:
    """The node's clock and the monotonic one, moved by hand."""

    t = 1000.0

    def __call__(self):
        return self.t


class KinematicArm:
    """A Controller and an arm that integrates its commands each period, stopping at the reach limits."""

    def __init__(self, arm, **parameters):
        self.arm, self.clock = arm, Clock()
        self.controller = Controller(arm, {**defaults(RRL_NODE, arm), **parameters}, self.clock, self.clock)
        self.limits = self.controller.servo.settings.acceleration_limits
        self.q = arm.default_positions.copy()
        self.rates, self.positions, self.codes = [np.zeros(arm.n)], [self.q.copy()], []

    def run(self, seconds, twist=None, joint_states=True):
        """`seconds` of periods, streaming `twist` (None: no command) and joint_states (False: the arm is lost)."""
        for _ in range(round(seconds * RATE)):
            if joint_states:
                self.controller.joint_state(self.q, None, 0.0)
            if twist is not None:
                self.controller.twist(twist, None)
            out = self.controller.tick(self.clock())
            self.q = np.clip(self.q + out.rates * PERIOD, self.arm.lower, self.arm.upper)
            self.clock.t += PERIOD
            self.rates.append(out.rates.copy())
            self.positions.append(self.q.copy())
            self.codes.append(out.code)
        return self

    def steps(self):
        """(ticks, n) |change of each rate| / (limit * period): above 1 is a step over the limit."""
        return np.abs(np.diff(self.rates, axis=0)) / (self.limits * PERIOD)


def test_the_rate_change_is_ruckigs_first_period_with_the_direction_kept():
    rng = np.random.default_rng(7)
    for _ in range(200):
        previous, desired = rng.uniform(-2, 2, (2, 5))
        limits, dt = rng.uniform(0.5, 20, 5), rng.uniform(1e-4, 0.05)
        rates, share = limit_rate_change(previous, desired, limits, dt)
        np.testing.assert_allclose(rates, ruckig_profile(previous, desired, limits).at_time(dt)[1],
                                   rtol=1e-9, atol=1e-12)
        assert np.all(np.abs(rates - previous) <= limits * dt * (1 + 1e-12))
        np.testing.assert_allclose(rates - previous, share * (desired - previous), atol=1e-12)  # one factor


def test_no_command_step_exceeds_the_limits_and_the_hand_keeps_its_direction(krpm4):
    sim = KinematicArm(krpm4, max_angular_speed=5.0)
    sim.run(0.3, SPIN)
    ramp = np.array(sim.rates[1:6])  # from rest: the rates grow along the unlimited ones
    q = np.array(sim.positions[:5])
    hand = np.array([jacobian(krpm4, qk) @ w for qk, w in zip(q, ramp)])
    cosine = hand @ SPIN / np.linalg.norm(hand, axis=1)
    assert sim.steps()[:5].max() == pytest.approx(1.0)  # the start was limited ...
    assert cosine.min() > 1 - 1e-6, cosine  # ... and the hand turned, not moved
    sim.run(0.5, -SPIN).run(0.5)  # reversed, then the stream stops: STALE_COMMAND ramps down
    assert Code.STALE_COMMAND not in sim.codes and not sim.rates[-1].any()
    steps = sim.steps()
    print(f'largest step / (acceleration limit * period): {steps.max():.6f}')
    assert steps.max() <= 1 + 1e-9


def test_a_move_to_execution_keeps_the_limits_and_reaches_its_target(krpm4):
    sim = KinematicArm(krpm4, trajectory_speed_scale=1.0)
    goal = sim.q + np.radians([40.0, -30.0, 20.0, 10.0])
    path = time_waypoints(np.linspace(sim.q, goal, 20), krpm4.velocity_limits, 1.0)
    ended = []
    sim.controller.joint_state(sim.q, None, 0.0)
    sim.controller.execute(path, forward_kinematics(krpm4, goal), lambda: ended.append(sim.clock()))
    sim.run(path.duration + 2.0)
    assert ended and sim.steps().max() <= 1 + 1e-9 and not sim.rates[-1].any()
    assert max(hand_errors(krpm4, forward_kinematics(krpm4, sim.q), forward_kinematics(krpm4, goal))) <= 1e-6


@pytest.mark.parametrize('how', ['stale command', '~/stop'])
def test_a_halt_from_full_speed_ends_within_the_stopping_distance_of_the_limits(krpm4, how):
    sim = KinematicArm(krpm4, max_angular_speed=5.0).run(1.0, SPIN)
    assert np.abs(sim.rates[-1]).max() == pytest.approx(krpm4.velocity_limits.max())  # full speed
    if how == '~/stop':
        sim.controller.stop()
    else:
        while sim.controller.stopped is None:  # the command still drives the arm until it goes stale
            sim.run(PERIOD)
        assert Code.STALE_COMMAND == sim.controller.status().code
    last = len(sim.rates) - (1 if how == '~/stop' else 2)  # the last command before the halt
    w0, q0 = sim.rates[last], sim.positions[last]
    sim.run(1.0)
    stopped = next(k for k in range(last + 1, len(sim.rates)) if not sim.rates[k].any())
    profile = ruckig_profile(w0, np.zeros(krpm4.n), sim.limits)
    predicted = np.abs(profile.at_time(profile.duration)[0])  # ruckig's stopping distance, per joint
    travelled = np.abs(sim.q - q0)
    print(f'{how}: stopped in {(stopped - last) * PERIOD:.3f} s (ruckig {profile.duration:.3f} s); '
          f'travelled {np.degrees(travelled).round(3)} deg, predicted {np.degrees(predicted).round(3)} deg')
    assert np.abs(w0).max() > 0.9 * krpm4.velocity_limits.max()
    assert (stopped - last) * PERIOD <= profile.duration + PERIOD + 1e-9
    # Each command is held for a period and the first is already slower than w0: the discrete ramp stops
    # up to half a period's travel short of the continuous one (an instant stop would travel nothing).
    assert np.all(travelled <= predicted + 1e-12)
    assert np.all(travelled >= predicted - np.abs(w0) * PERIOD / 2 - 1e-12)


def test_a_lost_arm_stops_at_once(krpm4):
    sim = KinematicArm(krpm4, max_angular_speed=5.0).run(1.0, SPIN)
    sim.run(RRL_NODE['joint_state_timeout'].default + 2 * PERIOD, SPIN, joint_states=False)
    first = sim.codes.index(Code.STALE_JOINT_STATE)
    assert np.abs(sim.rates[first]).max() > 1.0 and not sim.rates[first + 1].any()  # full speed, then zero


@pytest.mark.parametrize('algorithm', ALGORITHMS)
def test_a_twist_into_a_reach_limit_does_not_chatter(krpm4, algorithm):
    sim = KinematicArm(krpm4, algorithm=algorithm).run(8.0, INTO_LIMIT)
    q, rates = np.array(sim.positions), np.array(sim.rates)
    near = np.minimum(q - krpm4.lower, krpm4.upper - q) < RRL_NODE['tolerance'].default
    flips = ((np.sign(rates[1:]) * np.sign(rates[:-1]) < 0) & near[1:]).sum(axis=0)
    seconds = near.sum(axis=0) * PERIOD
    per_second = flips / np.maximum(seconds, PERIOD)
    print(f'{algorithm}: near a limit for {seconds.round(2)} s; sign changes of the rates there {flips}, '
          f'{per_second.round(2)} per s')
    assert seconds.max() > 1.0  # the twist did press a joint against its limit
    assert per_second.max() <= CHATTER_LIMIT and sim.steps().max() <= 1 + 1e-9


def test_a_plan_is_timed_to_start_and_stop_at_rest_within_the_acceleration_limits(krpm4):
    # the straight line of Figure 5 (s = 80) timed at half the velocity limits, as rrl_node times a move_to
    q = np.linspace(krpm4.default_positions, krpm4.default_positions + np.radians([40.0, -30.0, 60.0, -20.0]), 81)
    limits = krpm4.acceleration_limits
    flat = time_waypoints(q, krpm4.velocity_limits, 0.5)
    path = time_waypoints(q, krpm4.velocity_limits, 0.5, acceleration_limits=limits)
    # The reference is linear between waypoints: segment j's rates are constant, and from one segment to
    # the next they change by at most a_i times the time between the segments' middles (from rest: half
    # the first segment).
    dt = np.diff(path.times)
    rates = np.diff(q, axis=0) / dt[:, None]
    change = np.abs(np.diff(np.vstack([np.zeros(krpm4.n), rates, np.zeros(krpm4.n)]), axis=0))
    between = np.concatenate([[dt[0] / 2], (dt[1:] + dt[:-1]) / 2, [dt[-1] / 2]])
    acceleration = change / between[:, None]
    assert (acceleration <= limits * (1 + 1e-9)).all(), acceleration.max(axis=0)
    assert acceleration.max() > 0.99 * limits.min()  # the limit is used, not undershot
    velocity_only = np.abs(np.diff(q, axis=0)[0]) / np.diff(flat.times)[0] / (flat.times[1] / 2)
    assert velocity_only.max() > 5 * limits.max()  # the velocity-only timing: a step to half speed
    # tau(t) is ruckig's time-optimal one-axis profile: from rest to rest over the velocity-timed
    # duration, speed up to 1, acceleration alpha = min_i a_i / max |dq_i/dtau|
    peak = (np.abs(np.diff(q, axis=0)) / np.diff(flat.times)[:, None]).max(axis=0)
    inp = InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [flat.duration]
    inp.current_velocity, inp.target_velocity = [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [1.0], [np.min(limits / peak)], [np.inf]
    profile = Trajectory(1)
    assert Ruckig(1).calculate(inp, profile) == Result.Working
    assert path.duration == pytest.approx(profile.duration, rel=1e-9)
    for k in (5, 20, 40, 60, 75):  # each waypoint is where ruckig's tau reaches its velocity-timed time
        assert profile.at_time(path.times[k])[0][0] == pytest.approx(flat.times[k], rel=1e-9, abs=1e-12)
    np.testing.assert_array_equal(path.positions, q)  # the same waypoints


@pytest.mark.parametrize('algorithm', ALGORITHMS)
def test_a_singular_stop_ramps_down_within_the_limits_and_stays_stopped(krpm4, algorithm):
    # README: a singular stop ramps down to zero within the limits, as ~/stop does (only a lost arm stops at once).
    # At full speed, singular_condition set to a tenth of the arm's condition (as `ros2 param set` would, 10 at
    # the least): SINGULAR, and every period after it too (the graded weights read the joints' directions:
    # forgotten, they gave another A, a condition under the threshold, and the arm went on every other period)
    sim = KinematicArm(krpm4, max_angular_speed=5.0, algorithm=algorithm).run(1.0, SPIN)
    w0 = sim.rates[-1]
    assert np.abs(w0).max() == pytest.approx(krpm4.velocity_limits.max())
    threshold = max(RRL_NODE['singular_condition'].range[0], sim.controller.last.condition / 10)
    assert sim.controller.last.condition > 5 * threshold
    sim.controller.configure({**sim.controller.parameters, 'singular_condition': threshold})
    last = len(sim.rates) - 1
    sim.run(1.0, SPIN)
    assert set(sim.codes[last:]) == {Code.SINGULAR}
    stopped = next(k for k in range(last + 1, len(sim.rates)) if not sim.rates[k].any())
    duration = ruckig_profile(w0, np.zeros(krpm4.n), sim.limits).duration
    print(f'{algorithm}: stopped in {(stopped - last) * PERIOD:.3f} s (ruckig {duration:.3f} s)')
    assert sim.steps().max() <= 1 + 1e-9 and (stopped - last) * PERIOD <= duration + PERIOD + 1e-9
    assert stopped - last > 3  # ramped over periods, not stopped at once
