"""StopSignal, how Ctrl-C and SIGTERM end bag_record and bag_play with a complete bag: a signal handled at
any point of a wait stops it, and never deadlocks the loop that waits."""

import os
import signal
import sys
import threading

import ros_support  # noqa: F401 (sets the ROS environment before krpm_ros.bag_ros imports rclpy)

from krpm_ros.bag_ros.ros import StopSignal


def wait_with_the_handler_run_at(event_index, stop):
    """stop.wait(0.3) in a thread, with the SIGINT handler run at the `event_index`-th profiler event inside
    it, as Python may run a handler between any two bytecodes.

    Returns:
        What the wait returned, and how many events it had.
    """
    outcome = []

    def hook(frame, event, arg):
        hook.events += 1
        if hook.events == event_index:
            stop._handle(signal.SIGINT, frame)
    hook.events = 0

    def waiter():
        sys.setprofile(hook)
        try:
            outcome.append(stop.wait(0.3))
        finally:
            sys.setprofile(None)
    thread = threading.Thread(target=waiter, daemon=True)
    thread.start()
    thread.join(10.0)
    assert not thread.is_alive(), f'wait() deadlocked with the handler run at its event {event_index}'
    return outcome[0], hook.events


def test_a_signal_handled_anywhere_inside_a_wait_ends_it_at_once():
    returned_at_once = []
    index, count = 1, 1
    while index <= count:
        with StopSignal() as stop:
            returned, count = wait_with_the_handler_run_at(index, stop)
            # Run after the wait's last look, the handler leaves the stop set for the next one.
            assert stop.wait(0) and stop.signal_name == 'SIGINT', index
        returned_at_once.append(returned)
        index += 1
    assert returned_at_once[0], 'a signal handled as the wait began did not end it'


def test_a_real_sigint_sets_it_for_every_waiter_and_it_stays_set():
    before = signal.getsignal(signal.SIGINT)  # Python's default, or SIG_IGN in a background job
    with StopSignal() as stop:
        assert not stop.wait(0.01)
        waiters = [threading.Thread(target=lambda: results.append(stop.wait(10))) for _ in range(3)]
        results = []
        for thread in waiters:
            thread.start()
        os.kill(os.getpid(), signal.SIGINT)  # the handler replaces KeyboardInterrupt inside the block
        for thread in waiters:
            thread.join(10)
        assert results == [True] * 3 and stop.wait(0) and stop.signal_name == 'SIGINT'
        for _ in range(100_000 // 512):
            stop.set()  # never blocks, however often it is set
    assert signal.getsignal(signal.SIGINT) is before  # put back as it was


def test_sigterm_stops_it_too_and_is_named():
    with StopSignal() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.wait(10) and stop.signal_name == 'SIGTERM'
