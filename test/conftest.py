"""Shared fixtures: the shipped arms, degrees as the paper quotes them, and hypothesis's seeded profile."""

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from krpm_ros.core.arm_file import load_arm

CONFIG = Path(__file__).resolve().parents[1] / 'config'

# Property tests draw the same examples on every run, so a failure replays as it was
# ('replayable'); HYPOTHESIS_PROFILE=explore draws new ones, to look for failures.
settings.register_profile('replayable', derandomize=True, print_blob=True)
settings.register_profile('explore', derandomize=False, print_blob=True)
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
