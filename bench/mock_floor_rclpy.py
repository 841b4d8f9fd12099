"""What a mock_arm_node step costs in rclpy with nothing of ours around it: bench/mock_floor.c's loop in Python.

    python bench/mock_floor_rclpy.py RATE SECONDS WARMUP NAME LOWER UPPER START [...]

Sleep to the next period, take the raw velocity commands, integrate them within the reach limits (the
mock's compiled step), publish raw joint_states: the C mock's loop, its arguments and its output line,
with no checks, no action server, no parameters and no executor.  bench/mock_floor.py runs it beside
rrl_node as it runs the C one: mock_arm_node's step over this one is what our code adds to rclpy's.
"""

import os
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from krpm_ros.harness.processes import cpu_seconds
from krpm_ros.nodes.fixed_cdr import JointStateEncoder, float64_multi_array_data
from krpm_ros.nodes.message_loop import LoopGroup, never_called, take_all
from krpm_ros.sim.kinematic import hard_stop_step


def main(argv):
    rate, seconds, warmup = (float(a) for a in argv[:3])
    joints = argv[3:]
    names = joints[0::4]
    lower, upper, q = (np.array([float(v) for v in joints[k::4]]) for k in (1, 2, 3))
    rclpy.init()
    node = Node('mock_floor_rclpy')
    commands = node.create_subscription(Float64MultiArray, 'velocity_controller/commands', never_called, 10,
                                        callback_group=LoopGroup(), raw=True)
    publisher = node.create_publisher(JointState, 'joint_states', 10)
    encode = JointStateEncoder(names, '', ('position', 'velocity'))
    clock = node.get_clock().handle
    w, velocities, dt = np.zeros(len(names)), np.zeros(len(names)), 1.0 / rate
    warm, total = round(warmup * rate), round(seconds * rate)
    steps = taken = 0
    due = time.monotonic()
    for k in range(warm + total):
        if k == warm:
            start = cpu_seconds(os.getpid())
        due += dt
        time.sleep(max(0.0, due - time.monotonic()))
        for raw, _ in take_all(commands):
            values = float64_multi_array_data(raw)
            if values.shape == w.shape:
                w = np.array(values)
                taken += k >= warm
        hard_stop_step(q, q, w, dt, lower, upper, velocities)
        now_ns = clock.get_now().nanoseconds
        publisher.publish(encode(*divmod(now_ns, 1_000_000_000), q, velocities))
        steps += k >= warm
    print(f'steps {steps} commands {taken} cpu_seconds {cpu_seconds(os.getpid()) - start:.6f}')
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main(sys.argv[1:])
