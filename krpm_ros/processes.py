"""Start installed krpm_ros nodes as processes and talk to them: for the demo, benchmarks and tests.

Nodes are started from the install tree (lib/krpm_ros, where `ros2 run` finds them)
as separate processes, as a user would run them.
"""

import os
import subprocess
import threading
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data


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

    def output(self):
        """What the node printed so far."""
        if not self.log.closed:
            self.log.flush()
        return self.log_path.read_text()

    def stop(self, sig_timeout=5.0):
        """SIGTERM, then SIGKILL if it does not stop; returns the exit code."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(sig_timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.log.close()
        return self.process.returncode


def _param_text(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (list, tuple)):
        return '[' + ','.join(_param_text(v) for v in value) + ']'
    return str(value)


class Recorder:
    """Keeps every message of a topic, with its arrival time."""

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


class RosClient:
    """A node of this process (test, demo, benchmark), spun in a background thread."""

    def __init__(self, name='krpm_test_client'):
        if not rclpy.ok():
            rclpy.init()
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._closing = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._closing.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def record(self, msg_type, topic, qos=10):
        """A Recorder subscribed to `topic`."""
        recorder = Recorder()
        self.node.create_subscription(msg_type, topic, recorder, qos)
        return recorder

    def record_sensor(self, msg_type, topic):
        """A Recorder with sensor-data QoS (joint_states)."""
        return self.record(msg_type, topic, qos_profile_sensor_data)

    def call(self, srv_type, name, request, timeout=30.0):
        """Call a service and wait for the response (raises TimeoutError)."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise TimeoutError(f'service {name} not available')
            future = client.call_async(request)
            deadline = time.monotonic() + timeout
            while not future.done():
                if time.monotonic() > deadline:
                    raise TimeoutError(f'service {name} did not answer in {timeout} s')
                time.sleep(0.005)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self):
        """Stop spinning, then destroy the node (the spin thread has ended: nothing uses it any more)."""
        self._closing.set()
        self.thread.join(5.0)
        self.executor.shutdown()
        self.node.destroy_node()


def subscribed(node, topic, subscriber):
    """True when the node named `subscriber` has a subscription to `topic`."""
    return any(info.node_name == subscriber for info in node.get_subscriptions_info_by_topic(topic))


def wait_for(predicate, timeout, message, period=0.01):
    """Wait until predicate() is true; AssertionError with `message` on timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(period)
    raise AssertionError(f'timed out after {timeout} s: {message}')
