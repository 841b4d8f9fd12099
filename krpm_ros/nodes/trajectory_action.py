"""The arm nodes' joint_trajectory_controller/follow_joint_trajectory (control_msgs/action/FollowJointTrajectory),
served as ros2_controllers' JointTrajectoryController serves it; its decisions are core/follow_trajectory.py's.

A goal the controller would not take is rejected, the reason logged in its words.  One goal runs at a time:
a newer goal, a command on any of the three topics or a ~/reset preempts it (aborted, INVALID_GOAL).  The
node's loop thread checks the running goal every step against its tolerances (ArmNode.follow_step) and ends
it; the executor publishes its feedback at action_monitor_rate and answers its result as soon as it ends.
A cancel holds the arm where it is, the goal ends canceled with an empty result (error_code 0), as JTC's.
"""

from control_msgs.action import FollowJointTrajectory
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.task import Future
from trajectory_msgs.msg import JointTrajectoryPoint

from krpm_ros.core.follow_trajectory import CANCELED, SUCCESSFUL, goal_tolerances, trajectory_refusal
from krpm_ros.nodes.conversions import duration_msg, seconds, time_msg, trajectory_from_msg

ACTION = 'joint_trajectory_controller/follow_joint_trajectory'


class RunningGoal:
    """A goal the arm follows: its checks (core GoalFollower), its id, and how it ended (set once)."""

    def __init__(self, follower, goal_id: bytes, finished):
        self.follower, self.goal_id, self.finished = follower, goal_id, finished
        self.outcome = None

    def end(self, outcome):
        """Note how it ended and wake its waiting execute callback (from whichever thread ends it)."""
        self.outcome = outcome
        self.finished()


def tolerance_entries(tolerances):
    """(name, position, velocity, acceleration) of control_msgs/JointTolerance messages."""
    return [(t.name, t.position, t.velocity, t.acceleration) for t in tolerances]


class TrajectoryActionServer:
    """follow_joint_trajectory of an ArmNode (its arm, follow, cancel, default_tolerances)."""

    def __init__(self, node):
        self.node = node
        self.server = ActionServer(node, FollowJointTrajectory, ACTION, self._execute, goal_callback=self._on_goal,
                                   cancel_callback=self._on_cancel)

    def _on_goal(self, goal):
        node = self.node
        refusal = trajectory_refusal(node.arm.joint_names, trajectory_from_msg(goal.trajectory), node.now(),
                                     node.parameters['allow_nonzero_velocity_at_trajectory_end'])
        if refusal is not None:
            node.get_logger().error(f'follow_joint_trajectory: goal rejected: {refusal}')
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle):
        self.node.cancel(bytes(goal_handle.goal_id.uuid))
        return CancelResponse.ACCEPT

    async def _execute(self, goal_handle):
        node, request = self.node, goal_handle.request
        tolerances, problem = goal_tolerances(
            node.default_tolerances(), node.arm.joint_names, tolerance_entries(request.path_tolerance),
            tolerance_entries(request.goal_tolerance),
            seconds(request.goal_time_tolerance))
        if problem is not None:
            node.get_logger().error(f'follow_joint_trajectory: {problem}')
        done = Future()
        goal = node.follow(trajectory_from_msg(request.trajectory), tolerances, bytes(goal_handle.goal_id.uuid),
                           lambda: node.wake(done))
        published = None  # the stamp of the last feedback: a loop that has not stepped since gives none

        def feed():
            nonlocal published
            published = self._publish_feedback(goal_handle, goal, published)
        timer = node.create_timer(1.0 / node.parameters['action_monitor_rate'], feed)
        try:
            await done  # the loop thread, a cancel or a preemption ends it
        finally:
            node.destroy_timer(timer)
        outcome = goal.outcome
        if outcome is CANCELED:
            node.get_logger().info('follow_joint_trajectory: goal canceled, holding position')
            goal_handle.canceled()
        elif outcome.code == SUCCESSFUL:
            node.get_logger().info(f'follow_joint_trajectory: {outcome.words}')
            goal_handle.succeed()
        else:
            node.get_logger().warning(f'follow_joint_trajectory: {outcome.words}')
            goal_handle.abort()
        return FollowJointTrajectory.Result(error_code=getattr(FollowJointTrajectory.Result, outcome.code),
                                            error_string=outcome.words)

    def _publish_feedback(self, goal_handle, goal, last_stamp):
        """Publish the loop's newest feedback unless it is the one of `last_stamp` (as ros2_controllers'
        controller, which publishes from its update: a stalled loop sends nothing, not its old state again);
        returns the stamp of the last feedback published."""
        feedback, start = goal.follower.feedback, goal.follower.start  # read once: the loop writes it
        if feedback is None or not goal_handle.is_active or feedback.stamp == last_stamp:
            return last_stamp
        since = duration_msg(max(feedback.stamp - start, 0.0))
        msg = FollowJointTrajectory.Feedback(joint_names=list(self.node.arm.joint_names))
        msg.header.stamp = time_msg(feedback.stamp)
        msg.desired, msg.actual, msg.error = (
            JointTrajectoryPoint(positions=q.tolist(), velocities=w.tolist(), time_from_start=since)
            for q, w in (feedback.desired, feedback.actual, feedback.error))
        goal_handle.publish_feedback(msg)
        return feedback.stamp
