"""The decisions of rrl_node, made by core.controller.Controller with a hand-driven clock: no processes, no ROS."""

import re
from dataclasses import replace

import numpy as np
import pytest

from krpm_ros.core.controller import Controller, Mode
from krpm_ros.core.inputs import Reading
from krpm_ros.core.joint_commands import POSITION, TRAJECTORY, JointCommand
from krpm_ros.core.kinematics import forward_kinematics, planar_pose
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import TimedPath

T0 = 1000.0  # s, the clocks' start
TWIST = np.array([0.1, 0.0, 0.0])  # m/s along X


class Clock:
    """A clock that moves only when told to: both the node's clock and the monotonic one."""

    def __init__(self):
        self.t = T0

    def __call__(self):
        return self.t


@pytest.fixture
def clock():
    return Clock()


@pytest.fixture
def controller(krpm4, clock):
    # The times below are for a joint_state_timeout of 0.2 s and the other defaults
    return Controller(krpm4, {**defaults(RRL_NODE, krpm4), 'joint_state_timeout': 0.2}, clock, clock)


def fed(controller, clock, dt=0.0):
    """Advance the clock by dt and hand the controller unstamped joint angles (the arm's defaults)."""
    clock.t += dt
    accepted, warning = controller.joint_state(controller.arm.default_positions, None, 0.0)
    assert accepted and warning is None
    return controller


def still_path(q, duration):
    """A timed plan that holds q for `duration`."""
    return TimedPath(np.array([q, q]), np.array([0.0, duration]))


def test_without_joint_states_the_rates_are_zero(controller, clock):
    out = controller.tick(clock())
    assert out.code == Code.NO_JOINT_STATE and controller.mode == Mode.IDLE and not out.rates.any()


def test_unstamped_joint_states_go_stale_after_joint_state_timeout(controller, clock):
    fed(controller, clock)
    assert controller.tick(clock()).code == Code.OK
    clock.t += 0.19
    assert controller.tick(clock()).code == Code.OK
    clock.t += 0.02  # 0.21 s > joint_state_timeout 0.2
    out = controller.tick(clock())
    assert out.code == Code.STALE_JOINT_STATE and not out.rates.any() and 'stale for 0.210 s > 0.2 s' in out.message


@pytest.mark.parametrize('offset, words', [
    (-0.3, 'stamp 0.300 s old > joint_state_timeout 0.2 s'),
    (0.5, 'stamp 0.500 s in the future'),
])
def test_a_stamp_too_old_or_in_the_future_is_refused_with_its_reason(controller, clock, offset, words):
    accepted, warning = controller.joint_state(controller.arm.default_positions, None, T0 + offset)
    assert not accepted and warning.startswith('joint_states ignored: ') and words in warning
    assert controller.q is None and controller.refusals.count == 1


def test_a_stamp_older_than_the_last_is_refused_while_the_last_is_fresh(controller, clock):
    q = controller.arm.default_positions
    assert controller.joint_state(q, None, T0)[0]
    clock.t += 0.1
    accepted, warning = controller.joint_state(q, None, T0 - 0.05)
    assert not accepted and 'out of order' in warning
    clock.t += 0.15  # the last is 0.25 s old: stale, so an older stamp (within the timeout) is taken
    assert controller.joint_state(q, None, clock() - 0.1)[0]


def test_a_backlog_in_the_nodes_queue_never_makes_joint_states_stale(controller, clock):
    """A loop held back on a loaded machine takes its queue at once (rrl_node: 50 deep, oldest first): each
    message fresh when it arrived is taken, however long it waited; the newest is kept."""
    q = controller.arm.default_positions
    wall = 50.0  # the system clock of the middleware's receive times, s
    backlog = [Reading(q + 0.001 * k, None, T0 - 0.3 + 0.006 * k, sent=wall - 0.3 + 0.006 * k,
                       received=wall - 0.3 + 0.006 * k) for k in range(51)]  # arrived as sent, 0.3 s .. 0 s ago
    kept, warnings = controller.joint_states(backlog, taken=wall)
    assert (kept, warnings, controller.refusals.count) == (50, [], 0)
    np.testing.assert_array_equal(controller.q, backlog[-1].q)
    assert controller.tick(clock()).code == Code.OK


def test_without_receive_times_joint_states_are_judged_when_taken(controller, clock):
    q = controller.arm.default_positions
    kept, warnings = controller.joint_states([Reading(q, None, T0 - 0.3), Reading(q, None, T0 - 0.25)], taken=50.0)
    assert kept is None and controller.refusals.count == 2 and 'stamp 0.300 s old >' in warnings[0]


def test_a_message_stale_on_arrival_says_whose_the_delay_is(controller, clock):
    """Stamped 0.3 s before the take: the publisher sent it 0.28 s late, the middleware took 0.01 s, and it waited
    0.01 s in the node's queue (not counted)."""
    q = controller.arm.default_positions
    kept, [warning] = controller.joint_states([Reading(q, None, T0 - 0.3, sent=50.0, received=50.01)], taken=50.02)
    assert kept is None and controller.q is None and controller.refusals.count == 1
    assert 'stamp 0.290 s old > joint_state_timeout 0.2 s when it arrived' in warning
    assert 'the middleware received it 0.010 s after it was sent' in warning


def test_a_bad_message_in_a_backlog_is_counted_and_the_newest_good_one_kept(controller, clock):
    q = controller.arm.default_positions
    batch = [Reading(q, None, T0 - 0.01), Reading(None, 'NaN or infinite position', T0 - 0.005),
             Reading(q + 0.1, None, T0 - 0.02), Reading(q + 0.2, None, T0)]  # the third: out of order
    kept, warnings = controller.joint_states(batch)
    assert kept == 3 and controller.refusals.count == 2
    assert len(warnings) == 1 and 'NaN' in warnings[0]  # the next within 2 s is counted, not said
    assert 'out of order' in controller.refusals.last[1]
    np.testing.assert_array_equal(controller.q, q + 0.2)


def test_an_unreadable_joint_state_is_refused_with_the_readers_reason(controller):
    accepted, warning = controller.joint_state(None, 'missing joints [joint2]', 0.0)
    assert not accepted and warning == 'joint_states ignored: missing joints [joint2]'


def test_a_twist_older_than_command_timeout_stops_the_arm_and_says_why_once_then_idle(controller, clock):
    fed(controller, clock)
    assert controller.twist(TWIST, None) is None
    out = controller.tick(clock())
    assert controller.mode == Mode.TWIST and out.code == Code.OK and np.abs(out.rates).max() > 0
    fed(controller, clock, 0.26)  # the joints fresh, the command 0.26 s old > command_timeout 0.25
    out = controller.tick(clock())
    assert not out.rates.any() and controller.mode == Mode.IDLE and controller.command is None
    report = controller.status()
    assert (report.mode, report.code) == (Mode.IDLE, Code.STALE_COMMAND)
    assert report.message == 'stopped: twist stale for 0.260 s > command_timeout 0.25 s'
    for _ in range(3):  # 27 s later: idle, not a stale command
        fed(controller, clock, 9.0)
        controller.tick(clock())
        report = controller.status()
        assert (report.mode, report.code, report.message) == (Mode.IDLE, Code.OK, 'idle')


def test_a_new_command_before_the_next_status_drops_the_stop_reason(controller, clock):
    fed(controller, clock)
    controller.pose(planar_pose(2.0, -2.0, 0.0), None)
    fed(controller, clock, 0.26)
    controller.tick(clock())
    assert controller.stopped[1].startswith('stopped: pose stale for 0.260 s')
    controller.twist(TWIST, None)
    fed(controller, clock, 0.01)
    controller.tick(clock())
    report = controller.status()
    assert (report.mode, report.code) == (Mode.TWIST, Code.OK)
    controller.stop()  # idle by ~/stop: the old stream's end is not said now
    fed(controller, clock, 0.01)
    controller.tick(clock())
    report = controller.status()
    assert (report.mode, report.code, report.message) == (Mode.IDLE, Code.OK, 'idle')


def test_a_pose_command_out_of_reach_is_refused(controller, clock):
    warning = controller.pose(planar_pose(10.0, 0.0, 0.0), None)
    assert warning.startswith('pose_cmd ignored: ') and controller.command is None
    assert controller.pose(planar_pose(2.0, -2.0, 0.0), None) is None and controller.command.mode == Mode.POSE


def test_warnings_of_a_topic_are_throttled_to_one_per_warn_period(controller, clock):
    texts = []
    for _ in range(5):
        texts.append(controller.twist(None, 'NaN or infinite twist component'))
        clock.t += 0.1
    assert texts[0] == 'twist_cmd ignored: NaN or infinite twist component' and texts[1:] == [None] * 4
    assert controller.pose(None, 'bad frame') is not None  # another topic has a throttle of its own
    clock.t = T0 + 1.99  # README: one warning per topic per 2 s
    assert controller.twist(None, 'again') is None
    clock.t = T0 + 2.0
    assert controller.twist(None, 'again').endswith('(5 more ignored since the last warning)')
    assert controller.refusals.count == 8


def test_status_says_bad_input_for_a_second_after_a_refusal(controller, clock):
    fed(controller, clock)
    controller.twist(None, 'NaN or infinite twist component')
    controller.tick(clock())
    report = controller.status()
    assert report.code == Code.BAD_INPUT and report.bad_messages == 1
    assert report.message == 'twist_cmd ignored: NaN or infinite twist component (1 since start)'
    fed(controller, clock, 0.98)  # the README's "rejected in the last second"
    controller.tick(clock())
    assert controller.status().code == Code.BAD_INPUT
    fed(controller, clock, 0.03)
    controller.tick(clock())
    assert controller.status().code == Code.OK


@pytest.mark.parametrize('tick_rate, code', [(100.0, Code.OK), (91.0, Code.OK), (89.0, Code.SLOW_LOOP),
                                             (80.0, Code.SLOW_LOOP)])
def test_status_says_slow_loop_below_slow_share_of_rate(controller, clock, tick_rate, code):
    # The README's "below 90% of rate over the last second"
    for _ in range(int(tick_rate)):  # a second of ticks at tick_rate; `rate` is 100 Hz
        fed(controller, clock, 1.0 / tick_rate)
        controller.tick(clock())
    report = controller.status()
    assert report.loop_rate == pytest.approx(tick_rate) and report.code == code
    if code == Code.SLOW_LOOP:
        assert '< 90% of rate 100 Hz' in report.message


def test_an_execution_ends_ok_at_its_target(controller, clock):
    fed(controller, clock)
    q = controller.arm.default_positions
    ended = []
    ex = controller.execute(still_path(q, 0.1), forward_kinematics(controller.arm, q), lambda: ended.append(1))
    assert controller.tick(clock()).code == Code.OK and controller.mode == Mode.TRAJECTORY and not ended
    fed(controller, clock, 0.1)
    out = controller.tick(clock())
    assert ended == [1] and ex.code == Code.OK and ex.message == 'reached the target in 0.100 s'
    assert out.message == 'move_to reached the target' and controller.execution is None


def test_an_execution_past_its_deadline_ends_execution_failed(controller, clock):
    fed(controller, clock)
    q, ended = controller.arm.default_positions, []
    ex = controller.execute(still_path(q, 0.1), planar_pose(2.0, -1.9, 0.0), lambda: ended.append(1))
    for _ in range(50):  # 5 s, before the deadline 0.1 s + execution_timeout 5 s: still trying
        fed(controller, clock, 0.1)
        controller.tick(clock())
    assert not ended
    fed(controller, clock, 0.11)
    out = controller.tick(clock())
    assert ended == [1] and ex.code == Code.EXECUTION_FAILED and 'not at the target 5.110 s after' in ex.message
    assert out.code == Code.EXECUTION_FAILED and out.message == 'move_to did not settle at the target'


def test_an_execution_ends_when_the_arm_is_lost(controller, clock):
    fed(controller, clock)
    q, ended = controller.arm.default_positions, []
    ex = controller.execute(still_path(q, 1.0), planar_pose(2.0, -1.9, 0.0), lambda: ended.append(1))
    clock.t += 0.25  # no joint_states for 0.25 s > joint_state_timeout 0.2
    assert controller.tick(clock()).code == Code.STALE_JOINT_STATE
    assert ended == [1] and ex.code == Code.EXECUTION_FAILED and ex.message.startswith('arm lost: joint_states stale')


def test_commands_are_ignored_while_executing_and_a_second_execution_is_busy(controller, clock):
    fed(controller, clock)
    q = controller.arm.default_positions
    controller.execute(still_path(q, 1.0), forward_kinematics(controller.arm, q), lambda: None)
    assert controller.twist(TWIST, None) == 'executing move_to: command ignored (twist; call ~/stop to abort)'
    assert controller.twist(TWIST, None) is None  # throttled
    assert controller.command is None and controller.refusals.count == 0
    assert controller.execute(still_path(q, 1.0), forward_kinematics(controller.arm, q), lambda: None) is None


def test_stop_aborts_an_execution_and_drops_the_command(controller, clock):
    fed(controller, clock)
    controller.twist(TWIST, None)
    assert not controller.stop() and controller.command is None
    q, ended = controller.arm.default_positions, []
    ex = controller.execute(still_path(q, 1.0), forward_kinematics(controller.arm, q), lambda: ended.append(1))
    assert controller.stop() and ended == [1] and ex.code == Code.ABORTED and ex.message == 'stopped by ~/stop'
    assert controller.tick(clock()).message == 'idle'


TARGET = planar_pose(-0.1, -2.0, np.pi / 2)  # Figure 5's


@pytest.mark.parametrize('request_fields, code, words', [
    (dict(steps=0), Code.INVALID_REQUEST, 'steps must be 1..100000'),
    (dict(abig=2e6), Code.INVALID_REQUEST, 'abig must be at most 1e+06, the range of the parameter'),
    (dict(tolerance=4.0), Code.INVALID_REQUEST, 'tolerance must be at most 3.14159'),
    (dict(tolerance=-1.0), Code.INVALID_REQUEST, 'tolerance must be >= 0, 0 for the parameter'),
    (dict(abig=0.5), Code.INVALID_REQUEST, 'abig must be a finite number >= 1'),
    (dict(algorithm='fastest'), Code.INVALID_REQUEST, "unknown weighting algorithm 'fastest'"),
])
def test_a_bad_move_to_request_is_refused_with_its_reason(controller, clock, request_fields, code, words):
    fed(controller, clock)
    result, got, message = controller.plan(TARGET, None, **{'steps': 80, **request_fields})
    assert result is None and got == code and words in message


def test_a_move_to_needs_fresh_joint_states(controller, clock):
    assert controller.plan(TARGET, None, 80)[1] == Code.NO_JOINT_STATE
    fed(controller, clock)
    clock.t += 0.21
    assert controller.plan(TARGET, None, 80)[1:] == (Code.STALE_JOINT_STATE, 'no fresh joint_states to plan from')
    assert controller.plan(None, 'NaN or infinite pose component', 80)[2] == 'target: NaN or infinite pose component'


def test_a_move_to_is_planned_with_the_parameters_weighting(controller, clock):
    fed(controller, clock)
    result, code, message = controller.plan(TARGET, None, 10)
    assert code == Code.OK and result.reached and len(result.positions) >= 11


def test_a_move_to_plan_takes_none_of_the_null_space_objectives(controller, clock):
    # README (Null-space objectives): "move_to plans are the paper's goal move and take none of them"
    fed(controller, clock)
    plain = controller.plan(TARGET, None, 80)[0]
    controller.configure({**controller.parameters, 'posture_gain': 2.0, 'posture': [0.5, 0.5, -0.5, 0.5],
                          'manipulability_gain': 1.0, 'limit_distance_gain': 1.0})
    assert controller.servo.settings.objectives.active
    pulled = controller.plan(TARGET, None, 80)[0]
    assert plain.reached and np.array_equal(pulled.positions, plain.positions)


def test_a_joint_goal_is_planned_in_joint_space_the_joints_not_named_where_they_are(controller, clock):
    fed(controller, clock)
    q = controller.arm.default_positions
    result, code, message = controller.plan(None, 'orientation quaternion of norm 0 is not a rotation', 8,
                                            joint_names=['joint3'], joint_positions=[1.0])
    assert code == Code.OK and message == 'moved to the joint goal in 8 steps in joint space'
    assert result.strategy == 'joint_space' and len(result.positions) == 9
    np.testing.assert_allclose(result.final_positions, [q[0], q[1], 1.0, q[3]])
    np.testing.assert_allclose(result.final_pose.position, forward_kinematics(controller.arm,
                                                                              result.final_positions).position)
    every, _, _ = controller.plan(None, None, 8, joint_positions=[0.1, 0.2, 0.3, 0.4])  # no names: the arm's order
    np.testing.assert_allclose(every.final_positions, [0.1, 0.2, 0.3, 0.4])
    # Timed with the same limits as a hand goal: at rest at both ends, no joint over its share of the limits
    timed = controller.timed(result)
    rates = np.diff(timed.positions, axis=0) / np.diff(timed.times)[:, None]
    share = controller.parameters['trajectory_speed_scale']
    assert np.abs(rates).max() == pytest.approx(share * controller.arm.velocity_limits[2])  # joint 3 at its share


@pytest.mark.parametrize('names, positions, words', [
    (['joint9'], [0.1], "joint goal: unknown joints ['joint9']"),
    (['joint2', 'joint4', 'joint2'], [0.1, 0.2, 0.3], "joint goal: repeated joint names ['joint2']"),
    (['joint1', 'joint2'], [0.1], 'joint goal: 2 names but 1 joint_positions'),
    ([], [0.1, 0.2], 'joint goal: 4 names but 2 joint_positions'),
    (['joint2'], [np.inf], 'joint goal: NaN or infinite joint_positions'),
    (['joint2'], [3.0], 'joint goal: goal [0.0, 3.0, 0.0, 0.0]: joint2 outside the reach limits'),
])
def test_a_bad_joint_goal_is_refused_in_words(controller, clock, names, positions, words):
    fed(controller, clock)
    controller.joint_state(np.zeros(4), None, 0.0)
    result, code, message = controller.plan(None, None, 80, joint_names=names, joint_positions=positions)
    assert result is None and code == Code.INVALID_REQUEST and message.startswith(words), message


def test_parameters_are_checked_before_they_are_taken(controller):
    values = dict(controller.parameters)
    with pytest.raises(ValueError, match='velocity_limits must be 4 finite numbers > 0'):
        controller.settings_for({**values, 'velocity_limits': [1.0, -1.0, 1.0, 1.0]})
    controller.configure({**values, 'algorithm': 'tolerance', 'max_linear_speed': 0.2})
    assert controller.parameters['algorithm'] == 'tolerance'
    assert controller.servo.settings.weighting.name == 'tolerance' and controller.servo.settings.max_linear_speed == 0.2


def test_latency_report_counts_the_ticks_it_kept(controller):
    """p50, p99 and max of received -> published, and of woken -> published, over the commands kept: 1..100 ms
    received -> published (p50 50.5, p99 99.01 by numpy's linear percentile), a tenth of it after waking."""
    assert controller.statistics.latency_report() == 'control loop: no command published'
    for k in range(1, 101):
        controller.statistics.record_latency(0, 900_000 * k, 1_000_000 * k)
    report = controller.statistics.latency_report()
    assert report == ('control loop: 100 commands published from new joint_states; received -> published over the '
                      'last 100: p50 50.500 ms, p99 99.010 ms, max 100.000 ms; of which woken -> published: '
                      'p50 5.050 ms, p99 9.901 ms, max 10.000 ms')


def test_while_paused_nothing_is_published_and_the_status_says_paused(controller, clock):
    fed(controller, clock)
    controller.twist(TWIST, None)
    assert controller.pause(True) == 'paused: publishing nothing' and controller.command is None
    for _ in range(10):  # the joint_states still read: a second of them at 10 Hz
        fed(controller, clock, 0.1)
        assert controller.tick(clock()) is None
    report = controller.status()
    assert (report.mode, report.code) == (Mode.PAUSED, Code.PAUSED) and 'paused' in report.message
    assert controller.pause(True) == 'paused already'
    assert controller.twist(TWIST, None).startswith('paused: command ignored')
    assert controller.command is None and controller.refusals.count == 0


def test_after_resume_only_a_fresh_command_moves_the_arm_from_the_joints_of_then(krpm4, controller, clock):
    fed(controller, clock)
    controller.pause(True)
    controller.twist(TWIST, None)  # ignored while paused: not replayed after the resume
    q = controller.arm.default_positions + 0.2  # another controller moved the arm meanwhile
    controller.joint_state(q, None, 0.0)
    assert controller.pause(False) == 'resumed: a fresh command moves the arm'
    out = controller.tick(clock())
    assert out is not None and not out.rates.any() and out.message == 'idle'
    controller.twist(TWIST, None)
    clock.t += 0.01  # a period: within acceleration_limits, as the reference's first tick from rest
    rates = controller.tick(clock()).rates
    reference = Controller(krpm4, defaults(RRL_NODE, krpm4), clock, clock)  # eq. 8 at q, no history
    reference.joint_state(q, None, 0.0)
    reference.twist(TWIST, None)
    np.testing.assert_allclose(rates, reference.tick(clock()).rates, rtol=1e-12, atol=1e-15)


def test_a_pose_while_paused_is_ignored_and_not_servoed_to_after_the_resume(krpm4, clock):
    # README (PAUSED): "twist and pose commands are ignored"; a latched pose, a goal without a stream, would
    # otherwise be servoed to once resumed
    controller = fed(Controller(krpm4, {**defaults(RRL_NODE, krpm4), 'latch_pose': True}, clock, clock), clock)
    controller.pause(True)
    assert controller.pose(TARGET, None) == 'paused: command ignored (call ~/pause with data false to resume)'
    assert controller.command is None and controller.refusals.count == 0
    controller.pause(False)
    for _ in range(10):
        out = fed(controller, clock, 0.01).tick(clock())
        assert not out.rates.any() and out.message == 'idle'


def test_a_move_to_while_paused_is_refused_with_paused(controller, clock):
    fed(controller, clock)
    controller.pause(True)
    result, code, message = controller.plan(TARGET, None, 80)
    assert result is None and code == Code.PAUSED and message.startswith('paused: move_to refused')
    controller.pause(False)
    assert controller.plan(TARGET, None, 10)[1] == Code.OK


def test_pausing_aborts_an_executing_move_to(controller, clock):
    fed(controller, clock)
    q, ended = controller.arm.default_positions, []
    ex = controller.execute(still_path(q, 1.0), forward_kinematics(controller.arm, q), lambda: ended.append(1))
    controller.pause(True)
    assert ended == [1] and (ex.code, ex.message) == (Code.ABORTED, 'paused') and controller.execution is None
    assert controller.tick(clock()) is None and controller.mode == Mode.PAUSED


def test_on_shutdown_zero_is_commanded_unless_paused(controller):
    np.testing.assert_array_equal(controller.last_command(), np.zeros(4))
    controller.pause(True)
    assert controller.last_command() is None


# --- a tick, whole: shaped for the command interface and checked -----------------------------------
def test_next_command_is_the_ticks_rates_on_the_velocity_interface_read_only(controller, clock):
    fed(controller, clock)
    controller.twist(np.array([0.05, 0.0, 0.0]), None)
    result = controller.next_command(clock())
    assert result.problems == () and np.abs(result.rates).max() > 0.01
    np.testing.assert_array_equal(result.command.values, result.rates)
    with pytest.raises(ValueError):
        result.rates[0] = 1.0  # shared with the thread that publishes it


def test_rates_not_finite_or_over_their_limits_are_replaced_by_zero_and_said(controller, clock, monkeypatch):
    fed(controller, clock)
    controller.configure({**controller.parameters, 'acceleration_limits': [np.inf] * 4})  # the jump not ramped
    control = controller._control
    for bad in (np.nan, 1.01 * controller.arm.velocity_limits[2]):
        def broken(now, paused):
            return replace(control(now, paused), rates=np.array([0.0, 0.0, bad, 0.0]))
        monkeypatch.setattr(controller, '_control', broken)
        result = controller.next_command(clock())
        assert np.all(result.rates == 0.0) and np.all(result.command.values == 0.0)
        assert len(result.problems) == 1 and result.problems[0].startswith('refused to publish rates [')


@pytest.mark.parametrize('interface', ['position', 'trajectory'])
def test_angles_outside_the_reach_limits_or_nan_are_not_sent_and_said(krpm4, clock, interface, monkeypatch):
    controller = fed(Controller(krpm4, {**defaults(RRL_NODE, krpm4), 'command_interface': interface}, clock), clock)
    controller.twist(np.array([0.05, 0.0, 0.0]), None)
    assert controller.next_command(clock()).command is not None  # a servoing command, within the limits
    for bad in (krpm4.upper[0] + 1e-6, np.nan):
        angles = krpm4.default_positions.copy()
        angles[0] = bad
        command = JointCommand(POSITION, angles) if interface == 'position' else JointCommand(
            TRAJECTORY, np.zeros(4), TimedPath(angles[None], np.array([0.01])))
        monkeypatch.setattr(controller.pipeline.shaper, 'shape', lambda *args: command)
        result = controller.next_command(clock())
        assert result.command is None and result.rates is not None
        assert len(result.problems) == 1 and 'outside the reach limits or NaN' in result.problems[0]


def test_a_core_user_setting_speed_override_over_one_is_refused_and_nothing_changes(controller):
    """The node's descriptor refuses 1.5 before the core sees it; a core user gets the table's range too."""
    with pytest.raises(ValueError, match=re.escape('speed_override must be 0..1 (got 1.5)')):
        controller.configure({**controller.parameters, 'speed_override': 1.5})
    assert controller.parameters['speed_override'] == controller.servo.settings.speed_override == 1.0
