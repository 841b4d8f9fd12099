"""The worked examples (>>> lines) in the core's docstrings run and print what they say."""

import doctest
import importlib
import pkgutil

import pytest

import krpm_ros.core

MODULES = sorted(info.name for info in pkgutil.iter_modules(krpm_ros.core.__path__, 'krpm_ros.core.'))


@pytest.mark.parametrize('name', MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f'{result.failed} of {result.attempted} examples of {name} failed (output above)'


def test_the_math_modules_have_examples():
    for name in ('rrl', 'weighting', 'kinematics'):
        assert doctest.testmod(importlib.import_module(f'krpm_ros.core.{name}')).attempted > 0, name
