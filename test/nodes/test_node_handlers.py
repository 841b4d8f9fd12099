"""rrl_node's handlers on a stand-in node, for what cannot be seen from outside the process: ~/joint_command
and ~/markers are published only while someone subscribes (README: each publish costs the middleware a few
thread wake-ups; a subscriber to look with is one), and the move_to action's feedback is the controller's,
field for field (over ROS its values depend on the run's timing)."""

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


def test_the_move_to_actions_feedback_carries_the_loops_progress_errors_and_code():
    # README: feedback (progress 0..1 of the plan's duration, the hand's distance and rotation from the target,
    # the status code): what the controller says of the executing move_to, field for field
    from krpm_ros.core.status import Code
    from krpm_ros.nodes.move_to_action import MoveToActionServer
    sent = []
    handle = SimpleNamespace(is_active=True, publish_feedback=sent.append)
    server = SimpleNamespace(node=SimpleNamespace(controller=SimpleNamespace(
        progress=lambda: (0.25, 0.5, 0.125, Code.JOINT_BOUND))))
    MoveToActionServer._publish_feedback(server, handle)
    (feedback,) = sent
    assert (feedback.progress, feedback.position_error, feedback.orientation_error, feedback.code) == (
        0.25, 0.5, 0.125, Code.JOINT_BOUND)


def test_the_arm_nodes_trajectory_feedback_is_sent_once_for_each_step_of_the_loop():
    # As ros2_controllers' controller, which publishes its feedback from its update: a loop that has not
    # stepped since the last feedback (a loaded machine) gives none, not its old state again
    from krpm_ros.core.follow_trajectory import Feedback
    from krpm_ros.nodes.trajectory_action import TrajectoryActionServer
    sent, state = [], (np.zeros(2), np.zeros(2))
    handle = SimpleNamespace(is_active=True, publish_feedback=sent.append)
    server = SimpleNamespace(node=SimpleNamespace(arm=SimpleNamespace(joint_names=['a', 'b'])))
    goal = SimpleNamespace(follower=SimpleNamespace(start=1.0, feedback=Feedback(1.5, state, state, state)))
    last = None
    for stamp in (1.5, 1.5, 1.52, 1.52, 1.52, 1.54):
        goal.follower.feedback = goal.follower.feedback._replace(stamp=stamp)
        last = TrajectoryActionServer._publish_feedback(server, handle, goal, last)
    assert [f.header.stamp.nanosec for f in sent] == [500000000, 520000000, 540000000]
    assert [f.desired.time_from_start.nanosec for f in sent] == [500000000, 520000000, 540000000]
