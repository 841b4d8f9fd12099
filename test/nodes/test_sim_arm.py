"""rrl_node driving the physics-simulated arm (sim_arm_node) through each command interface of
ros2_control's stock controllers: the paper's Figure 4 and Figure 6 maneuvers reach their targets and
keep the reach limits, the hand stays near the straight line, and a constant twist holds its speed.

One session (sim_arm_node + rrl_node) per interface and arm file: Figure 4's arm has joint 3 limited
at -100 deg, Figure 6's the +-160 deg of config/krpm4.yaml.  Everything is measured from the
simulated joint_states; `pytest -s` prints the path deviations and speeds (2-core machine: Figure 4
30-75 mm velocity, 17-21 mm position, about 31 mm trajectory; Figure 6 9-16 mm; hand speeds within
0.3% of 0.1 m/s).
"""

import time

import numpy as np
import pytest

from conftest import CONFIG
from ros_support import arm_and_rrl_node, move_to, parameters, positions, stamps, stream, twist, wait_for

from geometry_msgs.msg import PoseStamped, TwistStamped  # noqa: E402 (ros_support sets the environment)
from krpm_interfaces.srv import ResetJoints
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.goal_move import path_deviation
from krpm_ros.core.joint_commands import INTERFACES
from krpm_ros.core.kinematics import forward_kinematics, planar_pose, task_vector
from krpm_ros.demo.maneuvers import BY_NAME

MANEUVERS = [BY_NAME['figure4_graded'], BY_NAME['figure6_graded']]
# The hand's largest distance from the straight line to the target during execution, m: the plan's own
# (8 and 10 mm for these) plus the drives' lag and the overshoot past the target's end of the line.
# The plan starts and stops at rest within the acceleration limits.  Through the velocity interface
# rrl_node's tracking feedback acts on the measured joints while the drive lags, and Figure 4's hand
# overshoots its target by 25-75 mm (path deviations of 31-73 mm in 6 runs here); the position
# interface sends the plan's reference angles (17-21 mm), the trajectory interface the whole plan (about
# 31 mm).
PATH_DEVIATION = 0.15
SETTLED = 1e-6  # m and rad: where the hand is after settling
# rrl_node ends an execution when the hand is this close: a velocity servo has no position to hold, and the
# arm coasts on for a moment after the last command (well under SETTLED from here).
GOAL_TOLERANCE = 1e-7


@pytest.fixture(scope='module', params=[(i, m) for i in INTERFACES for m in MANEUVERS],
                ids=lambda p: f'{p[0]}-{p[1].name}')
def session(request, tmp_path_factory):
    interface, maneuver = request.param
    with arm_and_rrl_node(tmp_path_factory.mktemp('sim_logs'), str(CONFIG / maneuver.arm_file),
                          rrl_params={'command_interface': interface, 'algorithm': maneuver.algorithm,
                                      'goal_position_tolerance': GOAL_TOLERANCE,
                                      'goal_orientation_tolerance': GOAL_TOLERANCE},
                          # servoing streams one moving point at a time: a trajectory controller must take them
                          mock_params={'allow_nonzero_velocity_at_trajectory_end': interface == 'trajectory'},
                          arm_node='sim_arm_node') as client:
        client.arm, client.maneuver, client.interface = load_arm(str(CONFIG / maneuver.arm_file)), maneuver, interface
        client.twist_pub = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
        client.hand_pose = client.record(PoseStamped, '/rrl_node/hand_pose')
        yield client


def start_at(ros, q):
    """Stop rrl_node, put the simulated arm at rest at q, forget old messages."""
    ros.call(Trigger, '/rrl_node/stop', Trigger.Request())
    for attempt in range(3):  # the hold rrl_node sends as it stops (position, trajectory) may land after a reset
        assert ros.call(ResetJoints, '/sim_arm_node/reset', ResetJoints.Request(positions=list(q))).success
        ros.joint_states.clear()
        try:
            wait_for(lambda: len(ros.joint_states.snapshot()) > 5 and np.allclose(
                positions([ros.joint_states.last()], ros.arm.joint_names)[0], q, atol=1e-9), 3,
                lambda: f'the arm did not reset: {positions([ros.joint_states.last()], ros.arm.joint_names)[0] - q}')
            break
        except AssertionError:
            if attempt == 2:
                raise
    at = forward_kinematics(ros.arm, np.asarray(q)).position
    ros.hand_pose.clear()  # rrl_node has these joint_states too: its ~/hand_pose is their hand
    wait_for(lambda: (last := ros.hand_pose.last()) is not None and np.allclose(
        [last.pose.position.x, last.pose.position.y, last.pose.position.z], at, atol=1e-9), 5,
        'rrl_node does not have the reset joint_states')
    ros.joint_states.clear()  # from here on: the arm at rest at q


def hand(arm, q):
    """(k, 3) X, Z, P of joint angles (k, n)."""
    return np.array([task_vector(arm, forward_kinematics(arm, row)) for row in q])


def test_joint_states_carry_efforts_at_500_hz_with_the_mock_arms_qos(session):
    if session.maneuver is not MANEUVERS[0]:
        pytest.skip('once per interface: in the Figure 4 session')
    wait_for(lambda: [i for i in session.node.get_publishers_info_by_topic('/joint_states')
                      if i.node_name == 'sim_arm_node'], 10, 'sim_arm_node on /joint_states not discovered')
    (qos,) = [i.qos_profile for i in session.node.get_publishers_info_by_topic('/joint_states')
              if i.node_name == 'sim_arm_node']
    assert (qos.reliability, qos.durability) == (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
    # At rest at Figure 4's start (90, 0, -90, 0) deg the drives hold the links against gravity (-Z): links 1-2
    # hang straight down from joint 1, links 3-4 reach out along X from (0, -2).  Each drive's torque about
    # +Y is -g sum_j m_j (x of link j's centre - x of the joint) over the links it carries, 1 kg unit rods:
    # joints 1-3 carry levers 0.5 + 1.5 m, joint 4 0.5 m.
    start_at(session, np.radians([90.0, 0.0, -90.0, 0.0]))
    wait_for(lambda: len(session.joint_states.snapshot()) > 5, 5, 'no joint_states at rest')
    msg = session.joint_states.last()
    assert len(msg.position) == len(msg.velocity) == len(msg.effort) == session.arm.n
    index = [list(msg.name).index(name) for name in session.arm.joint_names]
    np.testing.assert_allclose(np.array(msg.effort)[index], -9.81 * np.array([2.0, 2.0, 2.0, 0.5]), rtol=1e-3)
    wait_for(lambda: len(session.joint_states.snapshot()) > 100, 10, 'too few joint_states')
    period = np.median(np.diff(stamps(session.joint_states.snapshot())))
    # at `rate`, 500 Hz by default (a loaded machine's late steps stretch the median by a few us: 2.0027 ms seen)
    assert period == pytest.approx(1 / 500, rel=1e-2)


def maneuver_settled(session):
    """From the session's maneuver's start, move_to its target and wait until the simulated hand settles there;
    returns the move_to's response and error(), the hand's |X, Z, P| error (m, m, rad) in the newest joint_states."""
    m, arm = session.maneuver, session.arm
    start_at(session, np.radians(m.start))
    X, Z, P = m.target
    response = move_to(session, planar_pose(X, Z, np.radians(P)), steps=m.steps, algorithm=m.algorithm)
    assert response.success, response.message

    def error():
        return np.abs(hand(arm, positions([session.joint_states.last()], arm.joint_names))[0] - [X, Z, np.radians(P)])
    wait_for(lambda: np.max(error()) < SETTLED, 5, 'the simulated hand did not settle at the target')
    return response, error


def test_maneuver_reaches_the_target_within_the_limits_near_the_line(session):
    m, arm = session.maneuver, session.arm
    X, Z, _ = m.target
    response, error = maneuver_settled(session)
    time.sleep(0.3)
    assert np.max(error()) < SETTLED, f'the hand left the target: {error()}'
    q = positions(session.joint_states.snapshot(), arm.joint_names)
    x = hand(arm, q)
    assert np.all(q >= arm.lower) and np.all(q <= arm.upper), 'a reach limit was passed'
    deviation = path_deviation(np.c_[x[:, 0], np.zeros(len(x)), x[:, 1]], np.r_[x[0, 0], 0.0, x[0, 1]],
                               np.array([X, 0.0, Z]))
    print(f'{m.name}: largest path deviation {deviation * 1e3:.3f} mm '
          f'(plan: {response.max_path_deviation * 1e3:.3f} mm)')
    assert deviation < PATH_DEVIATION


def test_constant_twist_holds_its_speed(session):
    if session.maneuver is not MANEUVERS[0]:
        pytest.skip('once per interface: in the Figure 4 session')
    arm = session.arm
    start_at(session, np.radians(session.maneuver.start))
    t_end = time.monotonic() + 1.5
    while time.monotonic() < t_end:
        session.twist_pub.publish(twist(x=0.1))
        time.sleep(0.02)
    msgs = session.joint_states.snapshot()
    t, x = stamps(msgs), hand(arm, positions(msgs, arm.joint_names))
    steady = (t > t[0] + 0.5) & (t < t[-1] - 0.3)  # after the start, before the stream's end
    vx, vz, vp = (np.polyfit(t[steady], x[steady, i], 1)[0] for i in range(3))
    print(f'{session.maneuver.arm_file}: hand speed {vx:.5f} m/s for 0.1 (z {vz:.2g}, pitch {vp:.2g})')
    assert vx == pytest.approx(0.1, rel=0.02)
    assert abs(vz) < 0.002 and abs(vp) < 0.002


def test_trajectory_servoing_sends_one_point_a_period_ahead_with_its_rates_stamped_0(session):
    # README: on the trajectory interface a twist is sent as MoveIt Servo sends it: one point a period
    # (1 / rate: 10 ms) ahead, with its rates, header stamp 0 (start on receipt).  Its rates move the hand
    # at the commanded 0.1 m/s along X (a finite difference of the forward kinematics).
    if session.interface != 'trajectory' or session.maneuver is not MANEUVERS[0]:
        pytest.skip('the trajectory interface, in the Figure 4 session')
    arm = session.arm
    sent = session.record(JointTrajectory, '/joint_trajectory_controller/joint_trajectory')
    start_at(session, np.radians(session.maneuver.start))
    stream(session.twist_pub, twist(x=0.1), 10.0, until=lambda: len(sent.snapshot()) > 50)
    moving = [m for m in sent.snapshot() if np.any(m.points[-1].velocities)]
    assert len(moving) > 20
    for msg in moving:
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
        assert tuple(msg.joint_names) == tuple(arm.joint_names) and len(msg.points) == 1
        point = msg.points[0]
        assert (point.time_from_start.sec, point.time_from_start.nanosec) == (0, 10_000_000)
    h = 1e-6
    q, w = (np.array([getattr(m.points[0], f) for m in moving[len(moving) // 2:]]) for f in ('positions', 'velocities'))
    hand_velocity = (hand(arm, q + h * w) - hand(arm, q)) / h
    np.testing.assert_allclose(hand_velocity, np.tile([0.1, 0.0, 0.0], (len(q), 1)), atol=2e-3)



def torque_peak(session, acceleration_limits=None):
    """The largest change of a simulated drive's torque from holding the arm at rest (N m) over the session's
    maneuver, run with acceleration_limits (one per joint) set for it."""
    changed = {} if acceleration_limits is None else {'acceleration_limits': list(acceleration_limits)}
    with parameters(session, **changed):
        maneuver_settled(session)
    effort = np.array([m.effort for m in session.joint_states.snapshot()])
    return np.abs(effort - effort[0]).max()


def test_a_plan_without_acceleration_limits_takes_the_drives_over_twice_the_torque(session):
    # README: without acceleration limits a move_to plan starts and ends at full speed and the commands jump:
    # through the velocity interface the simulated drives' torques peak at over twice those with the limits
    # (printed: 470-770 N m against 170-190 N m for Figures 4 and 6)
    if session.interface != 'velocity':
        pytest.skip('the velocity interface: the position and trajectory servos follow angles')
    m = session.maneuver
    ramped = torque_peak(session)
    unramped = torque_peak(session, [float('inf')] * session.arm.n)
    print(f'{m.name}: drive torques peak at {ramped:.0f} N m ramped, {unramped:.0f} N m without acceleration limits')
    assert unramped > 2 * ramped
