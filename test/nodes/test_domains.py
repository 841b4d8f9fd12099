"""Runs side by side on one machine (two test sessions, a demo beside a benchmark) get ROS domains of their own."""

import fcntl
import os
import subprocess
import sys
import tempfile
from pathlib import Path

DOMAINS = range(120, 140)
PICK = (f"from krpm_ros.harness.processes import isolate_ros; import os; isolate_ros(range({DOMAINS.start}, "
        f"{DOMAINS.stop})); print(os.environ['ROS_DOMAIN_ID'])")


def pick(env):
    return subprocess.run([sys.executable, '-c', PICK], capture_output=True, text=True, env=env,
                          check=True).stdout.strip()


def test_a_run_takes_the_domain_no_other_run_holds():
    folder = Path(tempfile.gettempdir()) / 'krpm_ros-domains'
    folder.mkdir(exist_ok=True)
    held = []
    for domain in DOMAINS:  # as if 19 other runs held all but domain 133
        if domain != 133:
            held.append(open(folder / f'{domain}.lock', 'w'))
            fcntl.flock(held[-1], fcntl.LOCK_EX | fcntl.LOCK_NB)
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    try:
        assert pick(env) == '133'
    finally:
        for lock in held:
            lock.close()


def test_a_domain_set_by_the_user_is_kept():
    assert pick({**os.environ, 'ROS_DOMAIN_ID': '42'}) == '42'


def test_the_tests_and_the_demo_discover_on_localhost_only():
    # README: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ("the tests and the demo run so"), whatever the shell says
    shown = PICK.replace("print(os.environ['ROS_DOMAIN_ID'])", "print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])")
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    assert subprocess.run([sys.executable, '-c', shown], capture_output=True, text=True, env=env,
                          check=True).stdout.strip() == 'LOCALHOST'
    import importlib
    import inspect
    from krpm_ros.demo import runner
    importlib.import_module('ros_support')  # the tests' ROS support isolates this session, and so its nodes
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    # the demo, before it starts any node
    body = inspect.getsource(runner.main)
    assert body.index('isolate_ros(DOMAINS)') < body.index('NodeProcess(')
