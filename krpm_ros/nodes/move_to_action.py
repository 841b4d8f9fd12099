"""rrl_node's ~/move_to action (krpm_interfaces/action/MoveTo): the ~/move_to service with feedback.

The goal has the service request's fields and the result the response's, so a goal runs the
service's own handler.  One goal at a time, and none while a move_to executes (as the service
answers BUSY); the feedback (progress, hand errors, status code) comes at `status_rate`; a cancel
stops the arm as ~/stop does, ramping down within acceleration_limits, and the goal ends canceled.
"""

from krpm_interfaces.action import MoveTo as MoveToAction
from rclpy.action import ActionServer, CancelResponse, GoalResponse


class MoveToActionServer:
    """The ~/move_to action of `node` (an RRLNode: its controller, _on_move_to and _refusal)."""

    def __init__(self, node, group):
        self.node, self.group = node, group
        self.goal_active = False  # a goal is accepted and not yet answered: refuse others
        self.server = ActionServer(node, MoveToAction, '~/move_to', self._execute, goal_callback=self._on_goal,
                                   cancel_callback=self._on_cancel, callback_group=group)

    def _on_goal(self, goal):
        """Accept a goal unless the node is not ready, a goal is active or a move_to executes."""
        node = self.node
        if refusal := node._refusal():
            node.get_logger().info(f'move_to action: goal rejected, {refusal}')
            return GoalResponse.REJECT
        if self.goal_active or (goal.execute and node.controller.execution is not None):
            node.get_logger().info('move_to action: goal rejected, busy (a goal or a move_to is running)')
            return GoalResponse.REJECT
        self.goal_active = True
        return GoalResponse.ACCEPT

    def _on_cancel(self, goal_handle):
        self.node.controller.stop('canceled (move_to action)')
        return CancelResponse.ACCEPT

    async def _execute(self, goal_handle):
        node, result = self.node, MoveToAction.Result()
        timer = node.create_timer(1.0 / node.controller.parameters['status_rate'],
                                  lambda: self._publish_feedback(goal_handle), callback_group=self.group)
        try:
            await node._on_move_to(goal_handle.request, result)
        finally:
            node.destroy_timer(timer)
            self.goal_active = False
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif result.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _publish_feedback(self, goal_handle):
        progress = self.node.controller.progress()
        if progress is not None and goal_handle.is_active:
            share, linear, angular, code = progress
            goal_handle.publish_feedback(MoveToAction.Feedback(progress=share, position_error=linear,
                                                               orientation_error=angular, code=int(code)))
