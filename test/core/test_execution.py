"""A move_to execution's end, decided without processes or a controller (core/execution.py)."""

import numpy as np
import pytest

from krpm_ros.core.execution import RESULT_GRACE, ExecutionSlot, controller_end
from krpm_ros.core.status import Code
from krpm_ros.core.trajectory import TimedPath

PATH = TimedPath(np.array([[0.0, 0.0], [1.0, 0.5]]), np.array([0.0, 2.0]))  # 2 s
TOLERANCES = (1e-3, 1e-3)


def started(slot, ended):
    return slot.start(PATH, None, 100.0, 1.0, lambda: ended.append(1))  # deadline 103 s


def test_an_execution_goes_on_for_its_plans_duration_then_ends_ok_within_the_tolerances():
    ex = started(ExecutionSlot(), [])
    assert ex.ending(101.9, (1.0, 1.0), TOLERANCES) is None  # the plan's time is not up: whatever the errors
    assert ex.ending(102.0, (2e-3, 0.0), TOLERANCES) is None  # up, not there, before the deadline: it settles
    assert ex.ending(102.5, (1e-3, 1e-3), TOLERANCES) == (Code.OK, 'reached the target in 2.500 s')


def test_an_execution_not_at_its_target_by_the_deadline_fails_saying_the_errors():
    ex = started(ExecutionSlot(), [])
    assert ex.ending(103.0, (0.01, 0.0), TOLERANCES) is None  # at the deadline: still on time
    assert ex.ending(103.01, (0.01, 0.002), TOLERANCES) == (
        Code.EXECUTION_FAILED, 'not at the target 3.010 s after the start: errors 0.01 m, 0.002 rad')


def test_the_reference_and_the_share_elapsed_follow_the_plan():
    ex = started(ExecutionSlot(), [])
    q, w, t = ex.reference(101.0)
    np.testing.assert_allclose(q, [0.5, 0.25])
    assert t == 1.0 and ex.elapsed_share(101.0) == 0.5 and ex.elapsed_share(99.0) == 0.0
    assert ex.elapsed_share(105.0) == 1.0


def test_one_execution_at_a_time_and_the_first_end_counts_once():
    slot, ended = ExecutionSlot(), []
    ex = started(slot, ended)
    assert started(slot, []) is None  # BUSY
    other = object()
    assert not slot.finish(Code.ABORTED, 'not this one', other)
    assert slot.finish(Code.ABORTED, 'stopped', ex)
    assert not slot.finish(Code.OK, 'too late', ex)
    assert ended == [1] and (ex.code, ex.message) == (Code.ABORTED, 'stopped') and slot.current is None
    assert started(slot, []) is not None


def test_an_execution_within_the_tolerances_but_still_moving_has_not_arrived():
    """joint_trajectory_controller's goal check: at the target and stopped (stopped_velocity_tolerance)."""
    ex = started(ExecutionSlot(), [])
    assert ex.ending(102.5, (1e-4, 0.0), TOLERANCES, 0.05, 0.01) is None  # crossing the target at 0.05 rad/s
    assert ex.ending(102.6, (1e-3, 1e-3), TOLERANCES, 0.01, 0.01) == (Code.OK, 'reached the target in 2.600 s')
    assert ex.ending(103.01, (1e-4, 0.0), TOLERANCES, 0.05, 0.01) == (
        Code.EXECUTION_FAILED, 'not at the target 3.010 s after the start: errors 0.0001 m, 0 rad, still moving at '
        '0.05 rad/s')


def test_a_plan_executed_by_a_trajectory_controller_ends_with_its_answer_or_fails_without_one():
    slot = ExecutionSlot()
    ex = slot.start(PATH, None, 100.0, 1.0, lambda: None, by_controller=True)
    assert ex.ending(102.5, (0.0, 0.0), TOLERANCES) is None  # there, but the controller decides
    assert RESULT_GRACE == 1.0  # the README's "1 s past execution_timeout"
    assert ex.ending(103.0 + RESULT_GRACE, (0.0, 0.0), TOLERANCES) is None
    code, message = ex.ending(103.01 + RESULT_GRACE, (0.0, 0.0), TOLERANCES)
    assert (code, message) == (Code.EXECUTION_FAILED,
                               'no result from the trajectory controller 4.010 s after the start')


@pytest.mark.parametrize('answer, code, words', [
    ((True, 'SUCCEEDED', 'SUCCESSFUL', 'Goal successfully reached!'), Code.OK,
     'the trajectory controller reached the end of the plan (Goal successfully reached!)'),
    ((False, '', '', ''), Code.EXECUTION_FAILED, 'the trajectory controller rejected the plan (its log says why)'),
    ((True, 'ABORTED', 'GOAL_TOLERANCE_VIOLATED', 'Aborted due to goal_time_tolerance exceeding by 1.000000 seconds'),
     Code.EXECUTION_FAILED, 'the trajectory controller aborted the plan: GOAL_TOLERANCE_VIOLATED, Aborted due to '
     'goal_time_tolerance exceeding by 1.000000 seconds'),
    ((True, 'CANCELED', 'SUCCESSFUL', ''), Code.EXECUTION_FAILED,  # canceled by someone else: not reached
     'the trajectory controller canceled the plan: SUCCESSFUL, no reason given'),
])
def test_the_trajectory_controllers_answer_is_the_move_tos_end(answer, code, words):
    assert controller_end(*answer) == (code, words)
