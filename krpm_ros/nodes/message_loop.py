"""A loop in its own thread that takes the messages of a few subscriptions itself, off the rclpy executor.

Why: every wake-up of an rclpy executor rebuilds its wait set from all the
node's entities in Python, which costs more CPU than the control step itself
(cProfile of rrl_node at 500 Hz: most of its time went there).  A node's hot
subscriptions therefore go in a LoopGroup, which no executor ever runs, and
one thread waits on a small wait set kept for the whole loop (those
subscriptions and a guard condition to wake it) and takes their messages
with the same calls the executor makes (`handle.take_message`).  A loop on a
fixed schedule (an arm node) has no waking subscription: it sleeps on a lock,
and takes from the subscriptions that have publishers (MessageLoop.polled).  Services,
parameters and the other subscriptions stay in the node's ordinary executor
in the main thread, where signals are handled (krpm_ros.nodes.support.spin).
"""

import gc
import sys
import threading
import traceback
from contextlib import ExitStack

from rclpy.callback_groups import CallbackGroup
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

# The longest a thread holding the GIL keeps it from a waiting loop thread, s (Python's default: 5 ms).
# A move_to plan in the executor thread is a long stretch of Python; the control loop must not wait for it.
SWITCH_INTERVAL = 0.0002
# s between two looks at which non-waking subscriptions have publishers (MessageLoop.polled); the most a
# message of a publisher that came (or came and went) since the last look waits in the queue.
POLL_ALL_PERIOD = 0.02


class LoopGroup(CallbackGroup):
    """A callback group that no executor runs: a MessageLoop takes the messages of its subscriptions."""

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


def take_all(subscription):
    """Every message waiting in a subscription's queue, oldest first, as (message, info) pairs.

    info has 'source_timestamp' (sent) and 'received_timestamp' (arrived), ns of the system clock,
    as the middleware stamped them.
    """
    taken = []
    handle, msg_type, raw = subscription.handle, subscription.msg_type, subscription.raw
    while (pair := handle.take_message(msg_type, raw)) is not None:
        taken.append(pair)
    return taken


class MessageLoop:
    """Runs `body(loop)` in a thread of its own; the body calls loop.wait() to sleep until messages come.

    subscriptions: created in `loop.group` (LoopGroup), so the executor leaves them alone.
    An exception in the body is logged with its traceback and ends the loop: loop.failed is then
    true, and the node's spin stops (see nodes/support.spin).
    """

    def __init__(self, node, name):
        self.node = node
        self.name = name
        self.group = LoopGroup()
        self.subscriptions = []
        self._waking = []  # the subscriptions whose messages end a wait()
        self._polled, self._published, self._poll_all_due = [], [], 0.0  # the others: see polled()
        self.closing = False
        self.failed = False
        self._guard = GuardCondition(None, None, context=node.context)
        # With no waking subscription, wait() sleeps on this lock (held; wake() releases it): one C call
        # instead of a wait set's dozen (rcl's wait goes through three layers of the middleware).
        self._sleeper = threading.Lock()
        self._sleeper.acquire()
        self._thread = None
        self._wait_set = self._by_pointer = None

    def subscribe(self, msg_type, topic, qos, wake=True, **kwargs):
        """A subscription whose messages only this loop takes (its callback is never called).

        wake: a message makes wait() return; else it just waits in the queue for take_all().
        """
        subscription = self.node.create_subscription(msg_type, topic, never_called, qos, callback_group=self.group,
                                                     **kwargs)
        self.subscriptions.append(subscription)
        (self._waking if wake else self._polled).append(subscription)
        return subscription

    def start(self, body):
        """Start the thread (once every subscription is made).

        Everything made so far (modules, node, messages) goes to the garbage collector's
        permanent generation: its full collections then scan only what the loop makes, a
        pause of well under a millisecond instead of several.
        """
        sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL))
        gc.collect()
        gc.freeze()
        self._wait_set = _rclpy.WaitSet(len(self._waking), 1, 0, 0, 0, 0, self.node.context.handle)
        self._by_pointer = {s.handle.pointer: s for s in self._waking}  # what the wait set names them by
        self._thread = threading.Thread(target=self._run, args=(body,), name=self.name, daemon=True)
        self._thread.start()

    def _run(self, body):
        try:
            with ExitStack() as stack:  # keep the entities in use while the loop waits on them
                for entity in (*self.subscriptions, self._guard):
                    stack.enter_context(entity.handle)
                stack.enter_context(self.node.context.handle)
                body(self)
        except Exception:  # noqa: BLE001 (whatever it is, say it and stop the node, do not die silently)
            self.failed = True
            self.node.get_logger().error(f'{self.name} failed, stopping:\n{traceback.format_exc()}')

    def wait(self, timeout, skip=()):
        """Sleep until a message arrives on a (waking) subscription, wake() is called, or `timeout` s pass.

        skip: waking subscriptions to sleep through this time (their messages wait in their queues).
        Returns the waking subscriptions (not skipped) that have messages.
        """
        if not self._waking:
            self._sleeper.acquire(True, max(timeout, 0.0))
            return []
        wait_set = self._wait_set
        wait_set.clear_entities()
        for subscription in self._waking:
            if subscription not in skip:
                wait_set.add_subscription(subscription.handle)
        wait_set.add_guard_condition(self._guard.handle)
        wait_set.wait(max(int(timeout * 1e9), 0))
        return [self._by_pointer[p] for p in wait_set.get_ready_entities('subscription')]  # one call, not n

    def polled(self, now):
        """The non-waking subscriptions worth a take_all now (monotonic time `now`, s).

        A failed take costs as much as a message taken (rclpy makes a message to take into first), and
        an arm node polls three command topics of which one is in use; so a look every POLL_ALL_PERIOD
        at which have publishers picks the ones taken meanwhile.  Every look also returns all of
        them: what a publisher sent before it left, or since it came, is taken then.
        """
        if now < self._poll_all_due:
            return self._published
        self._poll_all_due = now + POLL_ALL_PERIOD
        self._published = [s for s in self._polled if s.get_publisher_count()]
        return self._polled

    def wake(self):
        """Make wait() return now."""
        self._guard.trigger()
        if not self._waking:
            try:
                self._sleeper.release()
            except RuntimeError:  # already released: a wake() is pending
                pass

    def stop(self, timeout=2.0):
        """Ask the body to end (it checks loop.closing after each wait) and wait for the thread."""
        self.closing = True
        self.wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self._guard.destroy()


def never_called(msg):
    """The callback of a subscription whose messages are taken with take_all, never by an executor."""
    raise AssertionError('these messages are taken from the queue (take_all); no executor runs this callback')
