"""Load: 10 arms at once, each an rrl_node + mock_arm_node pair in its own namespace, all at 100 Hz.

Each rrl_node servos a hand twist streamed by this test for WINDOW seconds.  Measured per
pair: the control loop's achieved rate (~/status loop_rate, over each last second), the
share of its 100 Hz periods missed (rclpy skips a timer period it could not serve), the
worst 1-s rate, and whether the hand moved at the commanded speed.  20 node processes
share this machine's 2 cores with this test (and, in CI, with whatever else runs).
"""

import os
import time

import numpy as np
import pytest

from conftest import CONFIG, deg
from ros_support import SLOW_SHARE, NodeProcess, RosClient, twist, wait_for

from geometry_msgs.msg import TwistStamped  # noqa: E402 (ros_support sets the environment)
from std_msgs.msg import Float64MultiArray
from krpm_interfaces.msg import Status
from krpm_interfaces.srv import MoveTo

from krpm_ros.core.arm_file import load_arm
from krpm_ros.nodes.conversions import pose_to_msg
from krpm_ros.core.kinematics import forward_kinematics, planar_pose, task_vector
from krpm_ros.core.status import Code
from krpm_ros.harness.processes import CLOCK_TICKS, cpu_seconds

ARM_FILE = str(CONFIG / 'krpm4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)  # hand at (2, -2, 0)
PAIRS = 10
RATE = 100.0
WINDOW = 10.0  # s of measurement
SPEED = 0.04  # m/s along +X
# Checked whatever the machine's load (a robot computer is never idle): every hand follows the twist, never
# faster, slower only by the stalls that stop it (a process paused past joint_state_timeout or the mock's
# command_timeout), no pair starves, and a slow loop says SLOW_LOOP: a loop below SLOW_SHARE (90%) of `rate`
# (README's status table), required of every pair whose mean rate over the window is below it (not of each
# ~/status: the node judges only windows over 0.5 s, which a status does not show).  How many periods ten
# pairs miss depends on what the machine has spare; the README promises no rate for them (a pair's CPU is a
# benchmark's figure), so the test prints the share missed and the CPU, and asserts none of it.
STARVED = 0.05  # no pair's loop may run below 5% of its rate


def machine_times():
    """(busy, steal, total) jiffies of all cores from /proc/stat."""
    with open('/proc/stat') as f:
        values = [int(v) for v in f.readline().split()[1:]]
    user, nice, system, idle, iowait, irq, softirq, steal = values[:8]
    return user + nice + system + irq + softirq, steal, sum(values[:8])


@pytest.fixture(scope='module')
def arms(tmp_path_factory):
    logs = tmp_path_factory.mktemp('load_logs')
    procs = []
    for k in range(PAIRS):
        ns = f'/arm{k}'
        procs.append(NodeProcess('mock_arm_node', logs, namespace=ns, arm_file=ARM_FILE, rate=RATE,
                                 command_timeout=0.3))
        procs.append(NodeProcess('rrl_node', logs, namespace=ns, arm_file=ARM_FILE, rate=RATE))
    client = RosClient('krpm_load_test')
    client.statuses = [client.record(Status, f'/arm{k}/rrl_node/status') for k in range(PAIRS)]
    client.twists = [client.node.create_publisher(TwistStamped, f'/arm{k}/rrl_node/twist_cmd', 10)
                     for k in range(PAIRS)]
    # with the middleware's send times: what was published in a window, however late it is delivered
    client.status_taps = [client.tap(Status, f'/arm{k}/rrl_node/status') for k in range(PAIRS)]
    client.command_taps = [client.tap(Float64MultiArray, f'/arm{k}/velocity_controller/commands')
                           for k in range(PAIRS)]
    client.logs = logs
    try:
        wait_for(lambda: all(s.last() is not None and s.last().code != Code.NO_JOINT_STATE
                             for s in client.statuses), 120,
                 lambda: 'not all pairs came up:\n' + '\n'.join(
                     f'arm{k}: {None if s.last() is None else s.last().message}; exit codes (None: running): '
                     f'mock {mock.process.poll()}, rrl_node {rrl.process.poll()}; its log ends {rrl.output()[-300:]!r}'
                     for k, (s, mock, rrl) in enumerate(zip(client.statuses, procs[0::2], procs[1::2]))
                     if s.last() is None or s.last().code == Code.NO_JOINT_STATE))
        client.procs = procs
        client.move_to = [client.node.create_client(MoveTo, f'/arm{k}/rrl_node/move_to') for k in range(PAIRS)]
        assert all(c.wait_for_service(30) for c in client.move_to)
        yield client
    finally:
        client.close()
        for p in procs:  # all at once: one by one, 20 processes take half a minute to stop here
            p.terminate()
        codes = [p.stop() for p in procs]
        # A node that takes over 5 s to stop under this load is killed (-9): reported, not failed
        # (test_nodes checks the clean exit of one pair).  A node that crashed (a traceback in its log)
        # fails the test.
        odd = [(p.log_path.name, c) for p, c in zip(procs, codes) if c != 0]
        if odd:
            print(f'exit codes other than 0: {odd}')
        crashed = [p.output() for p in procs if 'Traceback' in p.output()]
        assert not crashed, crashed


def hands_x(ros):
    """Hand X of every arm now: the first point of a plan-only move_to starts at the current joints."""
    request = MoveTo.Request(target=pose_to_msg(*planar_pose(3, 0, 0)), steps=80, execute=False)
    futures = [client.call_async(request) for client in ros.move_to]
    wait_for(lambda: all(f.done() for f in futures), 30, 'move_to not answered')
    return [task_vector(ARM, forward_kinematics(ARM, np.array(f.result().trajectory.points[0].positions)))[0]
            for f in futures]


def test_ten_arms_at_100_hz(arms):
    ros = arms
    x0 = hands_x(ros)
    for s in ros.statuses:
        s.clear()
    cpu0, machine0 = [cpu_seconds(p.process.pid) for p in ros.procs], machine_times()
    start = time.monotonic()
    end = start + WINDOW
    while time.monotonic() < end:
        for pub in ros.twists:
            pub.publish(twist(x=SPEED))
        time.sleep(0.05)
    cpu1, machine1 = [cpu_seconds(p.process.pid) for p in ros.procs], machine_times()
    elapsed = time.monotonic() - start
    time.sleep(0.5)  # the twists go stale: the arms stop
    x1 = hands_x(ros)
    cores = np.subtract(cpu1, cpu0) / elapsed  # per process, mock then rrl_node per pair
    busy, steal, total = np.subtract(machine1, machine0)
    rows = []
    for k, recorder in enumerate(ros.statuses):
        statuses, times = recorder.timed()
        inside = [s for s, t in zip(statuses, times) if start + 1.0 <= t <= end]  # whole seconds in the window
        rates = np.array([s.loop_rate for s in inside])
        slow_said = any(s.code == Code.SLOW_LOOP for s in inside)
        rows.append((k, rates.mean(), rates.min(), 1.0 - rates.mean() / RATE, (x1[k] - x0[k]) / WINDOW,
                     cores[2 * k], cores[2 * k + 1], slow_said))
    missed = np.array([r[3] for r in rows])
    used = cores.sum()
    need = used / (1.0 - missed.mean())  # cores the 20 processes would take at the full rate
    ncpu = os.cpu_count()
    others = busy / total * ncpu - used  # cores the rest of the machine took meanwhile (this test among them)
    print(f'\n{PAIRS} pairs at {RATE:g} Hz for {WINDOW:g} s (rrl_node loop rate from ~/status):')
    print('arm  mean Hz  worst 1-s Hz  missed  hand m/s  mock cores  rrl cores  SLOW_LOOP said')
    for k, mean, worst, share, speed, mock_cores, rrl_cores, said in rows:
        print(f'{k:3d}  {mean:7.1f}  {worst:12.1f}  {share:6.1%}  {speed:8.4f}  {mock_cores:10.3f}  {rrl_cores:9.3f}  '
              f'{said}')
    print(f'missed on average {missed.mean():.1%}, worst pair {missed.max():.1%}; the 20 processes used {used:.2f} '
          f'cores, would need {need:.2f} at {RATE:g} Hz; machine ({ncpu} cores) busy {busy / total:.0%}, '
          f'{others:.2f} cores of it others, stolen by the hypervisor {steal / total:.0%}')
    for k, mean, worst, share, speed, *_ in rows:
        # Never faster than commanded; slower only where a stall longer than a timeout stopped it (safe).
        assert speed <= 1.1 * SPEED, f'arm{k}: the hand went faster than the twist'
        assert speed >= 0.5 * SPEED, f'arm{k}: the hand did not follow the twist'
        assert mean >= STARVED * RATE, f'arm{k} starved'
    for k, mean, worst, share, *_, said in rows:
        if mean < SLOW_SHARE * RATE:  # a loop this slow for seconds must have said so
            assert said, f'arm{k} ran at {mean:.1f} Hz without SLOW_LOOP in ~/status'


KILL_WINDOW = 8.0  # s of twists before the kills and after them
KEPT = 0.2  # the rates of the pairs left may fall by this share at most (on a saturated machine they rise: a pair
# fewer leaves them more of it)
# s after the kills before the window after them: Fast DDS's shared-memory health check may stall a
# survivor's delivery for up to healthy_check_timeout_ms (1 s) per dead peer (README, SIGKILL), and three die
TRANSIENT = 3 * 1.0 + 1.0
LONGEST_GAP = 3.0  # s: no survivor's commands stop for longer, the transient included


def outside_cpu(ros):
    """CPU seconds the machine has spent so far outside the pairs' processes and this one (another test run,
    a busy core), from /proc/stat and each process's own times."""
    ours = [p.process.pid for p in ros.procs if p.process.poll() is None] + [os.getpid()]
    return machine_times()[0] / CLOCK_TICKS - sum(cpu_seconds(pid) for pid in ours)


def pair_rates(ros, pairs, speed, transient=0.0):
    """Twist the pairs along X for `transient` + KILL_WINDOW s: ({pair: (status messages a second, velocity
    commands a second, the longest gap between two commands, s)}, the rates over the last KILL_WINDOW s; the
    share of the machine's cores that other processes took over that window).

    Counted by the middleware's send times, taken half a second after the window: a message delivered
    late still counts, one never delivered does not.
    """
    for k in pairs:
        ros.status_taps[k].clear()
        ros.command_taps[k].clear()
    begin = time.time_ns()
    start = begin + int(transient * 1e9)
    end = start + int(KILL_WINDOW * 1e9)
    outside = None
    while time.time_ns() < end:
        if outside is None and time.time_ns() >= start:
            outside = outside_cpu(ros)
        for k in pairs:
            ros.twists[k].publish(twist(x=speed))
            ros.status_taps[k].take()
            ros.command_taps[k].take()
        time.sleep(0.05)
    outside = (outside_cpu(ros) - outside) / (os.cpu_count() * KILL_WINDOW)
    time.sleep(0.5)
    rates = {}
    for k in pairs:
        sent = []
        for tap in (ros.status_taps[k], ros.command_taps[k]):
            tap.take()
            sent.append(np.array([t for _, t, _ in tap.messages if t < end]))
        commands = np.sort(np.concatenate([[begin], sent[1], [end]]))
        rates[k] = (*(np.count_nonzero(times >= start) / KILL_WINDOW for times in sent),
                    np.diff(commands).max() * 1e-9)
    return rates, outside


def test_a_killed_pair_does_not_silence_the_others(arms):
    """README, SIGKILL: arm0's mock_arm_node and rrl_node, and an eleventh rrl_node while it compiles (an
    empty NUMBA_CACHE_DIR), killed with SIGKILL on Fast DDS's default transports (shared memory on one host):
    from TRANSIENT s after the kills the other nine pairs keep their ~/status and command rates (none falls by more
    than KEPT of what it was before, and by the share of the cores other processes took on top, which on a
    shared machine the kill does not decide), and none of them stops commanding for over LONGEST_GAP s meanwhile."""
    ros = arms
    left = range(1, PAIRS)
    before, outside_before = pair_rates(ros, left, SPEED)
    compiling = NodeProcess('rrl_node', ros.logs, namespace='/victim',
                            env={**os.environ, 'NUMBA_CACHE_DIR': str(ros.logs / 'victim_numba')})
    victim_status = ros.record(Status, '/victim/rrl_node/status')
    try:
        wait_for(lambda: victim_status.last() is not None and victim_status.last().message.startswith(
            'compiling the core'), 60, lambda: f'the eleventh rrl_node does not say it compiles:\n{compiling.output()}')
        for process in (compiling, *ros.procs[:2]):  # it, arm0's mock and rrl_node
            process.process.kill()
            process.process.wait()
    finally:
        compiling.stop()
    after, outside_after = pair_rates(ros, left, -SPEED, TRANSIENT)
    taken = max(outside_after - outside_before, 0.0)
    print(f'\nother processes took {outside_before:.0%} of the cores before the kills, {outside_after:.0%} after')
    print('status and command rates (1/s) of the pairs left, before and after the kills; the longest gap:')
    for k in left:
        print(f'arm{k}: status {before[k][0]:5.1f} -> {after[k][0]:5.1f}, commands {before[k][1]:6.1f} -> '
              f'{after[k][1]:6.1f}, gap {before[k][2]:.3f} -> {after[k][2]:.3f} s')
    for k in left:
        for what, was, now in (('status', before[k][0], after[k][0]), ('commands', before[k][1], after[k][1])):
            assert was > 0 and now >= (1.0 - KEPT - taken) * was, (
                f'arm{k} {what}: {was:.1f}/s before, {now:.1f}/s after (other processes took {taken:.0%} more)')
        assert after[k][2] <= LONGEST_GAP, f'arm{k}: no command for {after[k][2]:.2f} s after the kills'
