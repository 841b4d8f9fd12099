"""bag_play: republish a rosbag2 bag's messages with their recorded timing, like `ros2 bag play`.

The recorded bytes are published as they are (rclpy's Publisher.publish
takes serialized bytes), so nothing is deserialized.  Each topic gets the
QoS its publishers offered when it was recorded (see krpm_ros.tools.bag_ros).
Timing follows the messages' log (reception) times, scaled by --rate; with
--clock the player also publishes /clock (rosgraph_msgs/Clock) from the bag's
time line, for nodes run with use_sim_time.
"""

import argparse
import sys
import threading
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, QoSReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from krpm_ros.bag.reader import Bag, BagError
from krpm_ros.tools.bag_ros import StopSignal, describe_qos, message_class, playback_qos, split_ros_args

DEFAULT_CLOCK_HZ = 40.0  # as ros2 bag play --clock
CLOCK_QOS = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.BEST_EFFORT)  # what rclpy's TimeSource subscribes with


def say(text):
    print(f'[bag_play] {text}', flush=True)


class PlaybackClock:
    """Maps bag time to wall time: bag time `origin_ns` at the moment of start(), running `rate` times as fast."""

    def __init__(self, rate):
        self.rate = rate
        self.origin_ns = 0
        self._wall_start = None

    def start(self, origin_ns):
        self.origin_ns = origin_ns
        self._wall_start = time.monotonic_ns()

    @property
    def running(self):
        return self._wall_start is not None

    def now_ns(self):
        """Current bag time."""
        return self.origin_ns + int((time.monotonic_ns() - self._wall_start) * self.rate)

    def seconds_until(self, bag_ns):
        """Wall seconds until bag time `bag_ns` (negative when it has passed)."""
        return ((bag_ns - self.origin_ns) / self.rate - (time.monotonic_ns() - self._wall_start)) / 1e9


class Player:
    """Publishers for a bag's topics, and the loop that replays them."""

    def __init__(self, node, bag, topics=None, rate=1.0, start_offset=0.0, clock_hz=None):
        self.node = node
        self.bag = bag
        self.clock = PlaybackClock(rate)
        self.start_ns = bag.info.start_ns + int(start_offset * 1e9)
        self.publishers = {}
        selected = set(bag.info.topics) if topics is None else {t if t.startswith('/') else '/' + t for t in topics}
        for missing in sorted(selected - set(bag.info.topics)):
            say(f'{missing} is not in the bag')
        for name in sorted(selected & set(bag.info.topics)):
            topic = bag.info.topics[name]
            if not topic.count:
                continue  # nothing to publish: no publisher on the graph either
            try:
                msg_class = message_class(topic.msgtype)
            except ImportError as e:
                say(f'not playing {name}: {e}')
                continue
            qos = playback_qos(topic.offered_qos)
            self.publishers[name] = node.create_publisher(msg_class, name, qos)
            say(f'publishing {name} [{topic.msgtype}] ({describe_qos(qos)}), {topic.count} messages')
        self.clock_publisher = None
        if clock_hz:
            self.clock_publisher = node.create_publisher(Clock, '/clock', CLOCK_QOS)
            self.clock_period = 1.0 / clock_hz

    def play_once(self, stop):
        """Replay the bag once; returns the number of messages published (stops early when `stop` is set)."""
        self.clock.start(self.start_ns)
        published = 0
        for topic, _, log_time, data in self.bag.raw_messages(sorted(self.publishers), self.start_ns):
            if stop.wait(max(0.0, self.clock.seconds_until(log_time))):  # (a late message goes at once)
                break
            self.publishers[topic].publish(data)
            published += 1
        return published

    def publish_clock(self, stop):
        """Publish /clock every clock period until `stop` (run in its own thread)."""
        while not stop.wait(self.clock_period):
            if self.clock.running:
                nanoseconds = self.clock.now_ns()
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(nanoseconds, 1_000_000_000)
                self.clock_publisher.publish(msg)


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='bag_play',
        description='Republish the messages of a rosbag2 bag (mcap storage) with their recorded timing\n'
                    'and QoS. Stop with Ctrl-C.',
        epilog='examples:\n  bag_play my_run\n  bag_play fig5 --rate 2 --topics /joint_states\n'
               '  bag_play fig5 --clock 100 --loop\n'
               'ROS arguments go after --ros-args (e.g. --ros-args -r /joint_states:=/replayed_joint_states).',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bag_path', help='bag directory or .mcap file')
    parser.add_argument('-r', '--rate', type=float, default=1.0, help='playback speed factor (default: 1.0)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='SECONDS',
                        help='start this many seconds into the bag (default: 0)')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='play only these topics')
    parser.add_argument('-l', '--loop', action='store_true', help='play the bag again and again until stopped')
    parser.add_argument('--clock', type=float, nargs='?', const=DEFAULT_CLOCK_HZ, metavar='HZ',
                        help=f'publish /clock at HZ (default when given: {DEFAULT_CLOCK_HZ:g}) from the bag\'s time')
    parser.add_argument('-d', '--delay', type=float, default=0.0, metavar='SECONDS',
                        help='wait this long before playing, so subscribers discover the publishers (the '
                             'first messages are lost to volatile subscribers otherwise)')
    args = parser.parse_args(argv)
    if args.rate <= 0:
        parser.error('--rate must be positive')
    if args.start_offset < 0 or args.delay < 0:
        parser.error('--start-offset and --delay cannot be negative')
    if args.clock is not None and args.clock <= 0:
        parser.error('--clock HZ must be positive')
    return args


def _play(player, stop, loop, delay):
    """The playback thread: delay, one pass or a loop, then stop the program."""
    try:
        if delay and stop.wait(delay):
            return
        passes, total = 0, 0
        while True:
            published = player.play_once(stop)
            total += published
            passes += 1
            if not loop or not published or stop.wait(0):  # (a pass with nothing in it: do not spin)
                break
        say(f'published {total} messages ({passes} pass{"es" if passes > 1 else ""})')
    except BagError as e:
        say(f'stopped: {e}')
    finally:
        stop.set()


def main(argv=None):
    """Entry point of the bag_play executable; returns the exit code."""
    own_args, ros_args = split_ros_args(argv)
    args = parse_args(own_args)
    try:
        bag = Bag(args.bag_path)
    except BagError as e:
        print(f'bag_play: {e}', file=sys.stderr)
        return 1
    for problem in bag.info.problems:
        say(f'warning: {problem}')
    try:
        rclpy.init(args=['bag_play'] + ros_args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as e:  # noqa: BLE001 (rclpy's errors for bad --ros-args have no common base class)
        print(f'bag_play: cannot start ROS: {e}', file=sys.stderr)
        return 1
    with StopSignal() as stop:
        node = Node('bag_play', enable_rosout=False, start_parameter_services=False)
        player = Player(node, bag, args.topics, args.rate, args.start_offset, args.clock)
        if not player.publishers:
            say('nothing to play')
        duration = max(0, bag.info.end_ns - player.start_ns) / 1e9
        say(f'playing {args.bag_path}: {duration:.3f} s of bag time at rate {args.rate:g}'
            f'{" (looping)" if args.loop else ""}')
        threads = [threading.Thread(target=_play, args=(player, stop, args.loop, args.delay), daemon=True)]
        if player.clock_publisher:
            threads.append(threading.Thread(target=player.publish_clock, args=(stop,), daemon=True))
        for thread in threads:
            thread.start()
        stop.wait()
        for thread in threads:
            thread.join()
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
