"""Achieved rrl_node loop rate and CPU use, with mock_arm_node, at several loop rates.

    source env.sh && python bench/node_loop_rate.py [--rates 100 500 1000] [--mock-rate 500] [--seconds 10]

Prints, per rate: the loop rate reported in ~/status (median, min over the run)
and the CPU share of each node process (user + sys over the run).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
from ros_support import NodeProcess, RosClient, wait_for  # noqa: E402  (sets the ROS environment)

from krpm_interfaces.msg import Status  # noqa: E402


def cpu_seconds(pid):
    """user + sys CPU time of a process, s."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rates', type=float, nargs='+', default=[100.0, 500.0, 1000.0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--mock-rate', type=float, default=500.0, help='joint_states rate of the mock arm, Hz')
    args = parser.parse_args()
    logs = Path('/tmp/krpm_bench_logs')
    logs.mkdir(exist_ok=True)
    client = RosClient('krpm_bench')
    status = client.record(Status, '/rrl_node/status')
    mock = NodeProcess('mock_arm_node', logs, rate=args.mock_rate)
    print(f"{'rate Hz':>8} {'median Hz':>10} {'min Hz':>8} {'rrl CPU':>8} {'mock CPU':>9}")
    for rate in args.rates:
        rrl = NodeProcess('rrl_node', logs, rate=rate)
        wait_for(lambda: status.last() is not None and status.last().loop_rate > 0, 30, 'rrl_node did not start')
        time.sleep(2.0)  # let the one-second rate window fill
        status.clear()
        cpu0 = cpu_seconds(rrl.process.pid), cpu_seconds(mock.process.pid)
        t0 = time.monotonic()
        time.sleep(args.seconds)
        elapsed = time.monotonic() - t0
        cpu1 = cpu_seconds(rrl.process.pid), cpu_seconds(mock.process.pid)
        rates = np.array([m.loop_rate for m in status.snapshot()])
        print(f'{rate:8.0f} {np.median(rates):10.1f} {rates.min():8.1f} '
              f'{(cpu1[0] - cpu0[0]) / elapsed:8.0%} {(cpu1[1] - cpu0[1]) / elapsed:9.0%}', flush=True)
        rrl.stop()
        status.clear()
    mock.stop()
    client.close()


if __name__ == '__main__':
    main()
