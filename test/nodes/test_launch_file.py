"""launch/krpm.launch.py without ros2 launch (no wheels of it here): the description it builds, read with a
stand-in of the launch API, names installed executables and parameter files meant for those nodes, and
the two nodes started as it describes them (its parameter files, its default arm_file, the environment
its actions set) work together. With localhost_only:=true they run with discovery on this machine only:
a client here still hears them, and a participant on another host (a network namespace joined by a veth
pair, where the machine permits them) no longer discovers them, as it does by default, unless it names
this host in ROS_STATIC_PEERS. With shared_memory:=false they run over UDP only.

Not tested here: ros2 launch itself (substitutions resolved at launch time, use_mock:=false taking
the mock away, process supervision).
"""

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
import types
from pathlib import Path

import pytest
import yaml

from ros_support import NodeProcess, RosClient, executable, wait_for
from test_two_hosts import ip, require_namespaces

from krpm_interfaces.msg import Status  # noqa: E402 (ros_support sets the environment)

from krpm_ros.core.arm_file import find_arm_file, load_arm
from krpm_ros.core.status import Code


class Recorded:
    """A stand-in launch action or substitution: keeps what it was made with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def launch_api():
    """Modules named as the launch file imports them, their classes stand-ins."""
    names = {'launch': ['LaunchDescription'], 'launch.actions': ['DeclareLaunchArgument', 'SetEnvironmentVariable'],
             'launch.conditions': ['IfCondition', 'UnlessCondition'], 'launch.substitutions': ['LaunchConfiguration'],
             'launch_ros': [], 'launch_ros.actions': ['Node']}
    modules = {}
    for module, classes in names.items():
        modules[module] = types.ModuleType(module)
        for name in classes:
            setattr(modules[module], name, type(name, (Recorded,), {}))
    return modules


@pytest.fixture(scope='module')
def actions():
    """The actions of what generate_launch_description() of the installed launch file returns, in order."""
    from ament_index_python.packages import get_package_share_directory
    path = Path(get_package_share_directory('krpm_ros')) / 'launch' / 'krpm.launch.py'
    saved = {name: sys.modules.get(name) for name in launch_api()}
    sys.modules.update(launch_api())
    try:
        spec = importlib.util.spec_from_file_location('krpm_launch', path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        [actions] = module.generate_launch_description().args
    finally:
        for name, old in saved.items():
            if old is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = old
    return actions


@pytest.fixture(scope='module')
def description(actions):
    """(the launch arguments with their defaults, the Node actions by name)."""
    return arguments_of(actions), {a.kwargs['name']: a for a in actions if type(a).__name__ == 'Node'}


def arguments_of(actions):
    return {a.args[0]: a.kwargs['default_value'] for a in actions if type(a).__name__ == 'DeclareLaunchArgument'}


def holds(condition, values):
    """Whether an action's condition lets it run with these launch argument values (launch's IfCondition:
    'true' or '1', 'false' or '0', any case)."""
    if condition is None:
        return True
    kind = type(condition).__name__
    assert kind in ('IfCondition', 'UnlessCondition'), condition  # the ones this stand-in knows
    [configuration] = condition.args
    assert type(configuration).__name__ == 'LaunchConfiguration', configuration
    value = values[configuration.args[0]].lower()
    assert value in ('true', '1', 'false', '0'), value
    return (value in ('true', '1')) == (kind == 'IfCondition')


def launched(actions, **given):
    """What the description starts with these launch arguments (the others at their defaults):
    {node name: (its Node action, the environment variables the actions before it set)}. As launch
    runs them: in order, each only if its condition holds; an environment variable set by an action
    reaches the processes started after it."""
    values = {**arguments_of(actions), **given}
    environment, started = {}, {}
    for action in actions:
        if not holds(action.kwargs.get('condition'), values):
            continue
        kind = type(action).__name__
        if kind == 'SetEnvironmentVariable':
            name = action.args[0] if action.args else action.kwargs['name']
            environment[name] = action.args[1] if len(action.args) > 1 else action.kwargs['value']
        elif kind == 'Node':
            started[action.kwargs['name']] = (action, dict(environment))
    return started


def launched_parameters(node, arguments):
    """(parameter files, overrides with the launch arguments' defaults) of a launched Node."""
    files, overrides = [], {}
    for entry in node.kwargs['parameters']:
        if isinstance(entry, dict):
            overrides.update({k: arguments[v.args[0]] if type(v).__name__ == 'LaunchConfiguration' else v
                              for k, v in entry.items()})
        else:
            files.append(Path(entry))
    return files, overrides


def start(actions, logs, env=None, namespace='', prefix=(), **given):
    """The nodes the description starts with these launch arguments, as processes: each with its
    parameter files and overrides, in `env` (default ours) with the variables the launch sets."""
    arguments = {**arguments_of(actions), **given}
    processes = []
    for node, environment in launched(actions, **given).values():
        files, overrides = launched_parameters(node, arguments)
        cli = ['--ros-args', *[a for f in files for a in ('--params-file', str(f))],
               *[a for k, v in overrides.items() for a in ('-p', f'{k}:={v}')]]
        processes.append(NodeProcess(node.kwargs['executable'], logs, namespace=namespace, cli=cli, prefix=prefix,
                                     env={**(os.environ if env is None else env), **environment}))
    return processes


def shell_environment():
    """The environment of a user's shell that says nothing about discovery (so the range is SUBNET)."""
    return {k: v for k, v in os.environ.items()
            if k not in ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY')}


def environ(pid):
    """The environment a running process was started with (/proc/PID/environ)."""
    entries = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
    return dict(e.decode().split('=', 1) for e in entries if b'=' in e)


def test_launch_file_names_installed_executables_and_their_parameter_files(description):
    arguments, nodes = description
    assert set(nodes) == {'mock_arm_node', 'rrl_node'}
    assert arguments == {'arm_file': 'krpm4.yaml', 'use_mock': 'true', 'localhost_only': 'false', 'shared_memory': 'true'}
    for name, node in nodes.items():
        assert node.kwargs['package'] == 'krpm_ros' and executable(node.kwargs['executable']).is_file()
        files, overrides = launched_parameters(node, arguments)
        for path in files:  # a params file applies to the nodes named at its top
            assert name in yaml.safe_load(path.read_text()), (path, name)
        load_arm(find_arm_file(overrides['arm_file']))
        assert 'enclave' not in repr(node.kwargs)  # README: names no enclave (ROS_SECURITY_ENCLAVE_OVERRIDE gives one)
    condition = nodes['mock_arm_node'].kwargs['condition']  # the mock only with use_mock (default true)
    assert type(condition).__name__ == 'IfCondition' and condition.args[0].args == ('use_mock',)


def test_localhost_only_sets_the_discovery_range_of_the_nodes_it_starts(actions):
    """localhost_only (default false): true sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST before the nodes
    start, for both; false leaves the environment as it is."""
    declared = {a.args[0]: a.kwargs for a in actions if type(a).__name__ == 'DeclareLaunchArgument'}
    assert declared['localhost_only']['default_value'] == 'false' and declared['localhost_only']['description']

    def environments(**given):
        return {name: env for name, (_, env) in launched(actions, **given).items()}

    always = {'KRPM_ROS_EXIT_WITH_PARENT': '1'}  # the nodes end with the launch (see the signal tests below)
    local = {**always, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    assert environments() == environments(localhost_only='false') == {'mock_arm_node': always, 'rrl_node': always}
    for value in ('true', 'True', '1'):
        assert environments(localhost_only=value) == {'mock_arm_node': local, 'rrl_node': local}
    assert environments(localhost_only='true', use_mock='false') == {'rrl_node': local}


def test_the_launched_nodes_work_together(actions, tmp_path):
    """Started with the launch file's parameters (in a namespace of this test), rrl_node hears the mock arm."""
    processes = start(actions, tmp_path, namespace='/launched')
    client = RosClient('krpm_launch_test')
    try:
        status = client.record(Status, '/launched/rrl_node/status')
        wait_for(lambda: status.last() is not None and status.last().code == Code.OK, 30,
                 lambda: f'launched nodes not working together: {status.last()}\n'
                 + '\n'.join(p.output() for p in processes))
        assert status.last().algorithm == 'graded'  # config/rrl_node.yaml's
    finally:
        client.close()
        assert [p.stop() for p in processes] == [0, 0], [p.output() for p in processes]


def test_localhost_only_reaches_the_nodes_and_a_client_here_still_hears_them(actions, tmp_path):
    """localhost_only:=true from a shell that sets no discovery range: both processes run with
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, and a client on this machine (this process, LOCALHOST too)
    hears rrl_node's ~/status say OK."""
    processes = start(actions, tmp_path, env=shell_environment(), namespace='/local', localhost_only='true')
    client = RosClient('krpm_launch_local')
    try:
        status = client.record(Status, '/local/rrl_node/status')
        wait_for(lambda: status.last() is not None and status.last().code == Code.OK, 30,
                 lambda: f'localhost_only nodes not heard here: {status.last()}\n'
                 + '\n'.join(p.output() for p in processes))
        assert [p.name for p in processes] == ['mock_arm_node', 'rrl_node']
        for p in processes:
            assert environ(p.process.pid).get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST', p.name
    finally:
        client.close()
        assert [p.stop() for p in processes] == [0, 0], [p.output() for p in processes]


def test_shared_memory_false_runs_the_nodes_over_udp_only(actions, tmp_path):
    """shared_memory:=false: both processes run with FASTDDS_BUILTIN_TRANSPORTS=UDPv4 (by default the variable
    is left to the environment) and a client on this machine, on the default transports, hears rrl_node
    say OK."""
    assert all('FASTDDS_BUILTIN_TRANSPORTS' not in env for _, env in launched(actions).values())
    processes = start(actions, tmp_path, namespace='/udp', shared_memory='false')
    client = RosClient('krpm_launch_udp')
    try:
        status = client.record(Status, '/udp/rrl_node/status')
        wait_for(lambda: status.last() is not None and status.last().code == Code.OK, 30,
                 lambda: f'nodes over UDP not heard here: {status.last()}\n'
                 + '\n'.join(p.output() for p in processes))
        for p in processes:
            assert environ(p.process.pid).get('FASTDDS_BUILTIN_TRANSPORTS') == 'UDPv4', p.name
    finally:
        client.close()
        assert [p.stop() for p in processes] == [0, 0], [p.output() for p in processes]


# Two "hosts": network namespaces joined by a veth pair, each with lo, an address and a multicast route
# on the link (as test_two_hosts makes them). Fast DDS over UDP only: the namespaces share /dev/shm,
# which two hosts do not, and shared memory would carry the data past the link.
TAG = os.getpid() % 100000
HOSTS = {'robot': (f'krpm_robot_{TAG}', f'kro{TAG}', '10.232.0.1'),
         'other': (f'krpm_other_{TAG}', f'kot{TAG}', '10.232.0.2')}

# A participant in the ROS domain: the nodes it discovers and the last code it hears on /rrl_node/status
# (None if none) within argv[1] s, or once that says OK, as one JSON line.
PARTICIPANT = '''
import json, sys, time
from krpm_interfaces.msg import Status
from krpm_ros.harness.processes import RosClient
client = RosClient('krpm_participant')
status = client.record(Status, '/rrl_node/status')
end = time.monotonic() + float(sys.argv[1])
# The status and the graph's node names arrive on separate discovery paths: wait for both.
while time.monotonic() < end and not (status.last() and status.last().code == 0
                                      and 'rrl_node' in client.node.get_node_names()):
    time.sleep(0.1)
print(json.dumps({'nodes': sorted(client.node.get_node_names()), 'code': status.last() and status.last().code}))
client.close()
'''


@pytest.fixture(scope='module')
def hosts():
    require_namespaces('another host (a network namespace)')
    try:
        ip('link', 'add', HOSTS['robot'][1], 'type', 'veth', 'peer', 'name', HOSTS['other'][1])
        for ns, dev, address in HOSTS.values():
            ip('netns', 'add', ns)
            ip('link', 'set', dev, 'netns', ns)
            ip('-n', ns, 'addr', 'add', f'{address}/24', 'dev', dev)
            ip('-n', ns, 'link', 'set', 'lo', 'up')
            ip('-n', ns, 'link', 'set', dev, 'up', 'multicast', 'on')
            ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)
        yield {side: ns for side, (ns, _, _) in HOSTS.items()}
    finally:
        for ns, dev, _ in HOSTS.values():
            ip('netns', 'del', ns, check=False)
        ip('link', 'del', HOSTS['robot'][1], check=False)  # if it never moved into its namespace


def participant(ns, seconds, env):
    """What a participant in network namespace `ns` and environment `env` discovers and hears."""
    run = subprocess.run(['ip', 'netns', 'exec', ns, sys.executable, '-c', PARTICIPANT, str(seconds)],
                         env=env, capture_output=True, text=True, timeout=seconds + 60)
    assert run.returncode == 0, f'{run.stdout}\n{run.stderr}'
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize('localhost_only', ['false', 'true'])
def test_another_host_reaches_the_nodes_unless_localhost_only(actions, hosts, tmp_path, localhost_only):
    """Launched on the robot by default (the discovery range of a shell that sets none: SUBNET), the nodes
    are discovered and heard by any participant in the ROS domain on the other host; with
    localhost_only:=true they are not, unless that participant names the robot in ROS_STATIC_PEERS
    (the range limits automatic discovery, it keeps nobody out). Either way a client on the robot hears
    rrl_node say OK."""
    shell = {**shell_environment(), 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    processes = start(actions, tmp_path, env=shell, prefix=('ip', 'netns', 'exec', hosts['robot']),
                      localhost_only=localhost_only)
    launch_env = launched(actions, localhost_only=localhost_only)['rrl_node'][1]
    try:
        beside = participant(hosts['robot'], 30, {**shell, **launch_env})
        assert beside['code'] == Code.OK, (beside, [p.output() for p in processes])
        # Exposed: seen as soon as discovery has run (beside them it has, above). Not: nothing within a
        # time in which exposed ones are seen many times over.
        exposed = localhost_only == 'false'
        other = participant(hosts['other'], 30 if exposed else 10, shell)
        assert (other['code'] is not None, bool({'rrl_node', 'mock_arm_node'} & set(other['nodes']))) == \
            (exposed, exposed), other
        if not exposed:
            peered = participant(hosts['other'], 30, {**shell, 'ROS_STATIC_PEERS': HOSTS['robot'][2]})
            assert peered['code'] == Code.OK and 'rrl_node' in peered['nodes'], peered
    finally:
        assert [p.stop() for p in processes] == [0, 0], [p.output() for p in processes]


STAND_IN = Path(__file__).with_name('launch_stand_in.py')
STOPPED_IN = 2.0  # s: Ctrl-C to the launch, or its end, stops every node in this time
# s: nodes whose launch died stop in this time: the kernel stops all of them at once as their parent dies, and
# they exit together (about 0.2 s on an idle machine here; rrl_node waits up to 1 s for its zero velocity to be
# acknowledged, and a busy machine slows several Python exits at once)
ORPHANS_STOPPED_IN = 4.0


def stand_in_launch(actions, logs, namespace):
    """The launch file's nodes (in `namespace`) started by launch_stand_in.py as ros2 launch starts them; waits
    until rrl_node drives the arm.  Returns (the launcher's Popen, the nodes' pids, their logs, the exits file)."""
    arguments = arguments_of(actions)
    spec = []
    for name, (node, environment) in launched(actions).items():
        files, overrides = launched_parameters(node, arguments)
        argv = [str(executable(node.kwargs['executable'])), '--ros-args', '-r', f'__ns:={namespace}',
                *[a for f in files for a in ('--params-file', str(f))],
                *[a for k, v in overrides.items() for a in ('-p', f'{k}:={v}')]]
        spec.append({'argv': argv, 'env': {**os.environ, **environment}, 'log': str(logs / f'{name}.log')})
    spec_path, exits = logs / 'processes.json', logs / 'exits.json'
    spec_path.write_text(json.dumps(spec))
    launcher = subprocess.Popen([sys.executable, str(STAND_IN), str(spec_path), str(exits)])
    pids_path = Path(f'{spec_path}.pids')
    client = RosClient('krpm_launch_signals')
    try:
        status = client.record(Status, f'{namespace}/rrl_node/status')
        wait_for(lambda: pids_path.exists() and pids_path.stat().st_size, 30, 'the stand-in launch started nothing')
        wait_for(lambda: status.last() is not None and status.last().code == Code.OK, 30,
                 lambda: 'the launched nodes do not drive the arm: '
                 + ' '.join(Path(p['log']).read_text() for p in spec))
    except BaseException:
        launcher.kill()
        for pid in json.loads(pids_path.read_text()) if pids_path.exists() else ():
            if running(pid):
                os.kill(pid, signal.SIGKILL)
        raise
    finally:
        client.close()
    return launcher, json.loads(pids_path.read_text()), [Path(p['log']) for p in spec], exits


def running(pid):
    """Whether a process (not necessarily a child of this one) still runs (a zombie does not)."""
    try:
        return Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def test_ctrl_c_stops_the_launch_and_its_nodes_within_two_seconds(actions, tmp_path):
    """SIGINT to the launch alone (as a supervisor or `kill -INT` sends it): it passes SIGINT to each node; every
    node exits 0, rrl_node after commanding zero velocity, and the launch ends within STOPPED_IN."""
    launcher, pids, logs, exits = stand_in_launch(actions, tmp_path, '/ctrl_c')
    start = time.monotonic()
    launcher.send_signal(signal.SIGINT)
    try:
        launcher.wait(STOPPED_IN + 3.0)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    took = time.monotonic() - start
    print(f'\nthe launch and its nodes stopped {took:.2f} s after SIGINT')
    assert took <= STOPPED_IN and json.loads(exits.read_text())['codes'] == [0, 0], [log.read_text() for log in logs]
    rrl_log = next(log for log in logs if log.name == 'rrl_node.log').read_text()
    assert 'zero velocity commanded on shutdown' in rrl_log, rrl_log


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGKILL])
def test_no_node_outlives_its_launch(actions, tmp_path, sig):
    """ros2 launch ended with SIGTERM exits at once, its processes left running (launch's own warning: "using
    SIGTERM can result in orphaned processes"); SIGKILL leaves them too.  The launch file's nodes end with it
    (KRPM_ROS_EXIT_WITH_PARENT) within ORPHANS_STOPPED_IN, cleanly: rrl_node commands zero velocity and logs its loop."""
    launcher, pids, logs, _ = stand_in_launch(actions, tmp_path, f'/orphans_{sig.name.lower()}')
    start = time.monotonic()
    launcher.send_signal(sig)
    launcher.wait(5.0)
    try:
        wait_for(lambda: not any(running(pid) for pid in pids), ORPHANS_STOPPED_IN + 3.0,
                 'nodes outlived their launch')
    finally:
        for pid in pids:
            if running(pid):
                os.kill(pid, signal.SIGKILL)
    took = time.monotonic() - start
    print(f'\nthe nodes ended {took:.2f} s after their launch got {sig.name}')
    assert took <= ORPHANS_STOPPED_IN
    rrl_log = next(log for log in logs if log.name == 'rrl_node.log').read_text()
    assert 'zero velocity commanded on shutdown' in rrl_log and 'control loop:' in rrl_log, rrl_log
    assert not any('Traceback' in log.read_text() for log in logs), [log.read_text() for log in logs]
