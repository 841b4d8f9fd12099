"""Start installed krpm_ros nodes as processes and talk to them: for the demo, benchmarks and tests.

Nodes are started from the install tree (lib/krpm_ros, where `ros2 run` finds them)
as separate processes, as a user would run them.
"""

import fcntl
import os
import queue
import signal
import subprocess
import tempfile
import threading
import time
from concurrent.futures import Future
from pathlib import Path

import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

from krpm_ros.nodes.message_loop import LoopGroup, never_called, take_all

CLOCK_TICKS = os.sysconf('SC_CLK_TCK')


def isolate_ros(domains):
    """Give this process, and the nodes it starts, a ROS 2 domain of their own on localhost only.

    So a test, demo or benchmark neither drives nor hears anybody else's nodes: another run
    beside it, or a robot on the network.  Call it before rclpy.init() and before starting nodes.

    Args:
        domains: ROS_DOMAIN_IDs to pick from; the first one no other process on this machine holds
            (a lock file per domain, held until this process exits), starting at one chosen by process
            id. A ROS_DOMAIN_ID already set is kept.
    """
    if 'ROS_DOMAIN_ID' not in os.environ:
        os.environ['ROS_DOMAIN_ID'] = str(_free_domain(domains))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


_held_domain_locks = []  # open lock files: a domain stays this process's while its file is locked


def _free_domain(domains):
    # Two runs that picked the same domain by process id would drive each other's nodes.
    folder = Path(tempfile.gettempdir()) / 'krpm_ros-domains'
    folder.mkdir(exist_ok=True)
    start = os.getpid() % len(domains)
    for domain in (domains[(start + k) % len(domains)] for k in range(len(domains))):
        lock = open(folder / f'{domain}.lock', 'w')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            continue
        _held_domain_locks.append(lock)
        return domain
    return domains[start]  # every one held: share one, as before the locks


def executable(name):
    """Path of an installed krpm_ros executable (AMENT_PREFIX_PATH/lib/krpm_ros/NAME)."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        path = Path(prefix) / 'lib' / 'krpm_ros' / name
        if path.is_file():
            return path
    raise FileNotFoundError(f'{name} is not installed: run scripts/setup.sh and source env.sh')


class NodeProcess:
    """A krpm_ros executable in its own process (command-line `cli`, ROS parameters); output to a log file.

    prefix: a command it runs under (e.g. `ip netns exec NAME`); env: its environment (default: ours).
    """

    def __init__(self, name, log_dir, namespace='', cli=(), prefix=(), env=None, **params):
        self.name = name
        args = [*prefix, str(executable(name)), *cli]
        if namespace or params:
            args.append('--ros-args')
        if namespace:
            args += ['-r', f'__ns:={namespace}']
        for key, value in params.items():
            args += ['-p', f'{key}:={_param_text(value)}']
        self.log_path = Path(log_dir) / f'{name}{namespace.replace("/", "_")}.log'
        self.log = open(self.log_path, 'w')
        self.process = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT, env=env)
        self.terminated = False

    def output(self):
        """What the node printed so far."""
        if not self.log.closed:
            self.log.flush()
        return self.log_path.read_text()

    def terminate(self):
        """Send SIGTERM, once: a second one that reaches the process while Python finalises (signal
        handlers back at their defaults) kills it (exit code -15) instead of its clean exit."""
        if self.process.poll() is None and not self.terminated:
            self.process.terminate()
            self.terminated = True

    def interrupt(self):
        """Send SIGINT (Ctrl-C) instead of SIGTERM, once: stop() then only waits for the exit."""
        if self.process.poll() is None and not self.terminated:
            self.process.send_signal(signal.SIGINT)
            self.terminated = True

    def stop(self, sig_timeout=5.0):
        """SIGTERM (unless sent already), then SIGKILL if it does not stop; returns the exit code."""
        if self.process.poll() is None:
            self.terminate()
            try:
                self.process.wait(sig_timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.log.close()
        return self.process.returncode


def _stat_fields(pid):
    """The fields of /proc/PID/stat after the command name (state first), as text."""
    return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()


def process_state(pid):
    """The kernel's one-letter state of a process: R running, S sleeping, T stopped (SIGSTOP), Z zombie..."""
    return _stat_fields(pid)[0]


def cpu_seconds(pid):
    """user + sys CPU time of a process so far, s."""
    fields = _stat_fields(pid)
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS


def memory_kib(pid):
    """(VmRSS, VmHWM) of a process, KiB: resident memory now and at its peak."""
    values = dict(line.split(':', 1) for line in Path(f'/proc/{pid}/status').read_text().splitlines() if ':' in line)
    return int(values['VmRSS'].split()[0]), int(values['VmHWM'].split()[0])


def _param_text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_param_text(v) for v in value) + ']'
    return str(value)


class MessageLog:
    """Keeps every message of a topic, with its arrival time: the callback of a subscription."""

    def __init__(self):
        self.messages = []
        self.times = []
        self.lock = threading.Lock()

    def __call__(self, msg):
        with self.lock:
            self.messages.append(msg)
            self.times.append(time.monotonic())

    def snapshot(self):
        """The messages so far."""
        with self.lock:
            return list(self.messages)

    def timed(self):
        """The messages so far and their arrival times (monotonic, s), as two lists of one length."""
        with self.lock:
            return list(self.messages), list(self.times)

    def last(self):
        """The newest message, or None."""
        with self.lock:
            return self.messages[-1] if self.messages else None

    def clear(self):
        """Forget the messages so far."""
        with self.lock:
            self.messages.clear()
            self.times.clear()


class Tap:
    """Every message of a topic with the middleware's send and receive times, taken in batches.

    Cheaper than a MessageLog at 1 kHz: no executor wakes up per message (its subscription is in a
    LoopGroup); call take() every few ms.  The queue is deep enough for a pause of `depth` messages.
    """

    def __init__(self, node, msg_type, topic, reliable=True, depth=5000):
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT)
        self.subscription = node.create_subscription(msg_type, topic, never_called, qos,
                                                     callback_group=LoopGroup())
        self.messages = []  # (message, source_timestamp ns, received_timestamp ns)

    def take(self):
        """Take what has arrived since the last call; returns how many."""
        taken = take_all(self.subscription)
        self.messages.extend((msg, info['source_timestamp'], info['received_timestamp']) for msg, info in taken)
        return len(taken)

    def clear(self):
        """Take and forget what has arrived."""
        self.take()
        self.messages.clear()


class RosClient:
    """A node of this process (test, demo, benchmark), spun in a background thread."""

    def __init__(self, name='krpm_test_client'):
        if not rclpy.ok():
            rclpy.init()
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._closing = threading.Event()
        self._on_spin_thread = queue.SimpleQueue()  # (function, Future): run between two spin_once calls
        self._action_clients = []
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._closing.is_set():
            while not self._on_spin_thread.empty():
                function, done = self._on_spin_thread.get()
                try:
                    done.set_result(function())
                except Exception as error:  # handed to the caller
                    done.set_exception(error)
            self.executor.spin_once(timeout_sec=0.05)

    def record(self, msg_type, topic, qos=10):
        """A MessageLog subscribed to `topic`."""
        log = MessageLog()
        self.node.create_subscription(msg_type, topic, log, qos)
        return log

    def record_sensor(self, msg_type, topic):
        """A MessageLog with sensor-data QoS (joint_states)."""
        return self.record(msg_type, topic, qos_profile_sensor_data)

    def tap(self, msg_type, topic, reliable=True, depth=5000):
        """A Tap of `topic` (reliable=False for sensor-data publishers such as joint_states)."""
        return Tap(self.node, msg_type, topic, reliable, depth)

    def action_client(self, action_type, name):
        """An rclpy ActionClient of this node, destroyed by close() once the spin thread has ended (destroyed
        while the executor iterates the node's waitables, it kills the spin thread).

        Made on the spin thread: ActionClient.__init__ adds itself to the node before it has its lock, and an
        executor counting the node's entities meanwhile dies of AttributeError '_lock' (ros2/rclpy#1589).
        """
        done = Future()
        self._on_spin_thread.put((lambda: ActionClient(self.node, action_type, name), done))
        client = done.result(timeout=30.0)
        self._action_clients.append(client)
        return client

    def call(self, srv_type, name, request, timeout=30.0):
        """Call a service and wait for the response (raises TimeoutError)."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f'service {name} not available')
            return call_client(client, request, timeout)
        finally:
            self.node.destroy_client(client)

    def close(self):
        """Stop spinning, then destroy the node (the spin thread has ended: nothing uses it any more)."""
        self._closing.set()
        self.thread.join(5.0)
        self.executor.shutdown()
        for client in self._action_clients:
            client.destroy()
        self.node.destroy_node()


def call_client(client, request, timeout=30.0):
    """Send a request with an rclpy Client (of a spun node) and wait for the response (raises TimeoutError)."""
    answered = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _: answered.set())
    if not answered.wait(timeout):
        client.remove_pending_request(future)
        raise TimeoutError(f'service {client.srv_name} did not answer in {timeout} s')
    return future.result()


def subscribed(node, topic, subscriber):
    """True when `node` sees that the node named `subscriber` has a subscription to `topic`."""
    return any(info.node_name == subscriber for info in node.get_subscriptions_info_by_topic(topic))


def published(node, topic, publisher):
    """True when `node` sees that the node named `publisher` has a publisher on `topic`."""
    return any(info.node_name == publisher for info in node.get_publishers_info_by_topic(topic))


def wait_for(predicate, timeout, message, period=0.01):
    """Wait until predicate() is true; AssertionError with `message` on timeout.

    message: the text, or a function that returns it, called on timeout to describe the state then."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(period)
    raise AssertionError(f'timed out after {timeout} s: {message() if callable(message) else message}')
