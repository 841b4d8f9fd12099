"""What a mock_arm_node step costs with no Python at all: the floor under the target of 100 us per step.

    source env.sh && python bench/mock_floor.py [--rates 1000 500] [--seconds 15] [--json out/bench/mock_floor.json]

bench/mock_floor.c is mock_arm_node's step in C on rcl: sleep to the next period, take the raw velocity
commands, integrate them within the reach limits, publish raw joint_states (the same topics, QoS and
layouts, nothing else).  It is built here with the C compiler against the ROS wheels' headers and
libraries in the venv (without a compiler the script says so and does nothing).  At each rate it is the
arm of a real rrl_node driven by bench/node_rig.py's twist stream, then its twin in rclpy
(bench/mock_floor_rclpy.py: the same loop, nothing else), then mock_arm_node, in the same setting; the
table gives each one's CPU (user + sys, the whole process) per step beside the target.  The C figure
is what Fast DDS and rcl cost a step on this machine; the twin's is what rclpy adds to them, which no
rclpy node can go below; mock_arm_node's over the twin's is what our code costs.
"""

import argparse
import os
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

from node_rig import LOGS, NodeProcess, NodeRig, RosClient, TwistStream, rrl_status, wait_for  # noqa: E402,E501
from report import OUT, add_json_option, print_table, progress, stolen_seconds, write_json  # noqa: E402

from krpm_ros.core.arm_file import find_arm_file, load_arm  # noqa: E402

SOURCE = Path(__file__).with_name('mock_floor.c')
RCLPY_TWIN = Path(__file__).with_name('mock_floor_rclpy.py')  # the C loop in rclpy: what rclpy itself costs
TARGET_US = 100.0  # target: mock_arm_node's CPU per step, at most
RATIO_TARGET = 1.5  # target: mock_arm_node's CPU per step over the C step's, measured in the same run
WARMUP = 4.0  # s: discovery settled, rrl_node computing


def build():
    """The mock_floor executable (built into out/bench when missing or older than its source), and the
    environment it runs in (the wheels' library folders; libpython, which their type description support
    links against without naming it); (None, None) without a C compiler."""
    compiler = shutil.which(os.environ.get('CC', 'cc'))
    if compiler is None:
        return None, None
    venv = Path(sys.prefix)
    folders = sorted({str(p.parent) for p in venv.rglob('*.so*') if p.is_file()})
    env = {**os.environ, 'LD_LIBRARY_PATH': os.pathsep.join(folders + [os.environ.get('LD_LIBRARY_PATH', '')]),
           'LD_PRELOAD': str(Path(sysconfig.get_config_var('LIBDIR')) / sysconfig.get_config_var('LDLIBRARY'))}
    binary = OUT / 'mock_floor'
    if not binary.exists() or binary.stat().st_mtime < SOURCE.stat().st_mtime:
        OUT.mkdir(parents=True, exist_ok=True)
        includes = [f'-I{d}' for d in sorted((venv / 'include').iterdir()) if d.is_dir()]
        libs = ['-lrcl', '-lrmw', '-lrcutils', '-lrosidl_runtime_c', '-lstd_msgs__rosidl_typesupport_c',
                '-lsensor_msgs__rosidl_typesupport_c']
        # the wheels' libraries name dependencies (OpenSSL, their own) found only at run time: LD_LIBRARY_PATH
        subprocess.run([compiler, '-O2', '-o', str(binary), str(SOURCE), *includes, f'-L{venv / "lib"}',
                        '-Wl,--allow-shlib-undefined', *libs], check=True)
    return binary, env


def floor_per_step(client, command, env, rate, seconds, arm):
    """CPU s per step of a floor mock (`command`: the C one, or its rclpy twin) as rrl_node's arm at `rate`, and
    the cores stolen meanwhile."""
    joints = [str(x) for name, lo, hi, q in zip(arm.joint_names, arm.lower, arm.upper, arm.default_positions)
              for x in (name, repr(float(lo)), repr(float(hi)), repr(float(q)))]
    LOGS.mkdir(exist_ok=True)
    status = rrl_status(client)
    status.clear()
    rrl = NodeProcess('rrl_node', LOGS, rate=float(rate))
    try:
        wait_for(lambda: status.last() is not None, 30, lambda: f'rrl_node did not start:\n{rrl.output()}')
        mock = subprocess.Popen([*command, str(rate), str(seconds), str(WARMUP), *joints], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        twist, stolen = TwistStream(client), stolen_seconds()
        while mock.poll() is None:
            twist.drive()
            time.sleep(0.005)
    finally:
        rrl.stop()
    out, err = mock.communicate()
    if mock.returncode != 0:
        raise RuntimeError(f'{command[-1]} failed ({mock.returncode}): {err}')
    fields = out.split()
    steps, commands, cpu = int(fields[1]), int(fields[3]), float(fields[5])
    if commands < steps / 2:
        raise RuntimeError(f'{command[-1]} took {commands} commands in {steps} steps: rrl_node did not drive it')
    return cpu / steps, (stolen_seconds() - stolen) / (seconds + WARMUP)


def python_per_step(client, rate, seconds):
    """CPU s per step of mock_arm_node in the same setting."""
    rig = NodeRig(client, float(rate), mock_rate=float(rate), twist=True)
    try:
        rig.wait_until_up()
        rig.run(WARMUP)
        before = rig.cpu()['mock_arm_node']
        rig.run(seconds)
        return (rig.cpu()['mock_arm_node'] - before) / (seconds * rate)
    finally:
        rig.stop()


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rates', type=float, nargs='+', default=[1000.0, 500.0], help='step rates, Hz')
    parser.add_argument('--seconds', type=float, default=15.0, help='length of each measured window')
    add_json_option(parser, 'mock_floor')
    args = parser.parse_args()
    binary, env = build()
    if binary is None:
        print('mock_floor skipped: no C compiler (cc; Debian: apt install gcc) to build bench/mock_floor.c')
        return
    arm = load_arm(find_arm_file())
    client = RosClient('krpm_mock_floor')
    rows, figures = [], {}
    try:
        for rate in args.rates:
            progress(f'{rate:g} Hz: the C mock beside rrl_node for {args.seconds + WARMUP:g} s')
            floor, stolen = floor_per_step(client, [str(binary)], env, rate, args.seconds, arm)
            progress(f'{rate:g} Hz: its rclpy twin beside rrl_node')
            rclpy_floor, _ = floor_per_step(client, [sys.executable, str(RCLPY_TWIN)], os.environ, rate, args.seconds,
                                            arm)
            progress(f'{rate:g} Hz: mock_arm_node beside rrl_node')
            python = python_per_step(client, rate, args.seconds)
            figures[f'{rate:g}'] = {'c_us_per_step': floor * 1e6, 'rclpy_floor_us_per_step': rclpy_floor * 1e6,
                                    'python_us_per_step': python * 1e6, 'python_over_c': python / floor,
                                    'rclpy_floor_over_c': rclpy_floor / floor, 'cores_stolen': stolen}
            ratio = python / floor
            rows.append([f'{rate:g} Hz', f'{floor * 1e6:.0f}', f'{rclpy_floor * 1e6:.0f}', f'{python * 1e6:.0f}',
                         f'<= {TARGET_US:g}', 'yes' if floor * 1e6 <= TARGET_US else 'NO', f'{ratio:.2f}',
                         f'<= {RATIO_TARGET:g}', f'{rclpy_floor / floor:.2f}', f'{stolen:.3f}'])
    finally:
        client.close()
    print(f'\nCPU per step of the arm beside rrl_node, {args.seconds:g} s windows')
    print_table(['rate', 'C mock us', 'rclpy twin us', 'mock_arm_node us', 'target', 'C within it', 'mock / C',
                 'its target', 'rclpy twin / C', 'cores stolen'], rows)
    write_json(args.json, {'benchmark': 'mock_floor', 'seconds': args.seconds, 'figures': figures})


if __name__ == '__main__':
    main()
