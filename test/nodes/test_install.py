"""The install tree: what `ros2 run` and the ament index need, and the interfaces' constants."""

import os
from pathlib import Path

import pytest

from ros_support import executable  # sets the ROS environment before rclpy is imported

from krpm_ros.core.status import Code

EXECUTABLES = ['rrl_node', 'mock_arm_node', 'sim_arm_node']


@pytest.mark.parametrize('name', EXECUTABLES)
def test_executables_are_in_lib_krpm_ros(name):
    path = executable(name)
    assert path.parent.name == 'krpm_ros' and path.parent.parent.name == 'lib' and os.access(path, os.X_OK)


@pytest.mark.parametrize('package', ['krpm_ros', 'krpm_interfaces'])
def test_packages_are_in_the_ament_index(package):
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory(package))
    assert (share / 'package.xml').is_file()


def test_config_and_launch_are_installed():
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory('krpm_ros'))
    for name in ('config/krpm4.yaml', 'config/panda.yaml', 'config/rrl_node.yaml', 'launch/krpm.launch.py'):
        assert (share / name).is_file(), name


def test_status_codes_match_the_message_constants():
    from krpm_interfaces.msg import Status
    for code in Code:
        assert getattr(Status, code.name) == code.value, code.name
    constants = {k for k in dir(Status) if k.isupper() and not k.startswith('MODE_') and k != 'SLOT_TYPES'}
    assert constants == {c.name for c in Code}
