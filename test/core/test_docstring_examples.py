"""The worked examples (>>> lines) in the docstrings of the core and of the arms the arm nodes drive (sim/)
run and print what they say."""

import doctest
import importlib
import pkgutil

import pytest

import krpm_ros.core
import krpm_ros.sim

MODULES = sorted(info.name for package in (krpm_ros.core, krpm_ros.sim)
                 for info in pkgutil.iter_modules(package.__path__, f'{package.__name__}.'))


@pytest.mark.parametrize('name', MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f'{result.failed} of {result.attempted} examples of {name} failed (output above)'


def test_the_math_modules_have_examples():
    for name in ('core.rrl', 'core.weighting', 'core.kinematics', 'core.hard_limits', 'sim.kinematic'):
        assert doctest.testmod(importlib.import_module(f'krpm_ros.{name}')).attempted > 0, name
