"""rrl_node's control loop with mock_arm_node, both as processes: achieved rate, latency, CPU.

    source env.sh && python bench/node_latency.py [--rates 100 500 1000] [--seconds 30] [--repeat 1]
        [--taskset CPUS] [--rt PRIORITY] [--idle] [--busy] [--arm-file panda.yaml] [--obstacles 10] [--udp]
        [--json out/bench/node_latency.json]

For each rate R, mock_arm_node publishes joint_states at R Hz and rrl_node runs its loop at
`rate` R while a twist stream (bench/node_rig.py) keeps it solving the RRL every tick.
The bench taps both topics off its executor and reads the middleware's timestamps:
- latency: a joint_states message is stamped when mock_arm_node publishes it; the
  ~/joint_command computed from it carries that stamp, and the middleware stamps the
  command when rrl_node publishes it (source timestamp).  latency = command sent - joint_states
  stamp: transport in, wake-up, take, RRL step, publish.  "at bench" adds the way back to
  this process (its reception time).  Same machine, same system clock.
- in node: rrl_node's own figures, logged when it stops: joint_states received by its
  middleware -> command published, and the part of it after the loop thread woke up
  ("compute": take, RRL step, publish); the rest is the wake-up (scheduler, GIL).
- achieved rate: commands per second; "computed" = share of the joint_states messages
  published in the window that got a command of their own; the loop rate rrl_node reports
  in ~/status (median, min).
- CPU: user + sys of each node, share of one core, over a window of its own before the taps
  exist (nothing of the bench on the hot topics, as deployed: the pair, the twist stream,
  ~/status); per message: rrl_node's per tick (its loop rate in ~/status), the mock's per step.
- cores stolen: on a virtual machine, the CPU time its host gave other guests over both windows
  (steal, /proc/stat); with a busy host every other figure is worse, so read them beside it.
With --repeat N every figure is the median over N runs with min and max beside it.
--idle: no twist, so rrl_node only sends zero rates (no RRL solve): the node's own cost.
--busy: a process spins the whole time (one core busy, the nodes not pinned), for the
target under load: 500 Hz held in >= 98% of the periods with a p99 latency <= 2 ms.
--arm-file: both nodes on another arm (default: the paper's, which checks no self pairs); the Panda's 10
self pairs are then checked every tick (check_collisions is on by default).
--obstacles N: N primitives on collision_object, scattered about the arm's links as bench/core_bench.py times
them (bench/scene.py), so each tick checks every link against them too.
--udp: every node over UDP only, as the README's advice for nodes that may be killed (its CPU beside
shared memory's: the section node_latency_udp beside node_latency).
Nothing else of the bench runs during the window except this process (taking messages every 2 ms).
"""

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from node_rig import NodeRig, RosClient, wait_for  # noqa: E402  (sets the ROS environment first)
from report import (OUT, add_json_option, over_runs, print_table, progress, spread, stolen_seconds,  # noqa: E402
                    summary, write_json)

from scene import collision_object, scatter  # noqa: E402  (bench/scene.py)
from sensor_msgs.msg import JointState  # noqa: E402

from krpm_ros.core.arm_file import find_arm_file, load_arm  # noqa: E402

WARMUP = 3.0  # s before the window: discovery settled, the loop-rate window of ~/status full


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def analyse(commands, joint_states, statuses, seconds, cpu):
    """The figures of one window from the tapped (msg, sent ns, received ns) lists."""
    first = {}  # joint_states stamp -> (sent, received) of the first command computed from it
    for msg, sent, received in commands:
        first.setdefault(stamp_ns(msg), (sent, received))
    published = {stamp_ns(msg): received for msg, _, received in joint_states}
    stamps = np.array(sorted(first))
    sent = np.array([first[s][0] for s in stamps])
    received = np.array([first[s][1] for s in stamps])
    transport = np.array([received_ns - s for s, received_ns in published.items()])
    rates = [m.loop_rate for m in statuses]
    return {
        'commands_per_s': len(commands) / seconds,
        'joint_states_per_s': len(joint_states) / seconds,
        'computed_share': len(set(first) & set(published)) / max(len(published), 1),
        'status_loop_rate': summary(rates),
        'latency_ms': summary(sent - stamps, 1e-6),
        'latency_at_bench_ms': summary(received - stamps, 1e-6),
        'joint_states_transport_ms': summary(transport, 1e-6),
        'cpu_share': cpu,
    }


def one_run(client, rate, seconds, prefix, twist=True, arm_file=None, obstacles=0):
    """Two windows of `seconds`: the CPU with nothing of the bench on the hot topics (as deployed: only the
    pair, the twist stream and ~/status), then the latency with this process tapping both topics."""
    arm = {'arm_file': arm_file} if arm_file else {}
    rig = NodeRig(client, rate, prefix=prefix, twist=twist, mock_params=arm, **arm)
    taps = ()
    try:
        rig.wait_until_up()
        if obstacles:
            publish_scene(client, load_arm(find_arm_file(arm_file or '')), obstacles)
        rig.run(WARMUP)
        rig.status.clear()
        cpu0, t0, stolen0 = rig.cpu(), time.monotonic(), stolen_seconds()
        def cpu_report(elapsed):
            if int(elapsed) % 5 == 0:
                progress(f'{rate:g} Hz, CPU: {elapsed:.0f}/{seconds:g} s')
        rig.run(seconds, report=cpu_report)
        elapsed = time.monotonic() - t0
        cpu = {name: (value - cpu0[name]) / elapsed for name, value in rig.cpu().items()}
        ticks = float(np.median([m.loop_rate for m in rig.status.snapshot()]))  # rrl_node's own count, per s
        # A tap on each topic: ~/joint_command is published only while someone subscribes
        taps = (client.tap(JointState, '/rrl_node/joint_command'), client.tap(JointState, '/joint_states',
                                                                              reliable=False))
        wait_for(lambda: taps[0].take() > 0, 10, 'no ~/joint_command: its tap was not discovered')
        rig.run(WARMUP, taps)
        for tap in taps:
            tap.clear()
        rig.status.clear()
        t1 = time.monotonic()
        commands, joint_states = taps

        def report(elapsed):
            if int(elapsed) % 5 == 0:
                progress(f'{rate:g} Hz, latency: {elapsed:.0f}/{seconds:g} s, {len(commands.messages)} commands')
        rig.run(seconds, taps, report=report)
        result = analyse(commands.messages, joint_states.messages, rig.status.snapshot(), time.monotonic() - t1,
                         cpu)
        # CPU per message: rrl_node per command tick (its joint_states takes included),
        # the mock per integration step (one joint_states each, at `rate`)
        result['rrl_us_per_command'] = cpu['rrl_node'] / max(ticks, 1.0) * 1e6
        result['mock_us_per_step'] = cpu['mock_arm_node'] / rate * 1e6
        result['cores_stolen'] = (stolen_seconds() - stolen0) / (time.monotonic() - t0)  # both windows
    finally:
        codes = rig.stop()
        for tap in taps:
            client.node.destroy_subscription(tap.subscription)
    result['exit_codes'] = codes
    result['in_node_ms'] = in_node_latency(rig.rrl.output())
    return result


def publish_scene(client, arm, count):
    """`count` obstacles on collision_object (reliable, as MoveIt publishes the scene), taken by rrl_node."""
    from rclpy.duration import Duration
    from krpm_interfaces.msg import CollisionObject
    scene = client.node.create_publisher(CollisionObject, '/collision_object', 100)
    wait_for(lambda: scene.get_subscription_count() > 0, 10, 'rrl_node does not subscribe to collision_object')
    scene.publish(collision_object(arm, *scatter(arm, count)))
    if not scene.wait_for_all_acked(Duration(seconds=10)):
        raise RuntimeError('rrl_node did not take the obstacles on collision_object')


def in_node_latency(log):
    """p50, p99, max of joint_states received -> command published, and of woken -> published (the
    compute part), as rrl_node logs them when it stops."""
    found = re.search(r'p50 ([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms; of which woken -> published: '
                      r'p50 ([\d.]+) ms, p99 ([\d.]+) ms, max ([\d.]+) ms', log)
    keys = ('median', 'p99', 'max', 'compute_median', 'compute_p99', 'compute_max')
    return dict(zip(keys, map(float, found.groups()))) if found else dict.fromkeys(keys, float('nan'))


# The targets: (figure, rate it applies to (None: every rate), bound, 'max' or 'min')
TARGETS = [('rrl_us_per_command', None, 250.0, 'max'),  # 100 us per joint_states taken + 150 us per command
           ('mock_us_per_step', None, 100.0, 'max'),
           ('computed_share', '1000', 0.99, 'min'),
           ('latency_p99_ms', '1000', 1.0, 'max')]
BUSY_TARGETS = [('computed_share', '500', 0.98, 'min'), ('latency_p99_ms', '500', 2.0, 'max')]
# Another arm (--arm-file; the Panda: 7 joints and its self pairs checked every tick): every period computed
ARM_TARGETS = [('computed_share', '500', 0.99, 'min')]


def print_targets(figures, targets):
    """Each figure that has a target, beside it (medians over the runs): a quiet machine is what they are for."""
    rows = []
    for name, rate, bound, kind in targets:
        for r, figure in figures.items():
            if rate in (None, r):
                value = figure['summary'][name]['median']
                met = value <= bound if kind == 'max' else value >= bound
                rows.append([f'{r} Hz', name, f'{value:.3g}', f"{'<=' if kind == 'max' else '>='} {bound:g}",
                             'yes' if met else 'NO'])
    if len(figures) > 1:  # the cost of one more message: CPU between the lowest and highest rate, fixed costs apart
        low, high = (figures[r]['summary'] for r in (min(figures, key=float), max(figures, key=float)))
        for node, per in (('rrl', 'commands_per_s'), ('mock', 'joint_states_per_s')):
            extra = high[f'{node}_cpu']['median'] - low[f'{node}_cpu']['median']
            messages = high[per]['median'] - low[per]['median']
            rows.append(['between', f'{node} marginal us/message', f'{extra / max(messages, 1e-9) * 1e6:.3g}',
                         '<= 250' if node == 'rrl' else '<= 100', ''])
    print('\nagainst the targets (measured on this machine with its load; see machine in the JSON)')
    print_table(['rate', 'figure', 'measured', 'target', 'met'], rows)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rates', type=float, nargs='+', default=[100.0, 500.0, 1000.0], help='loop rates, Hz')
    parser.add_argument('--seconds', type=float, default=30.0, help='length of the measured window per run')
    parser.add_argument('--repeat', type=int, default=1, help='runs per rate (figures: median [min, max])')
    parser.add_argument('--taskset', metavar='CPUS', help='run both nodes under taskset -c CPUS (e.g. 1)')
    parser.add_argument('--rt', type=int, metavar='PRIORITY',
                        help='run both nodes with SCHED_FIFO at PRIORITY (chrt -f; as a deployed controller '
                             'would run; needs the right to)')
    parser.add_argument('--idle', action='store_true', help='no twist: zero rates, no RRL solve (node overhead)')
    parser.add_argument('--busy', action='store_true', help='a process keeps one core busy the whole time')
    parser.add_argument('--arm-file', help='the arm file of both nodes (default: the paper\'s 4-joint arm)')
    parser.add_argument('--obstacles', type=int, default=0, help='primitives on collision_object (default: none)')
    parser.add_argument('--udp', action='store_true',
                        help='every node over UDP only (FASTDDS_BUILTIN_TRANSPORTS=UDPv4), not shared memory')
    add_json_option(parser, 'node_latency')
    args = parser.parse_args()
    if args.json == OUT / 'node_latency.json' and (args.arm_file or args.udp):  # its own section in docs/
        args.json = OUT / ('node_latency_udp.json' if args.udp else f'node_latency_{Path(args.arm_file).stem}.json')
    if args.udp:  # the nodes and this process's client inherit it
        os.environ['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
    prefix = (('taskset', '-c', args.taskset) if args.taskset else ()) + (('chrt', '-f', str(args.rt)) if args.rt else ())
    # One core kept busy the whole time, at the nodes' priority (not niced): they take their share from it.
    spinner = subprocess.Popen([sys.executable, '-c', 'while True: pass']) if args.busy else None
    client = RosClient('krpm_bench')
    runs = {rate: [] for rate in args.rates}
    try:
        for k in range(args.repeat):
            for rate in args.rates:
                progress(f'run {k + 1}/{args.repeat}: {rate:g} Hz for {args.seconds:g} s')
                runs[rate].append(one_run(client, rate, args.seconds, prefix, not args.idle, args.arm_file,
                                          args.obstacles))
    finally:
        client.close()
        if spinner is not None:
            spinner.kill()

    rows, figures = [], {}
    for rate, results in runs.items():
        def field(path):  # one figure of every run: median [min, max] over the runs
            return over_runs([{'value': r[path[0]] if len(path) == 1 else r[path[0]][path[1]]} for r in results],
                             'value')
        f = {
            'commands_per_s': field(['commands_per_s']),
            'computed_share': field(['computed_share']),
            'status_loop_rate_median': field(['status_loop_rate', 'median']),
            'status_loop_rate_min': field(['status_loop_rate', 'min']),
            'latency_p50_ms': field(['latency_ms', 'median']),
            'latency_p99_ms': field(['latency_ms', 'p99']),
            'latency_max_ms': field(['latency_ms', 'max']),
            'latency_at_bench_p50_ms': field(['latency_at_bench_ms', 'median']),
            'latency_at_bench_p99_ms': field(['latency_at_bench_ms', 'p99']),
            'in_node_p50_ms': field(['in_node_ms', 'median']),
            'in_node_p99_ms': field(['in_node_ms', 'p99']),
            'in_node_max_ms': field(['in_node_ms', 'max']),
            'compute_p50_ms': field(['in_node_ms', 'compute_median']),
            'compute_p99_ms': field(['in_node_ms', 'compute_p99']),
            'joint_states_transport_p50_ms': field(['joint_states_transport_ms', 'median']),
            'rrl_cpu': field(['cpu_share', 'rrl_node']),
            'mock_cpu': field(['cpu_share', 'mock_arm_node']),
            'joint_states_per_s': field(['joint_states_per_s']),
            'rrl_us_per_command': field(['rrl_us_per_command']),
            'mock_us_per_step': field(['mock_us_per_step']),
            'cores_stolen': field(['cores_stolen']),
        }
        figures[f'{rate:g}'] = {'summary': f, 'runs': results}
        rows.append([f'{rate:g}', spread(f['commands_per_s'], 4), spread(f['computed_share']),
                     spread(f['status_loop_rate_min'], 4), spread(f['latency_p50_ms']), spread(f['latency_p99_ms']),
                     spread(f['latency_max_ms']), spread(f['in_node_p50_ms']), spread(f['in_node_p99_ms']),
                     spread(f['compute_p50_ms']), spread(f['compute_p99_ms']),
                     spread(f['latency_at_bench_p99_ms']),
                     spread(f['rrl_cpu'], 2), spread(f['mock_cpu'], 2), spread(f['rrl_us_per_command']),
                     spread(f['mock_us_per_step']), spread(f['cores_stolen'], 2)])
    print(f'\nrrl_node loop, {args.seconds:g} s windows, {args.repeat} run(s) per rate: median [min, max] over runs'
          f"{', nodes under ' + ' '.join(prefix) if prefix else ''}")
    print_table(['rate Hz', 'commands/s', 'computed', 'status min Hz', 'latency p50 ms', 'p99 ms', 'max ms',
                 'in node p50', 'in node p99', 'compute p50', 'compute p99', 'at bench p99 ms', 'rrl CPU',
                 'mock CPU', 'rrl us/command', 'mock us/step', 'cores stolen'], rows)
    print('latency: joint_states stamp -> command sent by rrl_node; in node: joint_states received by rrl_node ->'
          ' command published (its log, warm-up included); compute: the part after its loop woke up;'
          ' at bench: -> command received by this process; cores stolen: CPU the hypervisor gave other guests'
          ' meanwhile (steal in /proc/stat), which every figure grows with')
    print_targets(figures, BUSY_TARGETS if args.busy else ARM_TARGETS if args.arm_file else TARGETS)
    write_json(args.json, {'benchmark': 'node_latency', 'seconds': args.seconds, 'repeat': args.repeat,
                           'taskset': args.taskset, 'rt_priority': args.rt, 'idle': args.idle, 'busy': args.busy,
                           'arm_file': args.arm_file, 'obstacles': args.obstacles, 'udp': args.udp,
                           'target': '1000 Hz held, p99 latency <= 1 ms', 'rates': figures})


if __name__ == '__main__':
    main()
