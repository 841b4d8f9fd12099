"""What the recorder and the player share: QoS for recording and replay, message classes, signals, start-up.

rosbag2 rules, followed here:
- record with a QoS every current publisher is compatible with: reliable
  only if all publishers are reliable, transient_local only if all are;
- store the publishers' offered QoS in the bag (offered_qos_profiles);
- replay with the recorded QoS when all recorded publishers agreed,
  else with the default (reliable, volatile).
"""

import importlib
import os
import select
import signal
import sys

import rclpy
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from krpm_ros.bag.types import split_type

# Subscription queue of the recorder: deep, so a pause of its take loop (a
# chunk being compressed and written, a garbage collection, a busy CPU) does
# not drop samples; 1000 is one second of a 1 kHz topic.
RECORD_DEPTH = 1000
PLAY_DEPTH = 10  # when the bag does not tell a depth (DDS discovery does not report it)


def _time(duration):
    seconds, nanoseconds = divmod(duration.nanoseconds, 1_000_000_000)
    return QosTime(seconds, nanoseconds)


def _enum(cls, policy):
    return cls.__members__.get(policy.name, cls.UNKNOWN)


def to_bag_qos(profile):
    """rosbags Qos (what the bag stores) of an rclpy QoSProfile, e.g. a publisher's from the graph."""
    return Qos(_enum(QosHistory, profile.history), profile.depth, _enum(QosReliability, profile.reliability),
               _enum(QosDurability, profile.durability), _time(profile.deadline), _time(profile.lifespan),
               _enum(QosLiveliness, profile.liveliness), _time(profile.liveliness_lease_duration),
               profile.avoid_ros_namespace_conventions)


def recording_qos(publisher_profiles):
    """The subscription QoS that matches all these publishers (rclpy QoSProfiles) without losing data."""
    profiles = list(publisher_profiles)
    reliable = bool(profiles) and all(p.reliability == QoSReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(p.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=QoSHistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
        reliability=QoSReliabilityPolicy.RELIABLE if reliable else QoSReliabilityPolicy.BEST_EFFORT,
        durability=QoSDurabilityPolicy.TRANSIENT_LOCAL if latched else QoSDurabilityPolicy.VOLATILE)


def playback_qos(recorded):
    """Publisher QoS for replaying a topic from its recorded offered QoS (rosbags Qos list).

    Only reliability, durability and depth are taken: deadline, lifespan and
    liveliness describe the original publisher's timing, which a replay at
    another rate would break.
    """
    recorded = list(recorded)
    reliability = {q.reliability for q in recorded}
    durability = {q.durability for q in recorded}
    profile = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST,
                         depth=max([q.depth for q in recorded if q.depth > 0], default=PLAY_DEPTH))
    if len(reliability) == 1 and reliability <= {QosReliability.RELIABLE, QosReliability.BEST_EFFORT}:
        profile.reliability = QoSReliabilityPolicy[reliability.pop().name]
    if len(durability) == 1 and durability <= {QosDurability.VOLATILE, QosDurability.TRANSIENT_LOCAL}:
        profile.durability = QoSDurabilityPolicy[durability.pop().name]
    return profile


def describe_qos(profile):
    """'reliable, volatile' and the like, for progress output."""
    return f'{profile.reliability.name.lower()}, {profile.durability.name.lower()}'


def message_class(msgtype):
    """The Python class of a ROS type name ('pkg/msg/Name', 'pkg/srv/Name_Request|_Response|_Event').

    Raises ImportError with a clear message when the package is not installed here.
    """
    package, kind, name = split_type(msgtype)
    try:
        module = importlib.import_module(f'{package}.{kind}')
        if kind == 'srv':
            service, _, part = name.rpartition('_')
            return getattr(getattr(module, service), part)
        return getattr(module, name)
    except (ImportError, AttributeError, ValueError) as e:
        raise ImportError(f'type {msgtype} is not installed here ({e})') from None


def type_hash(endpoint_info):
    """'RIHS01_...' of a TopicEndpointInfo ('' when the middleware does not report one)."""
    value = getattr(endpoint_info, 'topic_type_hash', None)
    if value is None or getattr(value, 'version', 0) < 1:
        return ''
    return str(value)


class StopSignal:
    """SIGINT and SIGTERM stop the work instead of raising, while in a `with` block.

    The work runs in loops that call wait() (the recorder's main loop, a
    player's threads); they stop at a clean point, so a signal never
    interrupts a half-written message.

    The handler takes no lock: it writes a byte into a pipe, and wait()
    selects on it.  A threading.Event would deadlock when the signal lands
    while the main thread is inside Event.wait() holding the event's lock
    (Python runs handlers between bytecodes, there too), which a loop of
    short waits such as the recorder's hits sooner or later.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signal_name = ''
        self._previous = {}
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)

    def _handle(self, signum, frame):
        self.signal_name = signal.Signals(signum).name
        self.set()

    def __enter__(self):
        self._previous = {s: signal.signal(s, self._handle) for s in self.SIGNALS}
        return self

    def __exit__(self, *exc):
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        os.close(self._read)
        os.close(self._write)
        return False

    def wait(self, timeout=None):
        """True when a signal came (or set() was called), at once or within timeout seconds."""
        readable, _, _ = select.select([self._read], [], [], timeout)  # retried after a signal (PEP 475)
        return bool(readable)

    def set(self):
        """Stop as if signalled (work that ended by itself); from any thread, any number of times."""
        try:
            os.write(self._write, b'!')  # never read: the pipe stays readable, every wait() returns True
        except BlockingIOError:  # the pipe is full of earlier stops: it is set already
            pass


def start_ros(tool, ros_args):
    """rclpy.init for a bag tool, signals left to StopSignal; False (said on stderr) when ROS cannot start."""
    try:
        rclpy.init(args=[tool] + ros_args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as e:  # noqa: BLE001 (rclpy's errors for bad --ros-args have no common base class)
        print(f'{tool}: cannot start ROS: {e}', file=sys.stderr)
        return False
    return True
