"""mock_arm_node: a simulated arm that integrates joint velocity commands.

Subscribes  velocity_controller/commands (std_msgs/Float64MultiArray, one rate per joint)
Publishes   joint_states (sensor_msgs/JointState: position and velocity; reliable, volatile, depth 10,
            as ros2_control's joint_state_broadcaster publishes it)
Services    ~/reset (krpm_interfaces/ResetJoints)
With robot_description_topic true it waits for the URDF on robot_description first.
It clamps at the reach limits like hard stops and holds still when the
commands stop coming (command_timeout), as a ros2_control velocity
interface with a watchdog would.

The integration runs in a thread of its own (krpm_ros.nodes.message_loop), off the
executor: it sleeps until the next step, takes the commands that came
meanwhile (the newest counts) and publishes joint_states, so it holds 1 kHz.
The reset service and parameters run in the executor of the main thread.
"""

import sys
import threading
import time

import numpy as np
from krpm_interfaces.srv import ResetJoints
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from krpm_ros.nodes.fixed_cdr import JointStateEncoder, float64_multi_array_data
from krpm_ros.nodes.message_loop import MessageLoop, take_all
from krpm_ros.core.parameters import MOCK_ARM_NODE, converted
from krpm_ros.nodes.support import LoopNode, declare, spin, take_typed


class MockArmNode(LoopNode):
    """Integrates velocity commands into joint_states at a fixed rate."""

    def __init__(self):
        super().__init__('mock_arm_node')
        self.when_arm(self._start)

    def _start(self):
        """Everything that needs the arm (at once, or when robot_description comes); then the loop."""
        p = declare(self, MOCK_ARM_NODE, self.arm)
        self.timeout = p['command_timeout']
        self.initial = self._checked(p['initial_positions'])
        self.q = self.initial.copy()
        self.w = np.zeros(self.arm.n)
        self.w_stamp = -np.inf
        self.dt = 1.0 / p['rate']
        self.step_stamp = None
        self.lock = threading.Lock()  # a reset (executor thread) between the reading and writing of a step
        self.loop = MessageLoop(self, 'integration loop')
        # The commands and joint_states as CDR bytes (nodes/fixed_cdr.py): no message objects per step
        self.command_sub = self.loop.subscribe(Float64MultiArray, 'velocity_controller/commands', 10, wake=False,
                                               raw=True)
        # Reliable as joint_state_broadcaster (rclcpp::SystemDefaultsQoS): a default subscriber hears it.
        self.pub = self.create_publisher(JointState, 'joint_states', 10)
        self.encode = JointStateEncoder(self.arm.joint_names, '', filled=('position', 'velocity'))
        self.create_service(ResetJoints, '~/reset', self._on_reset)
        take_typed(self, MOCK_ARM_NODE)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.loop.start(self._integration_loop)
        self.get_logger().info(f"{self.arm.name}: {self.arm.n} joints at {p['rate']:g} Hz from "
                               f'{np.degrees(self.q).round(3).tolist()} deg')

    def _checked(self, positions):
        q = np.asarray(positions, dtype=float)
        if q.shape != (self.arm.n,) or not np.all(np.isfinite(q)):
            raise ValueError(f'initial_positions must be {self.arm.n} finite angles (got {list(positions)})')
        if np.any(q < self.arm.lower) or np.any(q > self.arm.upper):
            raise ValueError(f'positions {list(positions)} are outside the joint limits')
        return q

    def _check_parameters(self, changes):
        try:
            values = converted(MOCK_ARM_NODE, {c.name: c.value for c in changes})
            if 'initial_positions' in values:
                self._checked(values['initial_positions'])
        except ValueError as e:
            return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, changes):
        for change in changes:
            if change.name == 'command_timeout':
                self.timeout = change.value

    def _on_command(self, raw):
        w = float64_multi_array_data(raw)
        if w.shape != (self.arm.n,) or not np.all(np.isfinite(w)):
            self.get_logger().warning(f'command ignored: need {self.arm.n} finite rates, got {w.tolist()}',
                                      throttle_duration_sec=2.0)
            return
        self.w, self.w_stamp = w, self.now()

    def _integration_loop(self, loop):
        """The body of the integration thread: a step every dt, on a fixed schedule."""
        due = time.monotonic()
        while not loop.closing:
            loop.wait(due - time.monotonic())
            if loop.closing:
                break
            for msg, _ in take_all(self.command_sub):
                self._on_command(msg)
            with self.lock:
                self._step()
            due = max(due + self.dt, time.monotonic() - self.dt)  # after a pause: on again, no burst

    def _step(self):
        now_ns = self.clock_handle.get_now().nanoseconds  # one clock read a step, without an rclpy Time
        now = now_ns * 1e-9
        # Integrate over the time that really passed: a late step must not slow the arm down
        # (a real arm keeps moving); no longer than a command stays fresh, so a stall is no leap.
        dt = self.dt if self.step_stamp is None else min(now - self.step_stamp, self.timeout)
        self.step_stamp = now
        w = self.w if now - self.w_stamp <= self.timeout else np.zeros(self.arm.n)
        q = np.clip(self.q + w * dt, self.arm.lower, self.arm.upper)  # hard stops
        velocity = (q - self.q) / dt if dt > 0 else np.zeros(self.arm.n)
        self.q = q
        self.pub.publish(self.encode(*divmod(now_ns, 1_000_000_000), position=q, velocity=velocity))

    def _on_reset(self, request, response):
        try:
            q = self._checked(request.positions) if len(request.positions) else self._checked(
                self.get_parameter('initial_positions').value)
        except ValueError as e:
            response.success, response.message = False, str(e)
            return response
        with self.lock:
            self.q, self.w, self.w_stamp = q, np.zeros(self.arm.n), -np.inf
        response.success = True
        response.message = f'joints set to {np.degrees(q).round(6).tolist()} deg'
        return response


def main(args=None):
    """Entry point of `ros2 run krpm_ros mock_arm_node`."""
    sys.exit(spin(MockArmNode, args=args))
