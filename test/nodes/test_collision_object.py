"""Scene obstacles over ROS (processes): collision_object as a user publishes it (reliable, depth 10, as
`ros2 topic pub`), the arm (the mock and the MuJoCo-simulated one) halting before an obstacle, judged by
MuJoCo's own collision detection, REMOVE, and a bad object refused."""

import re

import numpy as np
import pytest

from conftest import CONFIG, deg
from mujoco_reference import ContactJudge
from ros_support import (arm_and_rrl_node, get_parameter, holds, in_mode, more_joint_states, move_to, parameters,
                         positions, set_parameter, sphere_object, stream, twist, wait_for)

from geometry_msgs.msg import TwistStamped  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.msg import CollisionObject, Status
from krpm_interfaces.srv import ResetJoints
from std_srvs.srv import Trigger

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.collision import SPHERE, CollisionModel, obstacles_from
from krpm_ros.core.kinematics import planar_pose
from krpm_ros.core.parameters import RRL_NODE
from krpm_ros.core.status import Code

ARM_FILE = str(CONFIG / 'krpm4.yaml')
ARM = load_arm(ARM_FILE)
START = deg(90, 0, -90, 0)  # the hand at x 2, z -2, its link along +x
BALL = (2.4, -2.0, 0.1)  # x, z, radius: 0.25 m ahead of the hand's capsule


def ball(operation=CollisionObject.ADD, position=BALL[:2], object_id='ball'):
    """The ball at (x, z) in the arm's plane."""
    return sphere_object(object_id, (position[0], 0.0, position[1]), BALL[2], operation)


@pytest.fixture(scope='module', params=['mock_arm_node', 'sim_arm_node'])
def ros(tmp_path_factory, request):
    with arm_and_rrl_node(tmp_path_factory.mktemp('node_logs'), ARM_FILE, arm_node=request.param) as client:
        client.arm_node = request.param
        client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        client.scene_pub = client.node.create_publisher(CollisionObject, '/collision_object', 10)
        wait_for(lambda: client.node.count_subscribers('/collision_object') > 0, 10, 'rrl_node does not subscribe')
        yield client


def test_collision_object_is_subscribed_reliable_and_volatile_as_moveit_publishes_it(ros):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    info, = ros.node.get_subscriptions_info_by_topic('/collision_object')
    assert (info.qos_profile.reliability, info.qos_profile.durability) == (ReliabilityPolicy.RELIABLE,
                                                                          DurabilityPolicy.VOLATILE)


@pytest.fixture
def fresh(ros):
    ros.call(Trigger, '/rrl_node/stop', Trigger.Request())
    assert ros.call(ResetJoints, f'/{ros.arm_node}/reset', ResetJoints.Request(positions=START.tolist())).success
    wait_for(lambda: in_mode(ros, Status.MODE_IDLE), 5, 'rrl_node not idle')
    # joint_states come in order: once one is at the start, none from before the reset is still to come
    wait_for(lambda: holds(ros.joint_states.last(), ARM.joint_names, START, 1e-6), 5,
             'no joint_states at the start after the reset')
    ros.joint_states.clear()
    ros.status.clear()
    return ros


def ball_model():
    model = CollisionModel(ARM)
    obstacles, _ = obstacles_from(ARM, 'ball', '', [(SPHERE, (BALL[2],))], [((BALL[0], 0.0, BALL[1]), (0, 0, 0, 1))])
    model.scene(obstacles)
    return model


def clearance(joint_states):
    """The smallest distance of the arm's capsules from the ball over the joint_states."""
    model = ball_model()
    return min(model.proximity(q).distances[len(model.pairs):].min() for q in positions(joint_states, ARM.joint_names))


def test_the_hand_driven_at_an_obstacle_halts_before_it_and_goes_on_once_it_is_removed(fresh):
    fresh.scene_pub.publish(ball())
    halted = lambda: any(s.code == Code.HALT_FOR_COLLISION for s in fresh.status.snapshot())  # noqa: E731
    stream(fresh.twist_pub, twist(x=0.1), 20.0, until=halted)
    assert halted(), [s.message for s in fresh.status.snapshot()[-3:]]
    status = next(s for s in fresh.status.snapshot() if s.code == Code.HALT_FOR_COLLISION)
    assert "link4 and obstacle 'ball'" in status.message
    assert any(s.code == Code.DECELERATE_FOR_COLLISION for s in fresh.status.snapshot())  # slowed first
    halt = RRL_NODE['collision_halt_distance'].default
    assert clearance(fresh.joint_states.snapshot()) >= 0.9 * halt  # every measured configuration clear of it
    judge = ContactJudge(ball_model())  # and MuJoCo's collision detection finds no contact at any of them
    assert [c for q in positions(fresh.joint_states.snapshot()[::5], ARM.joint_names) for c in judge.contacts(q)] == []

    fresh.scene_pub.publish(ball(CollisionObject.REMOVE))
    fresh.status.clear()
    moving = lambda: any(s.code == Code.OK and s.mode == Status.MODE_TWIST for s in fresh.status.snapshot())  # noqa
    stream(fresh.twist_pub, twist(x=0.1), 10.0, until=moving)
    assert moving(), [s.message for s in fresh.status.snapshot()[-3:]]
    fresh.joint_states.clear()
    stream(fresh.twist_pub, twist(x=0.1), 10.0, until=lambda: clearance(fresh.joint_states.snapshot()) < 0.0
           if len(fresh.joint_states.snapshot()) > 10 else False)
    assert clearance(fresh.joint_states.snapshot()) < 0.0  # the hand passes where the ball was


def test_a_move_to_through_the_ball_is_refused_in_collision_naming_the_row_and_nothing_moves(fresh):
    # README's IN_COLLISION row: the hand's straight line from (2, -2) to (3, -2) runs through the ball
    fresh.scene_pub.publish(ball())
    target = planar_pose(3.0, -2.0, 0.0)
    with parameters(fresh, fallback='none'):
        # plan-only until rrl_node has the ball (the topic and the service are not ordered), then executed
        wait_for(lambda: move_to(fresh, target, execute=False).code == Code.IN_COLLISION, 10, 'the ball not taken')
        response = move_to(fresh, target)
    fresh.scene_pub.publish(ball(CollisionObject.REMOVE))
    assert not response.success and response.code == Code.IN_COLLISION, response.message
    assert re.search(r"the plan passes link4 and obstacle 'ball' at -?[\d.]+ mm \(< collision_halt_distance\) "
                     r'by row \d+ of \d+: not executed', response.message), response.message
    seen = more_joint_states(fresh, 50)
    assert all(holds(msg, ARM.joint_names, START, 1e-6) for msg in fresh.joint_states.snapshot()[seen:])


def test_a_bad_object_is_refused_naming_it(fresh):
    msg = ball(object_id='bad', position=(np.nan, -2.0))
    fresh.scene_pub.publish(msg)
    refused = lambda: any(s.code == Code.BAD_INPUT and "object 'bad' refused" in s.message  # noqa: E731
                          for s in fresh.status.snapshot())
    wait_for(refused, 10, lambda: [s.message for s in fresh.status.snapshot()[-3:]])
    assert 'not a finite pose' in next(s.message for s in fresh.status.snapshot() if "'bad'" in s.message)
    # Nothing else changed: the hand moves on along x, no obstacle in its way
    fresh.status.clear()
    stream(fresh.twist_pub, twist(x=0.1), 3.0)
    assert not any(s.code in (Code.HALT_FOR_COLLISION, Code.DECELERATE_FOR_COLLISION) for s in fresh.status.snapshot())


def test_obstacles_are_drawn_on_markers_and_cleared_when_removed(fresh):
    from visualization_msgs.msg import Marker, MarkerArray
    markers = fresh.record(MarkerArray, '/rrl_node/markers')  # a default subscriber: the node draws while heard

    def drawn():
        last = markers.last()
        return [] if last is None else [m for m in last.markers if m.ns == 'obstacles']

    fresh.scene_pub.publish(ball())
    wait_for(lambda: drawn(), 10, 'no obstacle on ~/markers')
    sphere, = drawn()
    assert sphere.type == Marker.SPHERE and (sphere.pose.position.x, sphere.pose.position.z) == BALL[:2]
    assert sphere.scale.x == sphere.scale.y == sphere.scale.z == 2 * BALL[2]
    fresh.scene_pub.publish(ball(CollisionObject.REMOVE))
    wait_for(lambda: markers.last() is not None and not drawn() and any(
        m.action == Marker.DELETEALL for a in markers.snapshot() for m in a.markers), 10, 'the obstacle stays drawn')


def test_a_scene_published_at_once_is_taken_whole(fresh):
    # README: collision_object is taken with a history of 100, deep enough for a scene at once: 60 objects
    # published back to back (by a publisher as deep) are all in the scene rrl_node draws, and all go again
    if fresh.arm_node != 'mock_arm_node':
        pytest.skip("rrl_node's subscription: once")
    from visualization_msgs.msg import MarkerArray
    markers = fresh.record(MarkerArray, '/rrl_node/markers')
    scene = fresh.node.create_publisher(CollisionObject, '/collision_object', 100)
    wait_for(lambda: scene.get_subscription_count() > 0, 10, 'rrl_node does not subscribe')
    ids = [f'part{i}' for i in range(60)]

    def drawn():
        last = markers.last()
        return 0 if last is None else sum(m.ns == 'obstacles' for m in last.markers)
    try:
        for i, object_id in enumerate(ids):  # far from the arm: 10 m out, 0.3 m apart
            scene.publish(ball(position=(10.0 + 0.3 * i, 0.0), object_id=object_id))
        wait_for(lambda: drawn() == len(ids), 10, lambda: f'{drawn()} of {len(ids)} objects in the scene')
    finally:
        for object_id in ids:
            scene.publish(ball(CollisionObject.REMOVE, object_id=object_id))
    wait_for(lambda: drawn() == 0, 10, lambda: f'{drawn()} objects left after their REMOVE')
    fresh.node.destroy_publisher(scene)


def test_collision_parameters_are_set_as_people_type_them(fresh):
    # ros2 param set /rrl_node collision_halt_distance 0: an integer for a float parameter
    with parameters(fresh, collision_halt_distance=0, collision_avoidance='slow_down', check_collisions=False):
        assert get_parameter(fresh, 'collision_halt_distance') == 0.0
    refused = set_parameter(fresh, 'self_collision_proximity_threshold', 0)  # not above the halt distance
    assert not refused.successful and 'must be > collision_halt_distance' in refused.reason
    assert get_parameter(fresh, 'self_collision_proximity_threshold') == RRL_NODE[
        'self_collision_proximity_threshold'].default  # the old value kept
