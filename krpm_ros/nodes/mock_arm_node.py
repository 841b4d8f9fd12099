"""mock_arm_node: a kinematic arm that does exactly what it is commanded.

Takes ros2_control's three command interfaces (krpm_ros.nodes.arm_node): velocity commands are
integrated, a position command is where the joints are at once, a trajectory is followed exactly
(linear between its points).  It clamps at the reach limits like hard stops and holds still when
velocity commands stop coming (command_timeout), as a ros2_control velocity interface with a
watchdog would; joint_states carry positions and velocities.  The physics-simulated arm is sim_arm_node.
With robot_description_topic true it waits for the URDF on robot_description first.
"""

import sys

import numpy as np

from krpm_ros.core.joint_commands import reference
from krpm_ros.core.parameters import MOCK_ARM_NODE
from krpm_ros.nodes.arm_node import ArmNode
from krpm_ros.nodes.support import spin


class MockArmNode(ArmNode):
    """Integrates the commands into joint_states at a fixed rate."""

    def __init__(self):
        super().__init__('mock_arm_node', MOCK_ARM_NODE)

    def _make(self, q):
        self.q, self.step_stamp = q.copy(), None
        self._hold(q)

    def _hold(self, q):
        """Hold still at q: no velocity command, no path."""
        self.w, self.w_stamp, self.target, self.path = np.zeros(self.arm.n), -np.inf, q.copy(), None

    def _reference(self):
        return self.q.copy()

    def _velocity(self, w, now):
        self.w, self.w_stamp, self.target, self.path = w, now, None, None

    def _position(self, q):
        self._hold(q)

    def _trajectory(self, path, start):
        self.target, self.path, self.path_start = None, path, start

    def _reset(self, q):
        self.q = q.copy()
        self._hold(q)

    def _advance(self, now):
        # Integrate over the time that really passed: a late step must not slow the arm down
        # (a real arm keeps moving); no longer than a command stays fresh, so a stall is no leap.
        timeout = self.parameters['command_timeout']
        dt = self.dt if self.step_stamp is None else min(now - self.step_stamp, timeout)
        self.step_stamp = now
        if self.path is not None:
            q = reference(self.path, now - self.path_start)[0]
        elif self.target is not None:
            q = self.target
        else:
            q = self.q + (self.w if now - self.w_stamp <= timeout else 0.0) * dt
        q = np.minimum(np.maximum(q, self.arm.lower), self.arm.upper)  # hard stops (np.clip: 4 calls more in Python)
        velocity = (q - self.q) / dt if dt > 0 else np.zeros(self.arm.n)
        self.q = q
        return q, velocity


def main(args=None):
    """Entry point of `ros2 run krpm_ros mock_arm_node`."""
    sys.exit(spin(MockArmNode, args=args))
