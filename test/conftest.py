"""Shared fixtures: the shipped arms, degrees as the paper quotes them, and hypothesis's seeded profile."""

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from krpm_ros.core.arm_file import load_arm

CONFIG = Path(__file__).resolve().parents[1] / 'config'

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
