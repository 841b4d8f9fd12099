"""A separate process that publishes what the controller's bags hold, at its rates, and counts it.

Used by test_bags.py (a few seconds) and bench/bag_record_bench.py (60 s):
    python test/load_publisher.py --duration 3 [--joint-rate 1000] [--command-rate 100] [--status-rate 10]
                                  [--prefix /bag_test]
It waits until every topic has a subscriber (the recorder), publishes on a
1 kHz-capable loop with absolute deadlines, then prints one JSON line:
{"/joint_states": N, ...}.  Message i of a topic carries i in its data
(JointState position[0], Float64MultiArray data[0], Status bad_messages), so a
reader can check values and order.
"""

import argparse
import json
import os
import sys
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import rclpy  # noqa: E402  (after the environment is set)
from rclpy.node import Node  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import QoSReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from krpm_interfaces.msg import Status  # noqa: E402

JOINTS = [f'joint{i}' for i in range(1, 8)]
TOPICS = {'/joint_states': JointState, '/velocity_controller/commands': Float64MultiArray,
          '/rrl_node/status': Status}


def make_messages(node):
    """Builders of message i of each topic."""
    def js(i):
        msg = JointState(name=JOINTS, position=[float(i)] + [0.1 * k for k in range(1, 7)], velocity=[0.0] * 7)
        msg.header.stamp = node.get_clock().now().to_msg()
        msg.header.frame_id = 'base_link'
        return msg

    def command(i):
        return Float64MultiArray(data=[float(i)] + [0.01] * 6)

    def status(i):
        msg = Status(mode=Status.MODE_TWIST, code=Status.OK, message='ok', algorithm='graded',
                     joint_names=JOINTS, weights=[1.0] * 7, limit_margins=[0.5] * 7, velocities=[0.01] * 7,
                     condition=3.5, scale=1.0, loop_rate=100.0, bad_messages=i)
        msg.header.stamp = node.get_clock().now().to_msg()
        return msg
    return {'/joint_states': js, '/velocity_controller/commands': command, '/rrl_node/status': status}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=3.0, help='seconds of publishing')
    parser.add_argument('--joint-rate', type=float, default=1000.0, help='Hz of /joint_states')
    parser.add_argument('--command-rate', type=float, default=100.0, help='Hz of /velocity_controller/commands')
    parser.add_argument('--status-rate', type=float, default=10.0, help='Hz of /rrl_node/status')
    parser.add_argument('--wait', type=float, default=20.0, help='seconds to wait for subscribers')
    parser.add_argument('--prefix', default='', help='namespace put before the topic names (tests: their own)')
    args = parser.parse_args(argv)
    rates = {'/joint_states': args.joint_rate, '/velocity_controller/commands': args.command_rate,
             '/rrl_node/status': args.status_rate}

    rclpy.init()
    node = Node('load_publisher', enable_rosout=False, start_parameter_services=False)
    qos = {'/joint_states': qos_profile_sensor_data}  # as mock_arm_node publishes it; the others reliable, 10
    publishers = {t: node.create_publisher(TOPICS[t], args.prefix + t, qos.get(t, 10))
                  for t in TOPICS if rates[t] > 0}
    deadline = time.monotonic() + args.wait
    while any(p.get_subscription_count() == 0 for p in publishers.values()):
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'no subscriber on ' + ', '.join(
                args.prefix + t for t, p in publishers.items() if p.get_subscription_count() == 0)}), flush=True)
            return 1
        time.sleep(0.02)
    time.sleep(0.5)  # the subscriber's side of the match may lag the publisher's
    build = make_messages(node)
    counts = {t: 0 for t in publishers}
    start = time.monotonic()
    next_time = {t: start for t in publishers}
    end = start + args.duration
    while True:
        now = time.monotonic()
        due = min(next_time.values())
        if due >= end:
            break
        if due > now:
            time.sleep(due - now)
        for topic, when in next_time.items():
            if when <= time.monotonic() and when < end:
                publishers[topic].publish(build[topic](counts[topic]))
                counts[topic] += 1
                next_time[topic] = start + counts[topic] / rates[topic]  # absolute: no drift
    # Destroyed at once, a publisher may take its last samples with it (seen: the last best-effort
    # joint state, now and then): wait for the reliable ones to be acknowledged, give the others time.
    for publisher in publishers.values():
        if publisher.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE:
            publisher.wait_for_all_acked(Duration(seconds=2))
    time.sleep(0.5)
    print(json.dumps({args.prefix + t: n for t, n in counts.items()}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
