"""mock_arm_node and rrl_node as separate processes, rrl_node driven by a twist stream: for the node benchmarks.

The twist is a slow back-and-forth of the hand along X (5 cm/s peak, 4 s period), so every
control tick solves the RRL (eq. 8) with the weights of the default algorithm, and the arm
stays far from its limits and singularities however long it runs.
"""

import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
from ros_support import NodeProcess, RosClient, wait_for  # noqa: E402,F401  (sets the ROS environment first)

from geometry_msgs.msg import TwistStamped  # noqa: E402
from krpm_interfaces.msg import Status  # noqa: E402

from krpm_ros.harness.processes import cpu_seconds, memory_kib  # noqa: E402

LOGS = Path('/tmp/krpm_bench_logs')
TWIST_PERIOD = 0.02  # s between twist messages (command_timeout is 0.25 s)


def rrl_status(client):
    """The client's recorder of rrl_node's ~/status (one per client, for every rig it runs in turn)."""
    if not hasattr(client, 'status'):
        client.status = client.record(Status, '/rrl_node/status')
    return client.status


class TwistStream:
    """The bench's hand command on rrl_node's ~/twist_cmd (see the module's docstring): drive() publishes the
    next twist when due; call it every few ms."""

    def __init__(self, client):
        if not hasattr(client, 'twist_pub'):  # one per client, for every rig it runs in turn
            client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        self.pub = client.twist_pub
        self.started, self.next_twist = time.monotonic(), 0.0
        self.msg = TwistStamped()  # frame_id '': the arm's base frame, whichever arm

    def drive(self):
        now = time.monotonic()
        if now >= self.next_twist:
            self.msg.twist.linear.x = 0.05 * math.sin(2 * math.pi * (now - self.started) / 4.0)
            self.pub.publish(self.msg)
            self.next_twist = now + TWIST_PERIOD


class NodeRig:
    """The two nodes at `rate` Hz (mock_arm_node publishes joint_states at it, rrl_node's loop runs at it).

    drive(): publish the next twist when due; call it every few ms.  prefix: e.g. taskset for both.
    """

    def __init__(self, client, rate, mock_rate=None, prefix=(), twist=True, mock_params=None, rrl_cli=(),
                 **rrl_params):
        LOGS.mkdir(exist_ok=True)
        self.client = client
        self.twist, self.stream = twist, TwistStream(client)  # the publisher too when not driven (bench/soak.py's)
        self.status = rrl_status(client)
        self.status.clear()
        self.mock = NodeProcess('mock_arm_node', LOGS, prefix=prefix, rate=float(mock_rate or rate),
                                **(mock_params or {}))
        self.rrl = NodeProcess('rrl_node', LOGS, cli=rrl_cli, prefix=prefix, rate=float(rate), **rrl_params)

    def wait_until_up(self, timeout=30.0):
        def up():
            if self.rrl.process.poll() is not None or self.mock.process.poll() is not None:
                raise RuntimeError(f'a node stopped:\n{self.rrl.output()}\n{self.mock.output()}')
            return self.status.last() is not None and self.status.last().code != 7  # 7: NO_JOINT_STATE
        wait_for(up, timeout, lambda: f'nodes did not come up:\n{self.rrl.output()}\n{self.mock.output()}')

    def drive(self):
        if self.twist:
            self.stream.drive()

    def run(self, seconds, taps=(), every=0.002, report=None):
        """Drive for `seconds`, taking the taps' messages every `every` s; report(elapsed) once a second."""
        start = time.monotonic()
        next_report = start + 1.0
        while (now := time.monotonic()) < start + seconds:
            self.drive()
            for tap in taps:
                tap.take()
            if report and now >= next_report:
                report(now - start)
                next_report += 1.0
            time.sleep(every)
        for tap in taps:
            tap.take()

    def pids(self):
        return {'rrl_node': self.rrl.process.pid, 'mock_arm_node': self.mock.process.pid}

    def cpu(self):
        """user + sys CPU seconds of each node so far."""
        return {name: cpu_seconds(pid) for name, pid in self.pids().items()}

    def memory(self):
        """(VmRSS, VmHWM) KiB of each node."""
        return {name: memory_kib(pid) for name, pid in self.pids().items()}

    def stop(self):
        """Stop both (SIGTERM); their exit codes."""
        return {'rrl_node': self.rrl.stop(), 'mock_arm_node': self.mock.stop()}
