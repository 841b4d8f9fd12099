"""Shared fixtures: the shipped arms, the makers' Panda URDF with its meshes, degrees as the paper quotes them, and
hypothesis's seeded profile."""

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from krpm_ros.core.arm_file import load_arm

CONFIG = Path(__file__).resolve().parents[1] / 'config'
DATA = Path(__file__).resolve().parent / 'data'
MAKER_PANDA = DATA / 'panda_description' / 'urdf' / 'panda.urdf'  # franka_description as example-robot-data ships it

# Property tests draw the same examples on every run, so a failure replays as it was
# ('replayable'); HYPOTHESIS_PROFILE=explore draws new ones, to look for failures.  No deadline: a time
# limit per example (or on drawing them: too_slow) is a test that a busy machine fails (scripts/test.sh
# --stress), whatever the code does.
UNTIMED = {'deadline': None, 'suppress_health_check': [HealthCheck.too_slow]}
settings.register_profile('replayable', derandomize=True, print_blob=True, **UNTIMED)
settings.register_profile('explore', derandomize=False, print_blob=True, **UNTIMED)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'replayable'))


def deg(*angles):
    """Degrees (as the paper quotes them) to radians."""
    return np.radians(np.array(angles, dtype=float))


@pytest.fixture(scope='session')
def krpm4():
    """The paper's 4-joint planar arm, limits +-160 deg."""
    return load_arm(CONFIG / 'krpm4.yaml')


@pytest.fixture(scope='session')
def panda():
    """The 7-joint Franka Panda, from its arm file."""
    return load_arm(CONFIG / 'panda.yaml')


def ament_prefix(root, package, share):
    """An install prefix in which the ament index finds `package`, its share folder a link to `share`."""
    index = root / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / package).touch()
    (root / 'share' / package).symlink_to(share)
    return root


@pytest.fixture
def example_robot_data(tmp_path, monkeypatch):
    """example-robot-data's Panda, UR5 and xArm7 (test/data) installed as a ROS package would be: first on
    AMENT_PREFIX_PATH, so the URDFs' package://example-robot-data/robots/... meshes resolve.  Returns the
    environment."""
    share = tmp_path / 'example_robot_data_share'
    (share / 'robots').mkdir(parents=True)
    for description in ('panda_description', 'ur_description', 'xarm_description'):
        (share / 'robots' / description).symlink_to(DATA / description)
    prefix = ament_prefix(tmp_path / 'install', 'example-robot-data', share)
    monkeypatch.setenv('AMENT_PREFIX_PATH', f"{prefix}:{os.environ.get('AMENT_PREFIX_PATH', '')}")
    return dict(os.environ)
