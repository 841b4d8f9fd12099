"""The parameter tables: config/*.yaml and the README say what they say, and their rules hold."""

import math
import re
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import yaml

from conftest import CONFIG
from krpm_ros.core.arm_file import DEFAULT_ARM
from krpm_ros.core.parameters import ARM, MOCK_ARM_NODE, RRL_NODE, SIM_ARM_NODE, check, defaults
from krpm_ros.core.servo import ServoSettings
from krpm_ros.core.weighting import ALGORITHMS, GradedWeights

README = Path(__file__).resolve().parents[2] / 'README.md'
NODES = {'rrl_node': ARM | RRL_NODE, 'mock_arm_node': ARM | MOCK_ARM_NODE, 'sim_arm_node': ARM | SIM_ARM_NODE}
TABLES = (ARM, RRL_NODE, MOCK_ARM_NODE, SIM_ARM_NODE)
NUMBER = r'(-?\d+(?:\.\d+)?(?:e-?\d+)?)'  # a number as the README writes it


@pytest.mark.parametrize('node', NODES)
def test_params_file_sets_every_parameter_to_its_default(node, krpm4):
    text = (CONFIG / f'{node}.yaml').read_text()
    values = yaml.safe_load(text)[node]['ros__parameters']
    specs = NODES[node]
    assert set(values) <= set(specs), set(values) - set(specs)
    for name, value in values.items():
        spec = specs[name]
        assert type(value) is spec.type, (name, value)
        expected = DEFAULT_ARM if name == 'arm_file' else spec.default_for(krpm4)  # the file names the default arm
        assert value == expected, (name, value, expected)
    for name in set(specs) - set(values):  # per-joint ones depend on the arm: shown commented out
        assert specs[name].type is list and re.search(rf'^\s*# {name}: \[', text, re.MULTILINE), name


def test_readme_lists_every_rrl_node_parameter():
    text = README.read_text()
    paragraph = text[text.index('Parameters (all documented in `config/rrl_node.yaml`'):]
    paragraph = paragraph[:paragraph.index('A bad value is refused')]
    quoted = set(re.findall(r'`([^`]+)`', paragraph))
    specs = ARM | RRL_NODE
    choices = {choice for spec in specs.values() if spec.choices for choice in spec.choices}
    assert set(specs) <= quoted, set(specs) - quoted
    assert quoted - set(specs) - choices == {'config/rrl_node.yaml', 'ros2 param describe'}


def test_readme_names_every_arm_node_parameter():
    """The arm nodes' own parameters are each named in their part of the README (code blocks left out)."""
    text = README.read_text()
    part = text[text.index('mock_arm_node: subscribes the three command interfaces'):
                text.index('### Reach limits are hard')]
    quoted = set(re.findall(r'`([^`]+)`', re.sub(r'```.*?```', '', part, flags=re.DOTALL)))
    missing = (set(MOCK_ARM_NODE) | set(SIM_ARM_NODE)) - quoted
    assert not missing, missing


def readme_prose():
    """The README without its code blocks."""
    return re.sub(r'```.*?```', '', README.read_text(), flags=re.DOTALL)


def test_every_default_the_readme_quotes_is_the_tables():
    # Wherever the README gives a parameter's default in its words -- `rate` (100 Hz), `collision_halt_distance`
    # (0.01 m), `command_timeout`, 0.1 s by default -- the value is that parameter's default in one of the nodes'
    # tables (a name two nodes share, as rate, is the default of one of them)
    text = readme_prose()
    quoted = re.findall(rf'`(\w+)`\s+\({NUMBER}(?:\s+[\w/^]+)?[):,;]', text)
    quoted += re.findall(rf'`(\w+)`,\s+{NUMBER}\s+[\w/^]+\s+by\s+default', text)
    found = set()
    for name, value in quoted:
        owners = [table[name].default for table in TABLES if name in table]
        if owners:
            found.add(name)
            assert float(value) in owners, f'README: {name} {value}; the tables: {owners}'
    assert found >= {'rate', 'status_rate', 'joint_state_timeout', 'halt_messages', 'trajectory_goal_tolerance',
                     'stopped_velocity_tolerance', 'action_monitor_rate', 'physics_rate', 'command_timeout',
                     'self_collision_proximity_threshold', 'scene_collision_proximity_threshold',
                     'collision_halt_distance'}, found
    # ...and the defaults it gives in words
    assert re.search(r'`goal_stopped_velocity` \([^)]*?rate at most this, 0\.01 rad/s as', text)
    assert RRL_NODE['goal_stopped_velocity'].default == 0.01
    assert '`damping` (damped least squares, off)' in text and RRL_NODE['damping'].default == 0.0
    assert '(`collision_avoidance: redundancy`, the default)' in text
    assert RRL_NODE['collision_avoidance'].default == 'redundancy'


def test_every_range_the_readme_quotes_is_the_tables():
    # README: `speed_override` (0..1, live), and "a bad value is refused": a number's range is its table's, which
    # the nodes' descriptors give rclpy to refuse a value outside it with (check leaves numbers to rclpy: a core
    # Controller configured by hand takes any)
    quoted = re.findall(rf'`(\w+)`\s+\({NUMBER}\.\.{NUMBER}\b', readme_prose())
    assert {name for name, _, _ in quoted} >= {'speed_override'}
    for name, low, high in quoted:
        ranges = [table[name].range for table in TABLES if name in table]
        assert (float(low), float(high)) in ranges, f'README: {name} {low}..{high}; the tables: {ranges}'


@pytest.mark.parametrize('name, spec', list((ARM | RRL_NODE | MOCK_ARM_NODE | SIM_ARM_NODE).items()))
def test_defaults_keep_the_tables_rules(name, spec, krpm4, panda):
    for arm in (krpm4, panda):
        value = spec.default_for(arm)
        assert type(value) is spec.type, name
        if spec.type is list:
            assert len(value) == arm.n
        elif spec.range is not None:
            assert spec.range[0] <= value <= spec.range[1], name
        if spec.choices:
            assert value in spec.choices
    check(RRL_NODE, defaults(RRL_NODE, krpm4), krpm4)


def test_string_choices_are_the_cores():
    assert RRL_NODE['algorithm'].choices == tuple(ALGORITHMS)
    assert RRL_NODE['fallback'].choices == ('none', 'joint_space')


@pytest.mark.parametrize('name, value, words', [
    ('velocity_limits', [1.0, 0.0, 1.0, 1.0], 'velocity_limits must be 4 finite numbers > 0'),
    ('fixed_weights', [1.0] * 3, 'fixed_weights must be 4 finite numbers > 0'),
    ('fixed_weights', [1.0, np.nan, 1.0, 1.0], 'fixed_weights must be 4 finite numbers > 0'),
    ('acceleration_limits', [10.0, 0.0, 10.0, 10.0], 'acceleration_limits must be 4 numbers (.inf: no limit) > 0'),
    ('acceleration_limits', [10.0, np.nan, 10.0, 10.0], 'acceleration_limits must be 4 numbers (.inf: no limit) > 0'),
    ('acceleration_limits', [10.0, -np.inf, 10.0, 10.0], 'acceleration_limits must be 4 numbers (.inf: no limit)'),
    ('fallback', 'rrt', "fallback must be one of none, joint_space (got 'rrt')"),
    ('service_introspection', 'on', 'service_introspection must be one of off, metadata, contents'),
])
def test_check_refuses_a_bad_value_naming_the_parameter(krpm4, name, value, words):
    with pytest.raises(ValueError, match=re.escape(words)):
        check(RRL_NODE, {**defaults(RRL_NODE, krpm4), name: value}, krpm4)


NUMBERS = [(name, spec) for name, spec in RRL_NODE.items() if spec.type in (int, float) and spec.range is not None]


@pytest.mark.parametrize('name, spec', NUMBERS)
def test_check_refuses_a_number_outside_its_range_as_rclpy_would(krpm4, name, spec):
    """A core user (no rclpy descriptor in between) gets the range refused too; the ends are allowed."""
    low, high = spec.range
    for inside in (low, high):
        check(RRL_NODE, {name: spec.type(inside)}, krpm4)
    step = max(1, abs(high) * 1e-6)  # past the end, also where float spacing is over 1 (1e16)
    for outside in (high + step, low - step, math.nan):
        with pytest.raises(ValueError, match=re.escape(f'{name} must be {low:g}..{high:g} (got')):
            check(RRL_NODE, {name: outside}, krpm4)


def test_acceleration_limits_may_be_unlimited_per_joint(krpm4):
    check(RRL_NODE, {'acceleration_limits': [15.0, np.inf, 2.5, np.inf]}, krpm4)


def test_mock_initial_positions_may_be_negative_but_finite(krpm4):
    check(MOCK_ARM_NODE, {'initial_positions': [-1.0, 0.0, 1.0, 0.0]}, krpm4)
    with pytest.raises(ValueError, match='initial_positions must be 4 finite numbers'):
        check(MOCK_ARM_NODE, {'initial_positions': [0.0, np.inf, 0.0, 0.0]}, krpm4)


def test_initial_positions_outside_the_reach_limits_are_refused_naming_the_joints(krpm4):
    beyond = [0.0, float(krpm4.upper[1]) + 0.1, 0.0, float(krpm4.lower[3]) - 0.1]
    with pytest.raises(ValueError, match=re.escape(f'initial_positions {beyond}: joint2, joint4 outside the reach '
                                                   'limits')):
        check(MOCK_ARM_NODE, {'initial_positions': beyond}, krpm4)
    check(MOCK_ARM_NODE, {'initial_positions': krpm4.upper.tolist()}, krpm4)  # on the limits: inside


def test_servo_settings_defaults_are_the_documented_ones(krpm4):
    """ServoSettings' own defaults, and the settings rrl_node's defaults make, are config/rrl_node.yaml's
    (the file users read; test_params_file_sets_every_parameter_to_its_default ties it to the table)."""
    documented = yaml.safe_load((CONFIG / 'rrl_node.yaml').read_text())['rrl_node']['ros__parameters']
    settings = ServoSettings.from_parameters(defaults(RRL_NODE, krpm4))
    plain = ServoSettings(krpm4.velocity_limits)
    for field in fields(ServoSettings):
        if field.name not in ('velocity_limits', 'acceleration_limits', 'jerk_limits', 'weighting', 'period',
                              'objectives', 'hard_limits'):
            expected = documented[field.name]
            if not isinstance(expected, (bool, str)) or field.name == 'singular_condition':
                expected = float(expected)  # PyYAML reads '1.0e8' as a string
            assert getattr(settings, field.name) == getattr(plain, field.name) == expected, field.name
    assert settings.period == plain.period == 1.0 / float(documented['rate'])
    assert settings.jerk_limits is None and plain.jerk_limits is None  # none by default: no ruckig per tick
    gains = [float(documented[name]) for name in ('posture_gain', 'manipulability_gain', 'limit_distance_gain')]
    assert settings.objectives.gains.tolist() == plain.objectives.gains.tolist() == gains == [0.0, 0.0, 0.0]
    assert documented['algorithm'] == 'graded' and settings.weighting == GradedWeights(float(documented['abig']))
    np.testing.assert_array_equal(settings.velocity_limits, krpm4.velocity_limits)
    np.testing.assert_array_equal(settings.acceleration_limits, krpm4.acceleration_limits)


def test_servo_settings_refuse_what_make_weighting_refuses(krpm4):
    with pytest.raises(ValueError, match="unknown weighting algorithm 'fastest'"):
        ServoSettings.from_parameters({**defaults(RRL_NODE, krpm4), 'algorithm': 'fastest'})
