"""Collision geometry, distances and the collision stages (core/collision.py, core/collision_avoidance.py).

coal (the distance library under pinocchio) is the independent judge of the distances.  The stages are
driven as mock_arm_node drives an arm: each command integrated for a period."""

import re

import numpy as np
import pytest

from krpm_ros.core.arm_file import ArmFileError, arm_from_dict, arm_from_urdf, load_arm
from krpm_ros.core.collision import (ADD, BOX, CYLINDER, REMOVE, SPHERE, CollisionModel, obstacles_from,
                                     sampled_collision_matrix)
from krpm_ros.core.controller import Controller
from krpm_ros.core.joint_commands import POSITION
from krpm_ros.core.kinematics import Pose, chain_frames, forward_kinematics
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.rotations import quaternion_matrix
from krpm_ros.core.status import Code
import coal_reference
from mujoco_reference import ContactJudge
from conftest import CONFIG

HALT = RRL_NODE['collision_halt_distance'].default


@pytest.fixture(scope='module')
def ur5():
    return arm_from_urdf((CONFIG / 'ur5.urdf').read_text(), 'base_link', 'tool0')


@pytest.fixture(scope='module')
def xarm7():
    return arm_from_urdf((CONFIG / 'xarm7.urdf').read_text(), 'link_base', 'link7')


def random_obstacles(arm, rng, count=10):
    """`count` primitives of every kind, posed at random in the base frame within the arm's reach."""
    primitives, poses = [], []
    for i in range(count):
        shape = (BOX, SPHERE, CYLINDER)[i % 3]
        dims = {BOX: rng.uniform(0.05, 0.3, 3), SPHERE: rng.uniform(0.03, 0.15, 1),
                CYLINDER: rng.uniform([0.05, 0.02], [0.4, 0.15])}[shape]
        quaternion = rng.normal(size=4)
        primitives.append((shape, tuple(dims)))
        poses.append((rng.uniform(-0.8, 0.8, 3), tuple(quaternion / np.linalg.norm(quaternion))))
    obstacles, problem = obstacles_from(arm, 'random', '', primitives, poses)
    assert problem is None
    return obstacles


@pytest.mark.parametrize('name', ['panda', 'ur5', 'xarm7'])
def test_distances_agree_with_coal_to_a_micrometre(name, panda, ur5, xarm7):
    arm = {'panda': panda, 'ur5': ur5, 'xarm7': xarm7}[name]
    rng = np.random.default_rng(7)
    model = CollisionModel(arm)
    model.scene(random_obstacles(arm, rng))
    worst, compared = 0.0, 0
    for q in rng.uniform(np.maximum(arm.lower, -np.pi), np.minimum(arm.upper, np.pi), (100, arm.n)):
        proximity = model.proximity(q)
        ends = coal_reference.world_capsules(arm, *chain_frames(arm, q))
        pairs = coal_reference.model_pairs(model, model.scene_arrays.obstacles, ends)
        for ours, (first, second) in zip(proximity.distances, pairs):
            theirs = coal_reference.distance(first, second)
            if ours > 1e-4 and theirs > 1e-4:  # separated: inside, a depth is a lower bound (module docstring)
                worst, compared = max(worst, abs(ours - theirs)), compared + 1
    print(f'{name}: {compared} pairs, largest difference from coal {worst:.2e} m', end=' ')
    assert compared > 1000 and worst <= 1e-6


def test_distance_rates_are_the_distances_derivative(panda):
    rng = np.random.default_rng(3)
    model = CollisionModel(panda)
    model.scene(random_obstacles(panda, rng))
    for q in rng.uniform(panda.lower, panda.upper, (20, panda.n)):
        w, h = rng.normal(size=panda.n), 1e-6
        proximity = model.proximity(q)
        rows = np.flatnonzero(proximity.distances > 1e-3)
        G = model.distance_rates(proximity, rows)
        numeric = (model.proximity(q + h * w).distances - model.proximity(q - h * w).distances)[rows] / (2 * h)
        np.testing.assert_allclose(G @ w, numeric, atol=1e-5)


def test_the_panda_checks_the_pairs_that_can_collide(panda):
    # Adjacent links never (they share a joint); the sampled matrix of config/panda.yaml disables the rest
    model = CollisionModel(panda)
    names = {tuple(sorted((panda.frames[panda.capsules[i].frame], panda.frames[panda.capsules[j].frame])))
             for i, j in model.pairs}
    assert names == {('panda_link0', 'panda_link4'), ('panda_link0', 'panda_link5'), ('panda_link0', 'panda_link6'),
                     ('panda_link0', 'panda_link7'), ('panda_link1', 'panda_link5'), ('panda_link1', 'panda_link6'),
                     ('panda_link1', 'panda_link7'), ('panda_link2', 'panda_link5'), ('panda_link2', 'panda_link6'),
                     ('panda_link2', 'panda_link7')}
    sampled = {(a, b) for a, b, _ in sampled_collision_matrix(panda)}  # what `collision_matrix panda.yaml` prints
    assert sampled == set(panda.disabled_collisions)
    assert min(model.proximity(panda.default_positions).distances) > 0.1  # the ready pose is clear


def test_urdf_collision_elements_become_capsules():
    urdf = """<robot name="r">
      <link name="base"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
      <link name="l1"><collision><origin xyz="0 0 0.2" rpy="0 0 0"/>
        <geometry><cylinder radius="0.05" length="0.4"/></geometry></collision></link>
      <link name="l2"><collision><geometry><box size="0.1 0.2 0.6"/></geometry></collision>
        <collision><geometry><mesh filename="package://x.stl"/></geometry></collision></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/>
        <axis xyz="0 1 0"/><limit lower="-1" upper="1" velocity="1"/></joint>
    </robot>"""
    arm = arm_from_urdf(urdf, 'base', 'l2')
    sphere, cylinder, box = arm.capsules  # the mesh names no package: it is named among the unread
    assert arm.unread_geometry == ("robot_description: link 'l2' has no collision geometry from package://x.stl: "
                                   "'x.stl' is not a valid package name",)
    assert sphere.frame == 0 and sphere.radius == 0.1 and np.array_equal(sphere.a, sphere.b)
    np.testing.assert_allclose([cylinder.a, cylinder.b], [[0, 0, 0], [0, 0, 0.4]])
    assert cylinder.frame == 1 and cylinder.radius == 0.05
    # The box along its longest side (z), the radius its cross-section's half diagonal: it holds the box
    np.testing.assert_allclose([box.a, box.b], [[0, 0, -0.3], [0, 0, 0.3]])
    assert box.radius == pytest.approx(0.5 * np.hypot(0.1, 0.2))


def test_the_ur5_urdf_has_capsules_and_disables_the_pairs_that_always_touch(ur5):
    assert len(ur5.capsules) == 7
    assert {(ur5.frames[a], ur5.frames[b]) for a, b in ur5.disabled_collisions} == {
        ('base_link', 'upper_arm_link'), ('forearm_link', 'wrist_2_link')}


def test_the_xarm7_urdf_has_a_capsule_on_each_of_its_eight_links(xarm7):
    # link7 is both the last link and the hand frame: one capsule, on the link
    assert sorted({xarm7.frames[c.frame] for c in xarm7.capsules}) == ['link1', 'link2', 'link3', 'link4', 'link5',
                                                                       'link6', 'link7', 'link_base']
    assert len(xarm7.capsules) == 8 and all(0.04 <= c.radius <= 0.15 for c in xarm7.capsules)


def test_a_urdf_given_as_an_arm_file_is_refused_with_what_to_write():
    with pytest.raises(ArmFileError, match=r'xarm7.urdf: a URDF, not an arm file: name it in one \(kind: urdf'):
        load_arm(CONFIG / 'xarm7.urdf')


def test_a_collision_block_naming_an_unknown_link_is_refused(krpm4):
    data = {'kind': 'planar', 'joints': [{'name': f'j{i}', 'length': 1.0, 'lower': -1, 'upper': 1} for i in range(3)],
            'collision': {'capsules': [{'link': 'elbow', 'a': [0, 0, 0], 'b': [1, 0, 0], 'radius': 0.1}]}}
    with pytest.raises(ArmFileError, match=r"collision.capsules\[0\].link: frame 'elbow' is not a frame of the arm's "
                                           r"chain"):
        arm_from_dict(data, 'x.yaml')


def test_the_krpm_links_are_capsules_of_their_length(krpm4):
    assert [(c.frame, c.b.tolist(), c.radius) for c in krpm4.capsules] == [
        (i, [1.0, 0.0, 0.0], 0.05) for i in range(1, 5)]
    assert CollisionModel(krpm4).pairs.size == 0  # its links pass each other (parallel planes): obstacles only


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


class Drive:
    """A controller driving an arm that goes where it is commanded, with a scene, for `seconds`: the twist, or
    what `feed(controller)` commands each period."""

    def __init__(self, arm, twist, seconds, scene=(), q=None, feed=None, **parameters):
        self.arm, self.clock = arm, Clock()
        self.controller = Controller(arm, {**defaults(RRL_NODE, arm), **parameters}, self.clock, self.clock)
        for object_id, primitives, poses in scene:
            assert self.controller.collision_object(object_id, ADD, '', primitives, poses) is None
        judge = CollisionModel(arm)
        judge.scene(self.controller.pipeline.collisions.model.scene_arrays.obstacles)
        period = 1.0 / self.controller.parameters['rate']
        q = arm.default_positions.copy() if q is None else q.copy()
        self.judge = judge
        self.start, self.codes, self.messages, self.scene_clearance, self.self_clearance = q.copy(), [], [], [], []
        self.path = []
        for _ in range(round(seconds / period)):
            self.controller.joint_state(q.copy(), None, 0.0)
            if feed is None:
                self.controller.twist(np.asarray(twist, dtype=float), None, '')
            else:
                feed(self.controller)
            tick = self.controller.next_command(self.clock.t)
            self.codes.append(self.controller.last.code)
            self.messages.append(self.controller.last.message)
            command = tick.command
            if command is not None and command.interface == POSITION and command.values is not None:
                q = np.array(command.values)  # a position controller puts the arm at the angles
            else:
                q = q + np.asarray(tick.rates) * period
            self.path.append(q.copy())
            self.clock.t += period
            distances = judge.proximity(q).distances
            self.self_clearance.append(distances[:len(judge.pairs)].min(initial=np.inf))
            self.scene_clearance.append(distances[len(judge.pairs):].min(initial=np.inf))
        self.q = q

    def mujoco_contacts(self, every: int = 10) -> list:
        """What MuJoCo's collision detection finds along the run (every `every`th configuration and the last)."""
        contact = ContactJudge(self.judge)
        return [found for q in (*self.path[::every], self.path[-1]) for found in contact.contacts(q)]

    def hand_moved(self) -> np.ndarray:
        return forward_kinematics(self.arm, self.q).position - forward_kinematics(self.arm, self.start).position


TABLE = ('table', [(BOX, (0.4, 0.6, 0.1))], [((0.45, 0.0, 0.35), (0.0, 0.0, 0.0, 1.0))])  # top at z 0.4


@pytest.mark.parametrize('avoidance', ['redundancy', 'slow_down'])
def test_the_hand_driven_into_a_table_halts_before_it(panda, avoidance):
    # The ready pose's flange is at z 0.59, 0.19 m above the table's top; driven down at 0.1 m/s for 8 s
    run = Drive(panda, [0, 0, -0.1, 0, 0, 0], 8.0, [TABLE], collision_avoidance=avoidance)
    closest = min(run.scene_clearance)
    print(f'{avoidance}: the hand came down {-run.hand_moved()[2]:.3f} m, closest {1e3 * closest:.1f} mm;', end=' ')
    assert closest >= 0.9 * HALT  # no contact: it halted at the halt distance
    assert run.mujoco_contacts() == []  # nor does MuJoCo's collision detection find one
    assert run.codes[-1] == Code.HALT_FOR_COLLISION and "obstacle 'table'" in run.messages[-1]
    # README: the status names the pair and its distance, as the judge measures it (halted: where it stays)
    said = re.search(r"halted for collision: panda_link\d and obstacle 'table' at (-?\d+\.\d) mm$", run.messages[-1])
    assert said and float(said[1]) == pytest.approx(1e3 * run.scene_clearance[-1], abs=0.051), run.messages[-1]
    assert Code.DECELERATE_FOR_COLLISION in run.codes  # it slowed down before halting


@pytest.mark.parametrize('path', ['pose', 'jog', 'position', 'trajectory'])
def test_every_path_and_command_interface_halts_before_the_table(panda, path):
    # README: checked "on every path (twist, pose, jog, move_to execution) and every command interface": a
    # pose target 0.4 m under the ready hand, a jog of the shoulder forward, the twist down on the position
    # and trajectory interfaces (a move_to's plan is checked before it runs: the plan tests below)
    ready = forward_kinematics(panda, panda.default_positions)
    below = Pose(ready.position - [0.0, 0.0, 0.4], ready.rotation)
    feed = {'pose': lambda controller: controller.pose(below, None, ''),
            'jog': lambda controller: controller.joint_jog(['panda_joint2'], [0.2])}.get(path)
    interface = path if path in ('position', 'trajectory') else 'velocity'
    run = Drive(panda, [0, 0, -0.1, 0, 0, 0], 8.0, [TABLE], feed=feed, command_interface=interface)
    assert min(run.scene_clearance) >= 0.9 * HALT and run.codes[-1] == Code.HALT_FOR_COLLISION
    assert Code.DECELERATE_FOR_COLLISION in run.codes and run.mujoco_contacts() == []


def test_the_rates_are_scaled_by_the_square_root_of_the_distance_left(panda):
    # README: closing on the table inside scene_collision_proximity_threshold d_t, every rate is scaled by
    # sqrt((d - d_h) / (d_t - d_h)), d the clearance at the tick, d_h the halt distance, until the
    # acceleration limits take over the braking (the status says which): the hand's speed is that share of
    # the 0.1 m/s commanded, as with a constant deceleration (speed squared proportional to the distance left)
    run = Drive(panda, [0, 0, -0.1, 0, 0, 0], 8.0, [TABLE], collision_avoidance='slow_down')
    threshold = RRL_NODE['scene_collision_proximity_threshold'].default
    heights = [forward_kinematics(panda, q).position[2] for q in (run.start, *run.path)]
    period = 1.0 / RRL_NODE['rate'].default
    braking = [i for i, (code, message) in enumerate(zip(run.codes, run.messages))
               if code == Code.DECELERATE_FOR_COLLISION and 'acceleration_limits' not in message]
    share = np.array([(heights[i] - heights[i + 1]) / period / 0.1 for i in braking])
    clearance = np.array([run.scene_clearance[i - 1] for i in braking])  # where the tick was computed
    expected = np.sqrt((clearance - HALT) / (threshold - HALT))
    print(f'{len(braking)} ticks slowed from {clearance.max() * 1e3:.1f} to {clearance.min() * 1e3:.1f} mm; '
          f'share off the square root by at most {np.abs(share - expected).max():.1e}')
    assert len(braking) > 50 and expected.min() < 0.6  # a good part of the braking, down to under 60%
    np.testing.assert_allclose(share, expected, atol=1e-3)
    # the status names the nearest pair and its distance, as the judge measures it
    assert all(run.messages[i].startswith(f'slowed to {e:.0%} for collision: ') and "and obstacle 'table'" in
               run.messages[i] and run.messages[i].endswith(f' at {1e3 * d:.1f} mm')
               for i, e, d in zip(braking, expected, clearance))


def test_motion_that_opens_the_gap_is_not_slowed(panda):
    down = Drive(panda, [0, 0, -0.1, 0, 0, 0], 8.0, [TABLE])
    assert down.codes[-1] == Code.HALT_FOR_COLLISION
    up, free = (Drive(panda, [0, 0, 0.1, 0, 0, 0], 0.5, scene, q=down.q) for scene in ([TABLE], ()))
    assert up.codes == free.codes and np.array_equal(up.q, free.q)  # as if there were no table


def test_check_collisions_false_drives_into_the_table(panda):
    run = Drive(panda, [0, 0, -0.1, 0, 0, 0], 3.0, [TABLE], check_collisions=False)
    assert min(run.scene_clearance) < 0.0 and Code.HALT_FOR_COLLISION not in run.codes
    assert any('obstacle0' in contact for contact in run.mujoco_contacts())  # MuJoCo sees the hand in the table


# The hand pulled 0.3 m toward the base: the elbow comes down and back, onto a ball
BALL = ('ball', [(SPHERE, (0.05,))], [((-0.35, 0.0, 0.30), (0.0, 0.0, 0.0, 1.0))])


@pytest.fixture(scope='module')
def elbow_onto_the_ball(panda):
    """The hand pulled 0.3 m toward the base in 3 s, with each collision_avoidance and ('default') without one."""
    modes = {'default': {}, **{mode: {'collision_avoidance': mode} for mode in ('redundancy', 'slow_down')}}
    return {name: Drive(panda, [-0.1, 0, 0, 0, 0, 0], 3.0, [BALL], **values) for name, values in modes.items()}


def path_share(run):
    """The share of the hand's 0.3 m toward the base that it did."""
    return -run.hand_moved()[0] / 0.3


def test_the_redundancy_steers_the_elbow_clear_where_slowing_down_halts(elbow_onto_the_ball):
    runs = {mode: elbow_onto_the_ball[mode] for mode in ('redundancy', 'slow_down')}
    shares = {mode: path_share(run) for mode, run in runs.items()}
    clearance = {mode: min(run.scene_clearance) for mode, run in runs.items()}
    print(f"hand path done: redundancy {shares['redundancy']:.0%} (closest {1e3 * clearance['redundancy']:.0f} mm), "
          f"slow_down {shares['slow_down']:.0%} (closest {1e3 * clearance['slow_down']:.0f} mm);", end=' ')
    assert shares['redundancy'] >= 0.9 and shares['slow_down'] < 0.6
    assert clearance['redundancy'] >= 0.9 * RRL_NODE['scene_collision_proximity_threshold'].default
    assert any('steering clear of' in m for m in runs['redundancy'].messages)
    assert runs['redundancy'].mujoco_contacts() == runs['slow_down'].mujoco_contacts() == []
    # The hand kept its line (integrating the commands, it drifts 0.4 mm in z with no ball)
    assert np.abs(runs['redundancy'].hand_moved()[1:]).max() < 2e-3


def test_redundancy_is_the_default_collision_avoidance(elbow_onto_the_ball):
    # README: "`collision_avoidance: redundancy`, the default": without the parameter the arm steers as with it,
    # tick for tick, not as slow_down halts it
    runs = elbow_onto_the_ball
    assert np.array_equal(runs['default'].path, runs['redundancy'].path)
    assert runs['default'].messages == runs['redundancy'].messages
    assert path_share(runs['default']) >= 0.9 and path_share(runs['slow_down']) < 0.6


def test_self_collision_halts_the_panda_before_its_links_touch(panda):
    # Straight down from the ready pose, the forearm folds onto the upper arm
    run = Drive(panda, [0, 0, -0.1, 0, 0, 0], 10.0)
    assert min(run.self_clearance) >= 0.9 * HALT and run.mujoco_contacts() == []
    unchecked = Drive(panda, [0, 0, -0.1, 0, 0, 0], 10.0, check_collisions=False)
    assert ('capsule2', 'capsule5') in {contact[:2] for contact in unchecked.mujoco_contacts()}  # MuJoCo: touching
    assert run.codes[-1] == Code.HALT_FOR_COLLISION and 'panda_link2 and panda_link5' in run.messages[-1]


BAD_OBJECTS = {
    'unknown frame': ('world', [(BOX, (1, 1, 1))], [((0, 0, 0), (0, 0, 0, 1))],
                      "frame 'world' is not a frame of the arm's chain"),
    'NaN pose': ('', [(BOX, (1, 1, 1))], [((np.nan, 0, 0), (0, 0, 0, 1))], 'not a finite pose'),
    'zero quaternion': ('', [(BOX, (1, 1, 1))], [((0, 0, 0), (0, 0, 0, 0))], 'unit quaternion'),
    'zero size': ('', [(BOX, (1, 0, 1))], [((0, 0, 0), (0, 0, 0, 1))], 'dimensions must be finite and > 0'),
    'negative radius': ('', [(SPHERE, (-0.1,))], [((0, 0, 0), (0, 0, 0, 1))], 'dimensions must be finite and > 0'),
    'unknown type': ('', [(5, (1, 1, 1))], [((0, 0, 0), (0, 0, 0, 1))], 'type 5 is not one of BOX (1)'),
    'mismatched lengths': ('', [(BOX, (1, 1, 1))], [], '1 primitives but 0 primitive_poses'),
    'dimension count': ('', [(CYLINDER, (1,))], [((0, 0, 0), (0, 0, 0, 1))], 'a CYLINDER has 2 dimensions, not 1'),
}


@pytest.mark.parametrize('case', sorted(BAD_OBJECTS))
def test_a_bad_collision_object_is_refused_naming_it_and_nothing_changes(panda, case):
    frame, primitives, poses, reason = BAD_OBJECTS[case]
    controller = Controller(panda, defaults(RRL_NODE, panda), Clock(), Clock())
    assert controller.collision_object(*TABLE[:1], ADD, '', *TABLE[1:]) is None
    before = controller.pipeline.collisions.model.scene_arrays
    warning = controller.collision_object('table', ADD, frame, primitives, poses)
    assert "object 'table' refused" in warning and reason in warning
    assert controller.pipeline.collisions.model.scene_arrays is before


def test_an_unknown_operation_is_refused(panda):
    controller = Controller(panda, defaults(RRL_NODE, panda), Clock(), Clock())
    assert 'operation 3 is not ADD (0) or REMOVE (1)' in controller.collision_object('x', 3, '', [], [])


def test_the_latest_object_of_an_id_is_kept_and_remove_drops_it(panda):
    controller = Controller(panda, defaults(RRL_NODE, panda), Clock(), Clock())
    check = controller.pipeline.collisions.model
    controller.collision_object('a', ADD, '', [(SPHERE, (0.1,))], [((1, 0, 0), (0, 0, 0, 1))])
    controller.collision_object('b', ADD, 'panda_link8', [(BOX, (0.1, 0.1, 0.1))], [((0, 0, 0.05), (0, 0, 0, 1))])
    controller.collision_object('a', ADD, '', [(SPHERE, (0.2,)), (SPHERE, (0.3,))],
                                [((1, 0, 0), (0, 0, 0, 1)), ((2, 0, 0), (0, 0, 0, 1))])
    assert [(o.id, o.dimensions) for o in check.scene_arrays.obstacles] == [('a', (0.2,)), ('a', (0.3,)),
                                                                            ('b', (0.1, 0.1, 0.1))]
    assert check.scene_arrays.obstacles[2].frame == panda.frames.index('panda_link8')  # moves with the hand
    controller.collision_object('a', REMOVE, '', [], [])
    assert [o.id for o in check.scene_arrays.obstacles] == ['b']


def test_obstacle_poses_are_read_as_quaternions_x_y_z_w(panda):
    turn = (0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4))  # 90 deg about z
    obstacles, _ = obstacles_from(panda, 'x', '', [(BOX, (0.1, 0.2, 0.3))], [((0, 0, 0), turn)])
    np.testing.assert_allclose(obstacles[0].rotation, quaternion_matrix(turn))
    np.testing.assert_allclose(obstacles[0].rotation @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_thresholds_at_or_below_the_halt_distance_are_refused(panda):
    from krpm_ros.core.servo import ServoSettings
    with pytest.raises(ValueError, match='self_collision_proximity_threshold must be > collision_halt_distance'):
        ServoSettings.from_parameters({**defaults(RRL_NODE, panda), 'self_collision_proximity_threshold': 0.01})


def test_the_arm_files_load_with_their_geometry():
    assert len(load_arm(CONFIG / 'panda.yaml').capsules) == 8
    assert len(load_arm(CONFIG / 'krpm4_fig4.yaml').capsules) == 4


def test_an_obstacle_fixed_to_the_hand_is_drawn_where_the_hand_is(panda):
    from krpm_ros.core.markers import obstacle_shapes
    obstacles, _ = obstacles_from(panda, 'tool', 'panda_link8', [(CYLINDER, (0.2, 0.03))],
                                  [((0, 0, 0.1), (0, 0, 0, 1))])
    shape, = obstacle_shapes(panda, panda.default_positions, obstacles)
    hand = forward_kinematics(panda, panda.default_positions)
    np.testing.assert_allclose(shape.points[0], hand.position + hand.rotation @ [0, 0, 0.1], atol=1e-12)
    np.testing.assert_allclose(shape.rotation, hand.rotation, atol=1e-12)
    assert shape.kind == 'cylinder' and shape.extent == (0.06, 0.06, 0.2)


def ball_on_the_plan(krpm4, steps, **parameters):
    """A controller at Figure 4's start, the plan to Figure 4's target, and a ball put on that plan's path: with
    s = 1 between the plan's first two rows, where only the check between them looks (the arm goes from row
    to row in joint space).  (controller, target, the plan before the ball)."""
    from krpm_ros.core.kinematics import planar_pose
    clock = Clock()
    controller = Controller(krpm4, {**defaults(RRL_NODE, krpm4), **parameters}, clock, clock)
    controller.joint_state(np.radians([90.0, 0.0, -90.0, 0.0]), None, 0.0)
    target = planar_pose(3.0, 0.0, 0.0)  # the hand from (2, -2) to (3, 0)
    free, code, _ = controller.plan(target, None, steps)
    assert code == Code.OK and free.strategy == 'straight_line'
    hand = (free.hand_path[len(free.hand_path) // 2] if steps > 1 else
            forward_kinematics(krpm4, 0.5 * (free.positions[0] + free.positions[1])).position)
    assert controller.collision_object('ball', ADD, '', [(SPHERE, (0.05,))], [(hand, (0, 0, 0, 1))]) is None
    return controller, target, free


@pytest.mark.parametrize('steps', [80, 1])
def test_a_move_to_plan_through_an_obstacle_is_refused_in_collision(krpm4, steps):
    controller, target, _ = ball_on_the_plan(krpm4, steps, fallback='none')
    result, code, message = controller.plan(target, None, steps)
    assert code == Code.IN_COLLISION and not result.reached and "obstacle 'ball'" in message, message


@pytest.mark.parametrize('steps', [80, 1])
def test_the_joint_space_fallback_goes_around_the_obstacle(krpm4, steps):
    controller, target, straight = ball_on_the_plan(krpm4, steps)  # fallback: joint_space, the default
    result, code, message = controller.plan(target, None, steps)
    assert code == Code.OK and result.strategy == 'joint_space' and "obstacle 'ball'" in message, message
    assert max(result.position_error, result.orientation_error) <= 1e-6  # the target, by another path
    judge = CollisionModel(krpm4)
    judge.scene(controller.pipeline.collisions.model.scene_arrays.obstacles)
    rows = result.positions
    dense = np.vstack([a + (b - a) * t for a, b in zip(rows[:-1], rows[1:]) for t in np.linspace(0, 1, 50)])
    clearance = min(judge.proximity(q).distances.min() for q in dense)
    print(f'{message.split("; ")[-1]}; closest to the ball {1e3 * clearance:.1f} mm', end=' ')
    mujoco_judge = ContactJudge(judge)
    assert clearance >= HALT and [c for q in dense for c in mujoco_judge.contacts(q)] == []  # nor does MuJoCo


def test_when_no_path_is_free_the_fallback_answers_in_collision_and_nothing_moves(krpm4):
    # README: "When none is free, IN_COLLISION as above": a second ball on the target itself leaves no free
    # path to it (every posture at the target puts the hand in the ball); no plan is executed
    controller, target, _ = ball_on_the_plan(krpm4, 80)  # fallback: joint_space, the default
    assert controller.collision_object('on_target', ADD, '', [(SPHERE, (0.05,))],
                                       [(target.position, (0, 0, 0, 1))]) is None
    result, code, message = controller.plan(target, None, 80)
    print(message, end=' ')
    assert code == Code.IN_COLLISION and not result.reached and 'obstacle' in message, message
    assert 'no collision-free path found (4 postures at the target, 40 via points each)' in message  # as the README
    assert controller.execution is None


def test_the_fallbacks_via_points_are_seeded_the_same_request_plans_the_same_path(krpm4):
    # README: "one of 40 random via points about the middle of the line (seeded: the same request plans the
    # same path)"
    controller, target, _ = ball_on_the_plan(krpm4, 80)
    first, second = (controller.plan(target, None, 80) for _ in range(2))
    assert first[1] == Code.OK and 'through a via point' in first[2], first[2]
    assert np.array_equal(first[0].positions, second[0].positions) and first[2] == second[2]


def test_collision_matrix_prints_the_disabled_list_of_an_arm_file(capsys, tmp_path):
    from krpm_ros.tools.collision_matrix import main
    assert main(['panda.yaml', '--samples', '300']) == 0
    printed = capsys.readouterr().out
    assert printed.startswith('  disabled:') and '    - [panda_link5, panda_link7]  # always within' in printed
    bare = tmp_path / 'bare.yaml'  # an arm without capsules
    bare.write_text('kind: planar\njoints:\n' + ''.join(
        f'  - {{name: j{i}, length: 1, lower: -1, upper: 1}}\n' for i in range(3)))
    assert main([str(bare)]) == 1 and 'has no collision capsules' in capsys.readouterr().err


def test_collision_matrix_samples_as_the_readme_says(monkeypatch):
    # README: 10000 configurations, the pairs that never come within 2 cm (or always touch); for a URDF, the
    # pairs that touch at every one of 1000 samples are left out
    from krpm_ros.core import arm_file
    from krpm_ros.tools.collision_matrix import parse_args
    args = parse_args(['panda.yaml'])
    assert (args.samples, args.near) == (10000, 0.02)
    samples = []
    sample = arm_file.sampled_collision_matrix
    monkeypatch.setattr(arm_file, 'sampled_collision_matrix', lambda arm, count, **kw: samples.append(count) or
                        sample(arm, count, **kw))
    arm_file.arm_from_urdf((CONFIG / 'ur5.urdf').read_text(), 'base_link', 'tool0', str(CONFIG / 'ur5.urdf'))
    assert samples == [1000]


@pytest.mark.parametrize('interface', ['velocity', 'position'])
def test_an_obstacle_put_on_an_executing_move_to_ends_it_in_collision_far_from_it(krpm4, interface):
    # README: collisions are checked on every path, a move_to's execution too: Figure 4's move runs, and once
    # it is 40% of the way a ball appears on its path ahead of the hand (a scene update mid-move).  The plan
    # ahead is checked again: the move_to ends IN_COLLISION at once, and the arm stops (velocity: ramped down;
    # position: held where it is, which the plan's angles would otherwise have driven on into the ball)
    from krpm_ros.core.kinematics import planar_pose
    target, move = planar_pose(3.0, 0.0, 0.0), {'tick': 0}
    ended = []

    def feed(controller):
        if move['tick'] == 0:
            result, code, message = controller.plan(target, None, 80)
            assert code == Code.OK, message
            path = controller.timed(result)
            move['execution'] = controller.execute(path, target, lambda: ended.append(move['tick']))
            move['ball'] = result.hand_path[int(0.7 * len(result.hand_path))]
            move['appears'] = round(0.4 * path.duration * controller.parameters['rate'])
        elif move['tick'] == move['appears']:
            assert controller.collision_object('ball', ADD, '', [(SPHERE, (0.05,))], [(move['ball'], (0, 0, 0, 1))]) \
                is None
        move['tick'] += 1
    run = Drive(krpm4, None, 6.0, q=np.radians([90.0, 0.0, -90.0, 0.0]), feed=feed, command_interface=interface)
    ex = move['execution']
    assert ended == [move['appears']] and ex.code == Code.IN_COLLISION  # at the scene update, not later
    assert ex.message.startswith("the scene changed: the plan ahead passes link4 and obstacle 'ball' at "), \
        ex.message
    judge = CollisionModel(krpm4)
    judge.scene(run.controller.pipeline.collisions.model.scene_arrays.obstacles)
    clearance = min(judge.proximity(q).distances[len(judge.pairs):].min() for q in run.path)
    hand = forward_kinematics(krpm4, run.q).position
    print(f'{interface}: closest {clearance * 1e3:.1f} mm to the ball; the hand stopped '
          f'{np.linalg.norm(hand - [3, 0, 0]):.2f} m short of the target', end=' ')
    assert clearance > 0.1  # it stopped far from the ball: not at the halt distance
    assert np.ptp(np.array(run.path[-50:]), axis=0).max() < 1e-9  # and stays stopped
    run.judge = judge
    assert run.mujoco_contacts() == []
