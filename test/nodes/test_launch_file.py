"""launch/krpm.launch.py without ros2 launch (no wheels of it here): the description it builds, read with a
stand-in of the launch API, names installed executables and parameter files meant for those nodes, and
the two nodes started as it describes them (its parameter files, its default arm_file) work together.

Not tested here: ros2 launch itself (substitutions resolved at launch time, use_mock:=false taking
the mock away, process supervision).
"""

import importlib.util
import sys
import types
from pathlib import Path

import pytest
import yaml

from ros_support import NodeProcess, RosClient, executable, wait_for

from krpm_interfaces.msg import Status  # noqa: E402 (ros_support sets the environment)

from krpm_ros.core.arm_file import find_arm_file, load_arm
from krpm_ros.core.status import Code


class Recorded:
    """A stand-in launch action or substitution: keeps what it was made with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def launch_api():
    """Modules named as the launch file imports them, their classes stand-ins."""
    names = {'launch': ['LaunchDescription'], 'launch.actions': ['DeclareLaunchArgument'],
             'launch.conditions': ['IfCondition'], 'launch.substitutions': ['LaunchConfiguration'],
             'launch_ros': [], 'launch_ros.actions': ['Node']}
    modules = {}
    for module, classes in names.items():
        modules[module] = types.ModuleType(module)
        for name in classes:
            setattr(modules[module], name, type(name, (Recorded,), {}))
    return modules


@pytest.fixture(scope='module')
def description():
    """What generate_launch_description() of the installed launch file returns: (arguments, nodes)."""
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
    arguments = {a.args[0]: a.kwargs['default_value'] for a in actions if type(a).__name__ == 'DeclareLaunchArgument'}
    nodes = {a.kwargs['name']: a for a in actions if type(a).__name__ == 'Node'}
    return arguments, nodes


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


def test_launch_file_names_installed_executables_and_their_parameter_files(description):
    arguments, nodes = description
    assert set(nodes) == {'mock_arm_node', 'rrl_node'}
    assert arguments == {'arm_file': 'krpm4.yaml', 'use_mock': 'true'}
    for name, node in nodes.items():
        assert node.kwargs['package'] == 'krpm_ros' and executable(node.kwargs['executable']).is_file()
        files, overrides = launched_parameters(node, arguments)
        for path in files:  # a params file applies to the nodes named at its top
            assert name in yaml.safe_load(path.read_text()), (path, name)
        load_arm(find_arm_file(overrides['arm_file']))
    condition = nodes['mock_arm_node'].kwargs['condition']  # the mock only with use_mock (default true)
    assert type(condition).__name__ == 'IfCondition' and condition.args[0].args == ('use_mock',)


def test_the_launched_nodes_work_together(description, tmp_path):
    """Started with the launch file's parameters (in a namespace of this test), rrl_node hears the mock arm."""
    arguments, nodes = description
    processes = []
    for name in ('mock_arm_node', 'rrl_node'):
        files, overrides = launched_parameters(nodes[name], arguments)
        cli = ['--ros-args', *[a for f in files for a in ('--params-file', str(f))],
               *[a for k, v in overrides.items() for a in ('-p', f'{k}:={v}')]]
        processes.append(NodeProcess(nodes[name].kwargs['executable'], tmp_path, namespace='/launched', cli=cli))
    client = RosClient('krpm_launch_test')
    try:
        status = client.record(Status, '/launched/rrl_node/status')
        wait_for(lambda: status.last() is not None and status.last().code == Code.OK, 30,
                 f'launched nodes not working together: {status.last()}\n' + '\n'.join(p.output() for p in processes))
        assert status.last().algorithm == 'graded'  # config/rrl_node.yaml's
    finally:
        client.close()
        assert [p.stop() for p in processes] == [0, 0], [p.output() for p in processes]
