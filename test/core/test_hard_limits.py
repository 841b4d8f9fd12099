"""Hard reach limits on every path: no command moves a joint past its limit, a joint brakes within its
acceleration limit to stop on it, and the others go on with the task (core/hard_limits.py, core/rrl.py
bounded_rrl_kernel, core/pipeline.py ReachLimit).

The arm is driven as mock_arm_node drives it (each command integrated for a period, hard stops on the
limits), so a command that pushes a joint sitting on its limit further out is visible as such."""

import numpy as np
import pytest

from krpm_ros.core.controller import Controller
from krpm_ros.core.hard_limits import brake_to_reach, braking_bounds
from krpm_ros.core.joint_commands import POSITION, TRAJECTORY
from krpm_ros.core.kinematics import forward_kinematics, jacobian, task_error
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.rrl import bounded_rrl_kernel
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import TimedPath
from krpm_ros.core.weighting import ALGORITHMS
from krpm_ros.sim.kinematic import hard_stop_step

TURN = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # the hand turned about its own z axis at 1 rad/s


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


class Run:
    """A controller driving an arm that goes where it is commanded and stops on its limits, for `seconds`, from
    joint angles q (default: the arm's)."""

    def __init__(self, arm, command, seconds, lateness=0.0, overrun=1.0, q=None, **parameters):
        self.arm, self.clock = arm, Clock()
        self.parameters = {**defaults(RRL_NODE, arm), **parameters}
        self.controller = Controller(arm, self.parameters, self.clock, self.clock)
        self.period = 1.0 / self.parameters['rate']
        q, velocities = (arm.default_positions if q is None else q).copy(), np.zeros(arm.n)
        rng = np.random.default_rng(0)
        self.angles, self.rates, self.codes, self.messages, self.commands, self.poses = [], [], [], [], [], []
        for _ in range(round(seconds / self.period)):
            self.controller.joint_state(q.copy(), None, 0.0)
            command(self.controller, q)
            tick = self.controller.next_command(self.clock.t)
            self.angles.append(q.copy())
            self.rates.append(tick.rates)
            self.commands.append(tick.command)
            self.codes.append(self.controller.last.code)
            self.messages.append(self.controller.last.message)
            self.poses.append(forward_kinematics(arm, q))
            # The next tick up to `lateness` periods late or early: the arm runs the command that long
            dt = self.period * (1.0 + lateness * rng.uniform(-1.0, 1.0))
            # overrun > 1: a drive that runs ahead of its commands
            hard_stop_step(q, q, overrun * np.array(tick.rates, dtype=float), dt, arm.lower, arm.upper, velocities)
            self.clock.t += dt
        self.angles, self.rates = np.array(self.angles), np.array(self.rates)

    def pushes(self):
        """The commands that push a joint sitting on its limit further out, or would take one past it within
        a period."""
        q, w, arm, step = self.angles, self.rates, self.arm, self.rates * self.period
        on = ((q >= arm.upper) & (w > 0.0)) | ((q <= arm.lower) & (w < 0.0))
        past = (q + step > arm.upper + 1e-12) | (q + step < arm.lower - 1e-12)
        return int(np.sum(np.any(on | past, axis=1)))

    def joints_on_limits(self):
        q, arm = self.angles, self.arm
        on = np.any((q >= arm.upper - 1e-6) | (q <= arm.lower + 1e-6), axis=0)
        return {arm.joint_names[i] for i in np.flatnonzero(on)}

    def largest_acceleration_share(self):
        """max over ticks and joints of |w_k - w_k-1| / (acceleration limit * period)."""
        change = np.abs(np.diff(self.rates, axis=0, prepend=0.0))
        return float(np.max(change / (self.arm.acceleration_limits * self.period)))


def turning(controller, q):
    controller.twist(TURN, None, 'panda_link8')


@pytest.mark.parametrize('damping', [0.0, 0.05])
@pytest.mark.parametrize('algorithm', sorted(ALGORITHMS))
def test_a_twist_that_needs_a_joint_past_its_limit_never_pushes_it_there(panda, algorithm, damping):
    run = Run(panda, turning, 10.0, algorithm=algorithm, damping=damping)
    held = [i for i, code in enumerate(run.codes) if code == Code.JOINT_BOUND]
    assert run.pushes() == 0
    if algorithm == 'weighted_least_norm' and damping > 0.0:
        assert not run.joints_on_limits()  # its weights alone keep the arm off them (damped: it slows)
        return
    assert np.all(run.angles >= panda.lower - 1e-12) and np.all(run.angles <= panda.upper + 1e-12)
    assert held, 'no JOINT_BOUND status'
    # ~/status names the joints on their limits
    assert all(name in ' '.join(run.messages[held[-1]:]) for name in run.joints_on_limits())
    # Braking within the acceleration limits (to rounding): the joint stops on its limit, it is not stopped by it
    assert run.largest_acceleration_share() <= 1.0 + 1e-6


@pytest.mark.parametrize('switch', [{'hard_limits': False}, {'check_collisions': False},
                                    {'collision_avoidance': 'slow_down'}, {'command_in_type': 'unitless'},
                                    {'task_axes': 'orientation'}, {'posture_gain': 5.0}, {'manipulability_gain': 5.0},
                                    {'limit_distance_gain': 5.0}, {'jerk_limits': [5000.0] * 7},
                                    {'max_angular_speed': 5.0, 'speed_override': 0.5}],
                         ids=lambda switch: ','.join(switch))
def test_no_other_parameter_turns_the_hard_limits_off(panda, switch):
    # README: always on; there is no parameter to turn it off.  An arm that runs ahead of its commands: the last
    # stage (ReachLimit) must cut too, whatever the switch
    run = Run(panda, turning, 10.0, overrun=1.5, **switch)
    assert run.joints_on_limits(), 'no joint reached a limit: the test tests nothing'
    assert run.pushes() == 0
    assert np.all(run.angles >= panda.lower) and np.all(run.angles <= panda.upper)


def test_the_other_joints_go_on_with_the_twist_while_one_is_held(panda):
    # graded: joint 7 reaches its limit first; the hand keeps turning on the others, and keeps its place
    run = Run(panda, turning, 10.0, algorithm='graded')
    first_held = next(i for i, code in enumerate(run.codes) if code == Code.JOINT_BOUND)
    turned = [np.arctan2(*(a.rotation.T @ b.rotation)[[1, 0], 0]) for a, b in zip(run.poses, run.poses[1:])]
    after = float(np.sum(turned[first_held:]))
    print(f'first joint held at {first_held * run.period:.2f} s, the hand turned {np.sum(turned[:first_held]):.3f} '
          f'rad before and {after:.3f} rad after;', end=' ')
    assert after > 0.1, f'the hand turned only {after:.3f} rad once a joint was held'
    drift = max(np.linalg.norm(p.position - run.poses[0].position) for p in run.poses)
    print(f'the hand left its place by at most {drift * 1000:.1f} mm')
    assert drift < 0.01, f'the hand left its place by {drift:.4f} m (a turn was commanded)'


def one_tick(panda, q, command):
    """The Panda's first tick at q, through the servo's words unchanged (no acceleration ramp from rest), A = I."""
    return Run(panda, command, 1.0 / RRL_NODE['rate'].default, q=q, algorithm='none',
               acceleration_limits=[np.inf] * panda.n)


def test_joint_bound_says_when_the_others_do_all_of_the_command(panda):
    # README: "`panda_joint7 held at the reach limit; the others do all of the command`": the hand turned about
    # its own axis with joint 7 on the limit the turn would pass; the other six turn it alone
    q = panda.default_positions.copy()
    q[6] = panda.upper[6]
    run = one_tick(panda, q, turning)
    assert run.messages == ['panda_joint7 held at the reach limit; the others do all of the command']
    assert run.rates[0, 6] == 0.0
    np.testing.assert_allclose(jacobian(panda, q) @ run.rates[0], [0, 0, 0, 0, 0, -1.0], atol=1e-9)  # tool z down


PULL = np.array([-0.1, 0.0, 0.0, 0.0, 0.0, 0.0])  # m/s, the hand along base -X


def pulled_toward_the_base(controller, q):
    controller.twist(PULL, None)


@pytest.mark.parametrize('gap, words', [(1e-3, 'the others do 41% of the command'),
                                        (0.0, 'stopped: the command needs them')])
def test_joint_bound_says_what_share_of_the_command_the_others_do(panda, gap, words):
    # README: "(or `62% of the command`, or `stopped: the command needs them`)".  The ready pose with the shoulder
    # (joint 2) bent back `gap` above its lower limit, the hand pulled toward the base: joint 2 takes no part in
    # the arm's self-motion here (the null space of J moves joints 1, 3, 5 and 7), so the others cannot make up
    # what it may not do: joint 2 goes at its braking bound, half the gap in a period, and the hand does the
    # share of the pull that this bound is of the rate the pseudo-inverse (A = I) asks of joint 2, along the pull
    q = panda.default_positions.copy()
    q[1] = panda.lower[1] + gap
    J = jacobian(panda, q)
    assert abs(np.linalg.svd(J)[2][-1][1]) < 1e-9
    period = 1.0 / RRL_NODE['rate'].default
    share = 0.5 * gap / period / abs(np.linalg.pinv(J) @ PULL)[1]
    run = one_tick(panda, q, pulled_toward_the_base)
    assert run.messages == [f'panda_joint2 held at the reach limit; {words}']
    assert run.rates[0, 1] == pytest.approx(-0.5 * gap / period)
    np.testing.assert_allclose(J @ run.rates[0], share * PULL, atol=1e-9)


def test_an_arm_that_runs_ahead_of_its_commands_is_never_commanded_past_a_limit(panda):
    # Its joints arrive faster than the braking planned: the last stage (ReachLimit) cuts what would pass
    run = Run(panda, turning, 6.0, overrun=1.5, algorithm='none')
    assert run.joints_on_limits()
    assert run.pushes() == 0
    assert any('braking for the reach limit' in m for m in run.messages)


@pytest.mark.parametrize('interface', [POSITION, TRAJECTORY])
def test_position_and_trajectory_commands_stay_inside_the_limits(panda, interface):
    run = Run(panda, turning, 8.0, algorithm='none', command_interface=interface)
    angles = [c.values if c.interface == POSITION else c.path.positions[-1] for c in run.commands if c is not None]
    assert angles and run.joints_on_limits()
    assert np.all(np.array(angles) >= panda.lower) and np.all(np.array(angles) <= panda.upper)


def test_a_pose_target_beyond_a_limit_is_approached_and_the_limit_kept(panda):
    q = panda.default_positions.copy()
    q[3] = panda.upper[3] + 0.4  # the elbow bent the wrong way
    target = forward_kinematics(panda, q)
    run = Run(panda, lambda controller, _: controller.pose(target, None), 4.0, algorithm='graded')
    errors = [np.linalg.norm(task_error(panda, pose, target)) for pose in run.poses]
    assert run.pushes() == 0 and run.joints_on_limits()
    assert np.all(run.angles >= panda.lower - 1e-12) and np.all(run.angles <= panda.upper + 1e-12)
    assert errors[-1] < 0.8 * errors[0]
    assert run.codes[-1] == Code.JOINT_BOUND
    assert all(name in run.messages[-1] for name in run.joints_on_limits())


@pytest.mark.parametrize('lateness', [0.0, 0.2])
def test_a_jog_into_a_limit_brakes_and_stops_on_it(krpm4, lateness):
    # Late ticks find the joint further on than the last command took it: the braking keeps within the limit
    def jog(controller, q):
        controller.joint_jog(['joint2'], np.array([krpm4.velocity_limits[1]]))
    run = Run(krpm4, jog, 6.0, lateness)
    assert run.pushes() == 0
    assert run.angles[-1, 1] == pytest.approx(krpm4.upper[1], abs=1e-9)
    assert run.largest_acceleration_share() <= 1.0 + 1e-6


def test_an_executed_plan_past_a_limit_stops_on_it(krpm4):
    # A plan is made inside the limits; one that is not (a bad hand-made path) still stops on the limit
    start = krpm4.default_positions
    beyond = start.copy()
    beyond[2] = krpm4.lower[2] - 0.5
    path = TimedPath(np.array([start, beyond]), np.array([0.0, 3.0]))
    ran = []

    def execute(controller, q):
        if not ran:
            ran.append(controller.execute(path, forward_kinematics(krpm4, beyond), lambda: None))
    run = Run(krpm4, execute, 4.0)
    assert ran[0] is not None
    assert run.pushes() == 0
    assert run.angles[:, 2].min() >= krpm4.lower[2] - 1e-12
    assert run.angles[-1, 2] == pytest.approx(krpm4.lower[2], abs=1e-6)
    assert any(m == 'move_to: joint3 held at the reach limit' for m in run.messages)
    assert run.largest_acceleration_share() <= 1.0 + 1e-6  # it brakes: the plan itself would not


def test_the_bounded_law_holds_a_joint_on_its_bound_and_does_the_task_with_the_others():
    rng = np.random.default_rng(1)
    for _ in range(200):
        J, v = rng.normal(size=(6, 7)), rng.normal(size=6)
        weights = rng.uniform(1.0, 10.0, 7)
        free = bounded_rrl_kernel(J, v, weights, 0.0, 1e12, np.full(7, -np.inf), np.full(7, np.inf))[0]
        j = int(np.argmax(np.abs(free)))
        lowest, highest = np.full(7, -np.inf), np.full(7, np.inf)
        bound = 0.5 * free[j]
        (highest if bound > 0 else lowest)[j] = bound
        rates, _, share, held = bounded_rrl_kernel(J, v, weights, 0.0, 1e12, lowest, highest)
        assert share == pytest.approx(1.0)
        assert held[j] and rates[j] == pytest.approx(bound)
        np.testing.assert_allclose(J @ rates, v, atol=1e-9)
        # The least-weighted solution of the others, by numpy: w_F = A_F^-1/2 (J_F A_F^-1/2)^+ (v - J_j w_j)
        others = np.delete(np.arange(7), j)
        scale = 1.0 / np.sqrt(weights[others])
        expected = scale * (np.linalg.pinv(J[:, others] * scale) @ (v - J[:, j] * bound))
        np.testing.assert_allclose(rates[others], expected, atol=1e-9)


def test_with_too_few_joints_left_the_task_is_scaled_and_every_bound_kept():
    J, v = np.array([[1.0, 1.0, 1.0], [0.0, 1.0, 2.0]]), np.array([1.0, 0.0])
    lowest, highest = np.full(3, -10.0), np.array([0.2, 0.1, 10.0])
    rates, _, share, held = bounded_rrl_kernel(J, v, np.ones(3), 0.0, 1e8, lowest, highest)
    assert np.all(rates <= highest + 1e-12) and np.all(rates >= lowest - 1e-12)
    np.testing.assert_allclose(J @ rates, share * v, atol=1e-12)
    assert 0.0 < share < 1.0


def test_braking_bounds_stop_a_joint_on_its_limit_within_its_acceleration():
    lower, upper, accelerations, period = -np.ones(1), np.ones(1), np.full(1, 5.0), 0.01
    q, w = np.array([0.0]), 0.0
    for _ in range(2000):
        lowest, highest = braking_bounds(q, lower, upper, accelerations, period)
        new = min(2.0, w + accelerations[0] * period, highest[0])  # asked 2 rad/s up, ramped
        assert abs(new - w) <= accelerations[0] * period + 1e-9  # the bound never brakes harder
        w, q = new, q + new * period
        assert q[0] <= upper[0] + 1e-12
    assert q[0] == pytest.approx(upper[0], abs=1e-6) and w == pytest.approx(0.0, abs=1e-6)


def test_a_joint_faster_than_its_braking_bound_brakes_onto_it_within_its_acceleration_limit():
    # A late tick or a lagging arm leaves a joint at 1 rad/s where its bound is about 0.5: it brakes by a dt a
    # tick, not onto the bound at once (a step of 0.5 rad/s in one period); the one-period bound (2.5 rad/s
    # here) does not bind
    lower, upper, accelerations, period = -np.ones(1), np.ones(1), np.full(1, 5.0), 0.01
    q, w = np.array([1.0 - 0.025]), np.array([1.0])
    highest = braking_bounds(q, lower, upper, accelerations, period)[1][0]
    assert 0.4 < highest < 0.6
    steps = []
    while w[0] > highest + 1e-12:
        new, changed = brake_to_reach(w.copy(), w, q, lower, upper, accelerations, period, period)
        assert changed
        steps.append(w[0] - new[0])
        w = new
    assert w[0] == pytest.approx(highest) and len(steps) >= 9
    assert max(steps) == pytest.approx(accelerations[0] * period)


def test_a_joint_on_its_limit_gets_no_rate_toward_it_not_even_rounding():
    # A rate of 1e-13 rad/s is rounding anywhere else; on the limit it would push the joint out
    lower, upper, accelerations, period = -np.ones(1), np.ones(1), np.full(1, 5.0), 0.01
    for q, tiny in ((1.0, 1e-13), (-1.0, -1e-13)):
        rate = np.array([tiny])
        braked, changed = brake_to_reach(rate, rate, np.array([q]), lower, upper, accelerations, period, period)
        assert changed and braked[0] == 0.0
        # off the limit the same rate is left as it is
        assert brake_to_reach(rate, rate, np.array([q / 2]), lower, upper, accelerations, period, period)[1] is False
