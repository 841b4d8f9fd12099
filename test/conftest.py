"""Shared fixtures: the shipped arms, and degrees as the paper quotes them."""

from pathlib import Path

import numpy as np
import pytest

from krpm_ros.core.arm_file import load_arm

CONFIG = Path(__file__).resolve().parents[1] / 'config'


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
