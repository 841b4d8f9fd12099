"""bag_record: record ROS 2 topics into a rosbag2 bag with mcap storage, like `ros2 bag record -s mcap`.

The messages are recorded as they arrived on the wire (raw=True
subscriptions: serialized CDR straight into the mcap, no deserialization).
Topic types come from the ROS graph, scanned again every --polling-interval
for topics that appear later.  Each topic is subscribed with a QoS its
publishers are all compatible with, and their offered QoS is stored in the
bag (see krpm_ros.tools.bag_ros).

Why no executor: measured with cProfile at 1 kHz joint_states + 100 Hz
commands, rclpy's SingleThreadedExecutor spent ~0.5 ms of CPU per message
(building and waiting on its wait set) against ~0.06 ms for taking the
message and writing it: half a core.  So the recorder's node is never spun;
one loop in the main thread takes every queued message of every subscription
each TAKE_PERIOD and writes it.  The log time of a message is its reception
time reported by the middleware, not the time it was taken, so batching
does not blur the timing; the subscriptions' deep queues
(bag_ros.RECORD_DEPTH) hold what arrives in between.

SIGINT (Ctrl-C) or SIGTERM stop it with a complete bag: mcap summary and
indexes, metadata.yaml.  Killed with SIGKILL, the bag keeps every chunk
flushed so far (one every --flush-interval): bag_info and krpm_ros.bag.reader read
it and say it is truncated.
"""

import argparse
import re
import shutil
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from krpm_ros.bag.reader import format_size
from krpm_ros.tools.bag_ros import (StopSignal, describe_qos, message_class, recording_qos, split_ros_args, to_bag_qos,
                              type_hash)
from krpm_ros.bag.types import TypeNotFoundError, message_definition
from krpm_ros.bag.writer import COMPRESSION, DEFAULT_CHUNK_SIZE, BagWriter

BAG_FILES = ('metadata.yaml', 'metadata.yaml.tmp')
BAG_SUFFIXES = ('.mcap', '.db3', '.zstd')


def say(text):
    print(f'[bag_record] {text}', flush=True)


class OutputError(Exception):
    """The output directory cannot be used."""


def prepare_output(path, overwrite):
    """Check that `path` is free; with overwrite, remove an existing bag there (never any other directory)."""
    if not path.exists():
        return
    if not overwrite:
        raise OutputError(f'{path} already exists: choose another --output, or add --overwrite to replace it')
    if not path.is_dir():
        raise OutputError(f'{path} exists and is not a bag directory: not replacing it')
    strangers = [p.name for p in path.iterdir()
                 if not (p.is_file() and (p.name in BAG_FILES or p.suffix in BAG_SUFFIXES))]
    if strangers:
        raise OutputError(f'{path} does not look like a bag (it holds {", ".join(sorted(strangers)[:5])}): '
                          'not removing it')
    shutil.rmtree(path)


class TopicSelection:
    """Which topic names to record: listed ones, all, or those matching a regex; minus an exclude regex."""

    def __init__(self, topics=(), all_topics=False, regex=None, exclude=None, include_hidden=False):
        self.topics = {t if t.startswith('/') else '/' + t for t in topics}
        self.all_topics = all_topics
        self.regex = re.compile(regex) if regex else None
        self.exclude = re.compile(exclude) if exclude else None
        self.include_hidden = include_hidden

    def wants(self, name):
        if name in self.topics:  # named explicitly: always, hidden or not
            return True
        if self.exclude and self.exclude.search(name):
            return False
        hidden = any(token.startswith('_') for token in name.split('/'))
        if hidden and not self.include_hidden:
            return False
        return self.all_topics or bool(self.regex and self.regex.search(name))


class Recorder:
    """Subscribes to the selected topics as they appear and writes what they carry into a BagWriter.

    run() does everything (takes messages, scans the graph, flushes, reports)
    in the calling thread, so the writer is used from that thread only.
    """

    TAKE_PERIOD = 0.005  # s between two rounds of taking messages (5 messages of a 1 kHz topic)

    def __init__(self, node, writer, selection, polling_interval=0.1, flush_interval=1.0, progress_interval=5.0):
        self.node = node
        self.writer = writer
        self.selection = selection
        self.polling_interval = polling_interval
        self.flush_interval = flush_interval
        self.progress_interval = progress_interval
        self.recording = {}       # topic -> channel id
        self.subscriptions = []   # (rclpy Subscription, channel id)
        self.ignored = {}         # topic -> why it is not recorded (said once)
        self.started = time.monotonic()

    def run(self, stop):
        """Record until `stop` (a StopSignal) is set; then take what is still queued."""
        now = time.monotonic()
        next_scan, next_flush, next_progress = now, now + self.flush_interval, now + self.progress_interval
        while not stop.wait(self.TAKE_PERIOD):
            self.take()
            now = time.monotonic()
            if now >= next_scan:
                self.scan()
                next_scan = now + self.polling_interval
            if now >= next_flush:
                self.writer.flush()
                next_flush = now + self.flush_interval
            if self.progress_interval > 0 and now >= next_progress:
                self.progress()
                next_progress = now + self.progress_interval
        self.take()

    def take(self):
        """Write every message waiting in the subscriptions' queues."""
        write = self.writer.write
        for subscription, channel in self.subscriptions:
            handle = subscription.handle  # what rclpy's executors take messages from
            with handle:
                while (taken := handle.take_message(subscription.msg_type, True)) is not None:
                    data, info = taken
                    # Reception time, as rosbag2 logs it; the publisher's send time as mcap publish_time.
                    write(channel, info['received_timestamp'] or time.time_ns(), data, info['source_timestamp'])

    def scan(self):
        """Subscribe to selected topics that have publishers and are not recorded yet."""
        for name, types in self.node.get_topic_names_and_types():
            if name not in self.recording and name not in self.ignored and self.selection.wants(name):
                self._subscribe(name, types)

    def _ignore(self, name, reason):
        self.ignored[name] = reason
        say(f'not recording {name}: {reason}')

    def _subscribe(self, name, types):
        msgtype = types[0]
        if len(types) > 1:
            say(f'{name} carries several types ({", ".join(types)}): recording {msgtype} only')
        publishers = [p for p in self.node.get_publishers_info_by_topic(name) if p.topic_type == msgtype]
        if not publishers:
            return  # only subscribers so far: nothing to record, the next scan looks again
        try:
            msg_class = message_class(msgtype)
        except ImportError as e:
            self._ignore(name, str(e))
            return
        try:
            definition = message_definition(msgtype)
        except TypeNotFoundError as e:
            definition = ''
            say(f'{name}: recording without a message definition ({e}); readers will need the type installed')
        qos = recording_qos(p.qos_profile for p in publishers)
        channel = self.writer.add_topic(name, msgtype, definition, type_hash(publishers[0]),
                                        [to_bag_qos(p.qos_profile) for p in publishers])
        # The callback is never called (the node is not spun): take() reads the queue.
        subscription = self.node.create_subscription(msg_class, name, _never_called, qos, raw=True)
        self.subscriptions.append((subscription, channel))
        self.recording[name] = channel
        say(f'recording {name} [{msgtype}] ({describe_qos(qos)}, {len(publishers)} publisher(s))')

    def progress(self):
        counts = self.writer.counts()
        total = sum(counts.values())
        detail = ', '.join(f'{t} {n}' for t, n in counts.items())
        say(f'{time.monotonic() - self.started:.0f} s: {total} messages ({detail or "no topics yet"}), '
            f'{format_size(self.writer.bytes_written())}')


def _never_called(msg):
    raise AssertionError('bag_record takes its messages itself; its node is never spun')


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='bag_record',
        description='Record ROS 2 topics into a rosbag2 bag (mcap storage) that ros2 bag, Foxglove and\n'
                    'the mcap CLI read. Stop with Ctrl-C (SIGINT) or SIGTERM: the bag is then complete.',
        epilog='examples:\n  bag_record -a -o my_run\n  bag_record /joint_states /rrl_node/status -o fig5\n'
               '  bag_record -e "^/rrl_node/" -x status --overwrite -o tuning\n'
               'ROS arguments go after --ros-args (e.g. --ros-args -r __node:=recorder).',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('topics', nargs='*', help='topics to record (a relative name is taken from /)')
    parser.add_argument('-a', '--all', action='store_true', help='record all topics (hidden ones only with '
                        '--include-hidden-topics)')
    parser.add_argument('-e', '--regex', help='also record topics whose name matches this regular expression')
    parser.add_argument('-x', '--exclude-regex', help='do not record topics that match this regular expression')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='with -a or -e, also record hidden topics (a name part starting with _, e.g. '
                             'service events /srv/_service_event)')
    parser.add_argument('-o', '--output', help='bag directory to create (default: rosbag2_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('--overwrite', action='store_true', help='replace an existing bag at --output')
    parser.add_argument('-s', '--storage', choices=['mcap'], default='mcap', help='storage format (mcap only)')
    parser.add_argument('--compression', choices=sorted(COMPRESSION), default='zstd',
                        help='mcap chunk compression (default: zstd)')
    parser.add_argument('--chunk-size', type=int, default=DEFAULT_CHUNK_SIZE, metavar='BYTES',
                        help='finish an mcap chunk when it exceeds this size (default: %(default)s)')
    parser.add_argument('--flush-interval', type=float, default=1.0, metavar='SECONDS',
                        help='write the chunk in progress to disk this often: what a crash can lose '
                             '(default: %(default)s)')
    parser.add_argument('-p', '--polling-interval', type=int, default=100, metavar='MS',
                        help='look for new topics this often, in milliseconds (default: %(default)s)')
    parser.add_argument('--progress-interval', type=float, default=5.0, metavar='SECONDS',
                        help='print message counts this often; 0: never (default: %(default)s)')
    args = parser.parse_args(argv)
    if not (args.topics or args.all or args.regex):
        parser.error('say what to record: topic names, -a/--all or -e/--regex')
    for option in ('regex', 'exclude_regex'):
        try:
            re.compile(getattr(args, option) or '')
        except re.error as e:
            parser.error(f'--{option.replace("_", "-")}: not a regular expression ({e})')
    if args.flush_interval <= 0 or args.polling_interval <= 0 or args.chunk_size <= 0:
        parser.error('--flush-interval, --polling-interval and --chunk-size must be positive')
    return args


def main(argv=None):
    """Entry point of the bag_record executable; returns the exit code."""
    own_args, ros_args = split_ros_args(argv)
    args = parse_args(own_args)
    output = Path(args.output or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S'))
    selection = TopicSelection(args.topics, args.all, args.regex, args.exclude_regex, args.include_hidden_topics)
    try:
        prepare_output(output, args.overwrite)
        rclpy.init(args=['bag_record'] + ros_args, signal_handler_options=SignalHandlerOptions.NO)
    except OutputError as e:
        print(f'bag_record: {e}', file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 (rclpy's errors for bad --ros-args have no common base class)
        print(f'bag_record: cannot start ROS: {e}', file=sys.stderr)
        return 1
    # No rosout or parameter services: the recorder adds no topics of its own to the graph it records.
    node = Node('bag_record', enable_rosout=False, start_parameter_services=False)
    try:
        writer = BagWriter(output, args.compression, args.chunk_size)
    except OSError as e:
        print(f'bag_record: cannot create {output}: {e}', file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return 1
    failure = ''
    with StopSignal() as stop:
        recorder = Recorder(node, writer, selection, args.polling_interval / 1000, args.flush_interval,
                            args.progress_interval)
        say(f'recording into {output} (stop with Ctrl-C)')
        try:
            recorder.run(stop)
        except Exception as e:  # noqa: BLE001 (whatever fails, the bag is closed and readable)
            failure = f'{e.__class__.__name__}: {e}'
            say(f'error while recording: {failure}; closing the bag')
        finally:
            try:
                information = writer.close()
            except OSError as e:
                failure = f'cannot finish the bag: {e} (bag_info reads what was flushed)'
                information = None
    node.destroy_node()
    rclpy.try_shutdown()
    if information is None:
        print(f'bag_record: {failure}', file=sys.stderr)
        return 1
    say(f'stopped ({stop.signal_name or "error"}): {information["message_count"]} messages in '
        f'{len(information["topics_with_message_count"])} topics, {output}')
    return 1 if failure else 0

if __name__ == '__main__':
    sys.exit(main())
