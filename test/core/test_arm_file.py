"""Arm data files: the shipped ones load, bad ones fail naming file, field and problem."""

import numpy as np
import pytest
import yaml

from conftest import CONFIG, deg
from krpm_ros.core.arm_file import (START_CONDITION_BOUND, ArmFileError, arm_from_dict, arm_from_urdf, find_arm_file,
                                    load_arm)
from krpm_ros.core.goal_move import goal_move
from krpm_ros.core.kinematics import Pose, forward_kinematics, pose_and_jacobian
from krpm_ros.core.rrl import SINGULAR_CONDITION
from krpm_ros.core.singularity import condition
from krpm_ros.core.status import Code


def planar_file(n, **overrides):
    """The contents of a planar arm file with n unit links."""
    data = {'kind': 'planar', 'angle_unit': 'deg',
            'joints': [{'name': f'j{i}', 'length': 1.0, 'lower': -160, 'upper': 160, 'velocity': 90}
                       for i in range(n)]}
    data.update(overrides)
    return data


ARM_FILES = sorted(p.name for p in CONFIG.glob('*.yaml') if 'ros__parameters' not in p.read_text())


@pytest.mark.parametrize('name', ARM_FILES)
def test_every_shipped_arm_file_loads(name):
    arm = load_arm(CONFIG / name)
    assert arm.n == len(arm.joint_names) >= 3
    assert np.all(arm.lower < arm.upper)
    assert np.all((arm.lower <= arm.default_positions) & (arm.default_positions <= arm.upper))


def test_krpm4_is_the_papers_arm(krpm4):
    assert krpm4.kind == 'planar' and krpm4.n == 4 and krpm4.m == 3
    np.testing.assert_allclose(np.degrees(krpm4.lower), -160)
    np.testing.assert_allclose(np.degrees(krpm4.upper), 160)
    np.testing.assert_allclose(np.degrees(krpm4.default_positions), [90, 0, -90, 0])


def test_figure4_arm_file_has_the_minus_100_limit():
    arm = load_arm(CONFIG / 'krpm4_fig4.yaml')
    assert np.degrees(arm.lower[2]) == pytest.approx(-100)


@pytest.mark.parametrize('n', range(3, 11))
def test_planar_arms_of_3_to_10_joints(n):
    arm = arm_from_dict(planar_file(n))
    assert arm.n == n
    # stretched out along X: the hand is at X = n
    assert forward_kinematics(arm, np.zeros(n)).position == pytest.approx([n, 0, 0])


def test_urdf_gives_the_same_arm_as_the_yaml(panda):
    urdf = arm_from_urdf((CONFIG / 'panda.urdf').read_text(), 'world', 'panda_link8')
    assert urdf.joint_names == panda.joint_names
    np.testing.assert_allclose(urdf.lower, panda.lower)
    np.testing.assert_allclose(urdf.velocity_limits, panda.velocity_limits)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(panda.lower, panda.upper)
        (p1, R1), J1 = pose_and_jacobian(panda, q)
        (p2, R2), J2 = pose_and_jacobian(urdf, q)
        np.testing.assert_allclose(p1, p2, atol=1e-12)
        np.testing.assert_allclose(R1, R2, atol=1e-12)
        np.testing.assert_allclose(J1, J2, atol=1e-12)


def test_urdf_arm_file_kind(tmp_path, panda):
    (tmp_path / 'arm.yaml').write_text(yaml.safe_dump({
        'kind': 'urdf', 'urdf': str(CONFIG / 'panda.urdf'), 'base_link': 'panda_link0',
        'tip_link': 'panda_link8', 'default': [0, -45, 0, -135, 0, 90, 45], 'angle_unit': 'deg',
        'acceleration': np.degrees(panda.acceleration_limits).tolist()}))
    arm = load_arm(tmp_path / 'arm.yaml')
    assert arm.n == 7
    np.testing.assert_allclose(arm.default_positions, deg(0, -45, 0, -135, 0, 90, 45))
    np.testing.assert_allclose(arm.acceleration_limits, panda.acceleration_limits)  # URDF has none: the file's


def test_acceleration_limits_of_the_arm_files(krpm4, panda):
    np.testing.assert_allclose(np.degrees(krpm4.acceleration_limits), [900] * 4)
    np.testing.assert_allclose(panda.acceleration_limits, [15, 7.5, 10, 12.5, 15, 20, 20])  # Franka's
    urdf = arm_from_urdf((CONFIG / 'panda.urdf').read_text(), 'world', 'panda_link8')
    assert np.all(urdf.acceleration_limits == np.inf)  # a URDF has no acceleration tag: none


BAD_FILES = [
    ({'joints': []}, 'kind: missing'),
    (planar_file(4, kind='prismatic'), 'kind: must be'),
    (planar_file(2), 'joints: a planar arm has 3 to 10 joints (got 2)'),
    (planar_file(11), 'joints: a planar arm has 3 to 10 joints (got 11)'),
    ({'kind': 'planar'}, 'joints: missing'),
    (planar_file(4, angle_unit='grad'), "angle_unit: must be 'rad' or 'deg'"),
]


def _mutated(path, value, n=4):
    data = planar_file(n)
    target = data
    for key in path[:-1]:
        target = target[key]
    if value is None:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


BAD_FILES += [
    (_mutated(['joints', 1, 'lower'], 170), 'joints[1].lower: must be < upper'),
    (_mutated(['joints', 2, 'upper'], None), 'joints[2].upper: missing'),
    (_mutated(['joints', 0, 'length'], 0.0), 'joints[0].length: must be > 0 m'),
    (_mutated(['joints', 0, 'length'], 'one'), "joints[0].length: must be a number (got 'one')"),
    (_mutated(['joints', 3, 'default'], 200), 'joints[3].default: 3.49066 rad is outside the limits'),
    (_mutated(['joints', 3, 'velocity'], -1), 'joints[3].velocity: must be > 0'),
    (_mutated(['joints', 2, 'acceleration'], 0), 'joints[2].acceleration: must be > 0'),
    ({'kind': 'urdf', 'urdf': str(CONFIG / 'panda.urdf'), 'base_link': 'panda_link0', 'tip_link': 'panda_link8',
      'acceleration': [10] * 6}, 'acceleration: must be a list of 7 numbers'),
    (_mutated(['joints', 1, 'name'], 'j0'), 'joints: joint names must be unique'),
    ({'kind': 'spatial', 'joints': [{'name': 'a', 'origin': {}, 'axis': [0, 0, 0], 'lower': -1, 'upper': 1}]},
     'joints[0].axis: must be a non-zero vector'),
    ({'kind': 'spatial', 'joints': [{'name': 'a', 'origin': {'xyz': [0, 0]}, 'axis': [0, 0, 1],
                                     'lower': -1, 'upper': 1}]}, 'joints[0].origin.xyz: must be a list of 3'),
    ({'kind': 'spatial', 'joints': [{'name': 'a', 'type': 'prismatic', 'origin': {}, 'axis': [0, 0, 1],
                                     'lower': -1, 'upper': 1}]}, 'joints[0].type: only revolute joints'),
    ({'kind': 'urdf', 'urdf': str(CONFIG / 'panda.urdf'), 'base_link': 'panda_link0', 'tip_link': 'gripper'},
     "tip_link: link 'gripper' not found in the URDF"),
]


@pytest.mark.parametrize('data, message', BAD_FILES)
def test_bad_arm_file_names_file_field_and_problem(tmp_path, data, message):
    path = tmp_path / 'bad_arm.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ArmFileError) as error:
        load_arm(path)
    assert message in str(error.value)
    assert str(error.value).startswith(str(path)) or 'panda.urdf' in str(error.value)


def test_unreadable_and_invalid_yaml(tmp_path):
    with pytest.raises(ArmFileError, match='cannot read the arm file'):
        load_arm(tmp_path / 'missing.yaml')
    (tmp_path / 'broken.yaml').write_text('kind: [planar\n')
    with pytest.raises(ArmFileError, match='not valid YAML'):
        load_arm(tmp_path / 'broken.yaml')


URDF_CHAIN = """<robot name="r">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="tool"/>
  <joint name="j1" type="{type1}"><parent link="base"/><child link="l1"/>
    <axis xyz="{axis}"/><limit lower="{lower}" upper="1" velocity="1"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 1 0"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l2"/><child link="tool"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>"""


def test_urdf_folds_fixed_joints_and_takes_continuous_joints():
    arm = arm_from_urdf(URDF_CHAIN.format(type1='revolute', axis='0 0 1', lower='-1'), 'base', 'tool')
    assert arm.joint_names == ('j1', 'j2')
    assert arm.upper[1] == np.inf and arm.lower[1] == -np.inf
    assert forward_kinematics(arm, [0, 0]).position == pytest.approx([0.2, 0, 0.5])


@pytest.mark.parametrize('fields, base, tip, message', [
    (dict(type1='prismatic', axis='0 0 1', lower='-1'), 'base', 'tool', "joint type 'prismatic' is not supported"),
    (dict(type1='revolute', axis='0 0 0', lower='-1'), 'base', 'tool', "joint 'j1' axis: must be a non-zero vector"),
    (dict(type1='revolute', axis='0 0 1', lower='2'), 'base', 'tool', 'lower must be < upper'),
    (dict(type1='revolute', axis='0 0 1', lower='x'), 'base', 'tool', "joint 'j1' limit lower: must be numbers"),
    (dict(type1='revolute', axis='0 0 1', lower='-1'), 'base', 'hand', "link 'hand' not found"),
    (dict(type1='revolute', axis='0 0 1', lower='-1'), 'l2', 'l1', "'l1' is not below 'l2'"),
    (dict(type1='revolute', axis='0 0 1', lower='-1'), 'l2', 'tool', 'no revolute joint between'),
])
def test_bad_urdf_is_refused_with_a_reason(fields, base, tip, message):
    with pytest.raises(ArmFileError, match='robot_description') as error:
        arm_from_urdf(URDF_CHAIN.format(**fields), base, tip)
    assert message in str(error.value)


def test_urdf_that_is_not_xml():
    with pytest.raises(ArmFileError, match='not valid URDF XML'):
        arm_from_urdf('<robot', 'a', 'b')


def test_mimic_joint_in_the_chain_is_refused_naming_it_and_its_leader():
    xml = URDF_CHAIN.format(type1='revolute', axis='0 0 1', lower='-1').replace(
        '<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><mimic joint="j1" multiplier="1"/>')
    with pytest.raises(ArmFileError, match="joint 'j2': mimics joint 'j1'"):
        arm_from_urdf(xml, 'base', 'tool')
    assert arm_from_urdf(xml, 'base', 'l1').joint_names == ('j1',)  # a follower outside the chain is no matter


# UR5 (ur_description): every joint +-2 pi, so the mid-range is q = 0, straight up and singular.
UR5 = """<robot name="ur5">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/><link name="l5"/>
  <link name="l6"/><link name="tool"/>
  {joints}
  <joint name="tool_joint" type="fixed"><parent link="l6"/><child link="tool"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.570796325"/></joint>
</robot>"""
UR5_JOINTS = (('base', 'l1', '0 0 0.089159', '0 0 0', '0 0 1'), ('l1', 'l2', '0 0.13585 0', '0 1.570796325 0', '0 1 0'),
              ('l2', 'l3', '0 -0.1197 0.425', '0 0 0', '0 1 0'), ('l3', 'l4', '0 0 0.39225', '0 1.570796325 0', '0 1 0'),
              ('l4', 'l5', '0 0.093 0', '0 0 0', '0 0 1'), ('l5', 'l6', '0 0 0.09465', '0 0 0', '0 1 0'))


def test_urdf_arm_starts_off_its_singular_mid_range():
    joints = '\n  '.join(
        f'<joint name="j{i + 1}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
        f'<limit lower="-6.283185307" upper="6.283185307" velocity="3.15"/></joint>'
        for i, (parent, child, xyz, rpy, axis) in enumerate(UR5_JOINTS))
    ur5 = arm_from_urdf(UR5.format(joints=joints), 'base', 'tool')
    assert condition(ur5, np.zeros(6), np.ones(6)) > SINGULAR_CONDITION  # the mid-range: singular
    q = ur5.default_positions
    assert condition(ur5, q, np.ones(6)) < START_CONDITION_BOUND and np.all((ur5.lower < q) & (q < ur5.upper))
    # the first nudge, 0.1 of the half-range (2 pi) with alternating signs
    np.testing.assert_allclose(q, 0.2 * np.pi * np.array([1, -1, 1, -1, 1, -1]), atol=1e-8)
    # the paper's straight line works from there, no fallback, to 0.1 m in toward the base axis and
    # 0.1 m up; from the mid-range it stops SINGULAR at step 1
    start = forward_kinematics(ur5, q)
    inward = -start.position * [1, 1, 0] / np.linalg.norm(start.position[:2])
    target = Pose(start.position + 0.1 * inward + [0, 0, 0.1], start.rotation)
    result = goal_move(ur5, q, target, 80)
    assert result.code == Code.OK and result.strategy == 'straight_line'
    assert max(result.position_error, result.orientation_error) <= 1e-9
    assert goal_move(ur5, np.zeros(6), target, 80).code == Code.SINGULAR


def test_panda_urdf_keeps_its_non_singular_mid_range():
    panda = arm_from_urdf((CONFIG / 'panda.urdf').read_text(), 'world', 'panda_link8')
    np.testing.assert_allclose(panda.default_positions, (panda.lower + panda.upper) / 2)
    assert condition(panda, panda.default_positions, np.ones(7)) < START_CONDITION_BOUND


def test_an_empty_arm_file_is_the_papers_four_joint_arm():
    # README: "An empty `arm_file` stays the paper's 4-joint arm": unit links, +-160 deg
    arm = load_arm(find_arm_file(''))
    assert arm.n == 4 and arm.kind == 'planar' and find_arm_file('') == find_arm_file('krpm4.yaml')
    np.testing.assert_allclose(arm.upper, np.radians([160.0] * 4))
    np.testing.assert_allclose(arm.lower, -np.radians([160.0] * 4))
