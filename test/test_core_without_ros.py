"""The core is plain numpy: importable with rclpy hidden, and documented."""

import importlib
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

CORE = ['arm', 'arm_file', 'goal_move', 'kinematics', 'rotations', 'rrl', 'status', 'weighting']
REPO = Path(__file__).resolve().parents[1]

HIDE_ROS = """
import sys
class HideRos:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'krpm_interfaces'):
            raise ImportError('ROS is hidden in this test: ' + name)
sys.meta_path.insert(0, HideRos())
"""


def test_core_imports_with_rclpy_hidden():
    code = HIDE_ROS + ''.join(f'import krpm_ros.{m}\n' for m in CORE) + (
        "from krpm_ros.goal_move import goal_move\n"
        "from krpm_ros.arm_file import load_arm\n"
        "from krpm_ros.kinematics import planar_pose\n"
        f"arm = load_arm({str(REPO / 'config' / 'krpm4.yaml')!r})\n"
        "assert goal_move(arm, arm.default_positions, planar_pose(3, 0, 0), 10).reached\n"
        "import rclpy\n")
    run = subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True, text=True)
    assert 'ROS is hidden in this test: rclpy' in run.stderr, run.stderr  # got that far: the core ran


@pytest.mark.parametrize('name', CORE)
def test_every_public_function_has_a_docstring(name):
    module = importlib.import_module(f'krpm_ros.{name}')
    assert module.__doc__
    for attr, value in vars(module).items():
        if attr.startswith('_') or getattr(value, '__module__', None) != module.__name__:
            continue
        if inspect.isfunction(value) or inspect.isclass(value):
            assert value.__doc__, f'krpm_ros.{name}.{attr} has no docstring'


@pytest.mark.parametrize('function, equation', [
    ('rrl.optimal_rrl', 'eq. 8'), ('kinematics.jacobian', 'eq. 2'), ('kinematics.forward_kinematics', 'eq. 1'),
    ('goal_move.goal_move', 'eqs. 12-13'), ('kinematics.task_error', 'eq. 12'),
])
def test_equation_functions_name_their_equation(function, equation):
    module, attr = function.split('.')
    assert equation in getattr(importlib.import_module(f'krpm_ros.{module}'), attr).__doc__
