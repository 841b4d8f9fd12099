"""rrl_node publishes ~/joint_command and draws ~/markers only while someone subscribes (README: each publish
costs the middleware a few thread wake-ups).  Outside the process this cannot be seen (a subscriber to look
with is one), so here the node's own tick and matched-event handlers run on a stand-in node."""

from types import SimpleNamespace

import numpy as np

from krpm_ros.core.controller import TickCommand
from krpm_ros.nodes.rrl_node import RRLNode


class StandIn:
    """The parts of an RRLNode that its tick and matched handlers use, recording what they publish."""

    def __init__(self):
        self.published, self.timers = [], []
        rates = np.full(4, 0.1)
        self.controller = SimpleNamespace(next_command=lambda now: TickCommand(rates, None, ()),
                                          parameters={'marker_rate': 10.0})
        self.joint_command_heard, self.markers_heard, self.marker_timer = False, False, None
        self.q_header_stamp, self.q_received = (1, 2), 0

    def _send(self, command):
        return False

    def _publish(self, rates, stamp=None):
        self.published.append((rates, stamp))

    def get_logger(self):
        return SimpleNamespace(error=print)

    def create_timer(self, period, callback):
        self.timers.append(period)
        return period

    def destroy_timer(self, timer):
        self.timers.remove(timer)

    _publish_markers = RRLNode._publish_markers
    _time_markers = RRLNode._time_markers


def test_joint_command_is_published_only_while_someone_subscribes():
    node = StandIn()
    RRLNode._tick(node, 0.0)
    assert node.published == []  # nobody subscribes
    RRLNode._on_joint_command_matched(node, SimpleNamespace(current_count=1))
    RRLNode._tick(node, 0.01)
    assert len(node.published) == 1 and node.published[0][1] == (1, 2)  # heard: with its joint_states' stamp
    RRLNode._on_joint_command_matched(node, SimpleNamespace(current_count=0))
    RRLNode._tick(node, 0.02)
    assert len(node.published) == 1  # the subscriber left


def test_markers_are_drawn_on_a_timer_only_while_someone_subscribes():
    node = StandIn()
    RRLNode._on_markers_matched(node, SimpleNamespace(current_count=1))
    assert node.timers == [0.1]  # at marker_rate
    RRLNode._on_markers_matched(node, SimpleNamespace(current_count=0))
    assert node.timers == [] and node.marker_timer is None  # no timer: the executor does not wake for them
