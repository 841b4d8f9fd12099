"""demo: the paper's maneuvers on the running nodes, recorded to a bag, then plotted.

    demo [-o OUT] [--quick] [--only figure4,collision] [--arm sim]

Starts mock_arm_node (or with --arm sim the physics-simulated sim_arm_node) and rrl_node as separate
processes (the paper's 4-joint arm of config/, then its Figure 4 variant), drives them through Figures 2 to 6
and the step-size study with the ~/move_to service as a user's node would, then Figure 4 on sim_arm_node
with and without jerk limits, the Panda to one point with the full pose and with the position only, and
a twist that brings the arm's elbow onto a ball (collision_avoidance redundancy and slow_down), records
everything with bag_record, and makes the figures and table.md from
that bag with krpm_ros.demo.report (what plot_bag runs).  Runs without avoidance that pass a reach limit are
planned only: the arm's hard stops would not let them happen.
"""

import argparse
import re
import sys
import time
from datetime import datetime
from pathlib import Path

import numpy as np

from krpm_ros.bag.cli import MATCHED
from krpm_ros.demo.maneuvers import MANEUVERS

# What the bag records, and which node publishes it (joint_states: the arm node).
PUBLISHERS = {'/joint_states': 'mock_arm_node', '/velocity_controller/commands': 'rrl_node',
              '/rrl_node/status': 'rrl_node', '/rrl_node/joint_command': 'rrl_node',
              '/rrl_node/move_to/_service_event': 'rrl_node', '/rrl_node/markers': 'rrl_node',
              '/krpm_demo/maneuver': 'krpm_demo'}
TOPICS = list(PUBLISHERS)
ARM_NODES = {'mock': 'mock_arm_node', 'sim': 'sim_arm_node'}  # --arm
DOMAINS = range(150, 230)  # the demo's ROS domains: none of the tests' or the benchmarks'


def recorder_matched(recorder, topic):
    """How many publishers of `topic` bag_record (a NodeProcess) said it is matched with last; None before
    it said any."""
    said = re.findall(rf'^\[bag_record\] {re.escape(topic)}: (\d+) {re.escape(MATCHED)}$', recorder.output(), re.M)
    return int(said[-1]) if said else None


def run_maneuvers(client, recorder, maneuvers, log_dir, speed_scale, arm_node='mock_arm_node'):
    """Drive the nodes (rrl_node and an arm node: the maneuver's, else `arm_node`) through the maneuvers, one
    node pair per arm file, arm node and rrl_node settings; returns (name, response) pairs."""
    from krpm_interfaces.msg import CollisionObject, Status
    from krpm_interfaces.srv import MoveTo, ResetJoints
    from geometry_msgs.msg import TwistStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    from krpm_ros.core.arm_file import find_arm_file, load_arm
    from krpm_ros.harness.processes import NodeProcess, published, subscribed, wait_for
    from krpm_ros.core.status import Code

    label = client.node.create_publisher(String, '/krpm_demo/maneuver', 10)
    scene = client.node.create_publisher(CollisionObject, '/collision_object', 100)
    twists = client.node.create_publisher(TwistStamped, '/rrl_node/twist_cmd', 10)
    joint_states = client.record_sensor(JointState, '/joint_states')
    status = client.record(Status, '/rrl_node/status')
    results = []
    groups = {}  # the maneuvers of each node pair, in the order they come
    for m in maneuvers:
        groups.setdefault((m.arm_file, m.arm_node or arm_node, m.settings), []).append(m)
    for (arm_file, node_name, settings), group in groups.items():
        arm = load_arm(find_arm_file(arm_file))
        mock = NodeProcess(node_name, log_dir, arm_file=arm_file)
        # fallback none: the paper's straight line, also where it passes a limit (planned only then)
        rrl = NodeProcess('rrl_node', log_dir, arm_file=arm_file, trajectory_speed_scale=speed_scale,
                          fallback='none', **{name: list(value) if isinstance(value, tuple) else value
                                              for name, value in settings})
        try:
            for topic in TOPICS:  # nothing moves before the recorder hears every topic...
                wait_for(lambda: subscribed(client.node, topic, 'bag_record'), 30,
                         f'bag_record did not subscribe to {topic}')
            publishers = {**PUBLISHERS, '/joint_states': node_name}
            for topic, node in publishers.items():  # ...of these nodes: from the second arm on, the
                wait_for(lambda: published(client.node, topic, node), 30,  # recorder's subscriptions exist
                         f'{node} does not publish {topic}')
            for topic in PUBLISHERS:  # ...and the recorder is matched with them, as it says
                wait_for(lambda: recorder_matched(recorder, topic) == 1, 30,
                         f'bag_record is not matched with the publisher of {topic}: see {recorder.log_path}')
            status.clear()  # ...and before rrl_node has the arm node's joint_states (discovery can take seconds)
            wait_for(lambda: status.last() is not None and status.last().code != Code.NO_JOINT_STATE, 30,
                     f'rrl_node has no joint_states from {node_name}')
            for m in group:
                what = (f'twist {m.twist} for {m.seconds:g} s' if m.twist else
                        f'steps {m.steps:3} {"execute" if m.execute else "plan only"}')
                print(f'[demo] {m.figure:9} {m.name:26} algorithm {m.algorithm:17} {what} on {node_name}', flush=True)
                weights = list(m.fixed_weights) or [1.0] * len(m.start)
                param = Parameter(name='fixed_weights', value=ParameterValue(
                    type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=weights))
                result = client.call(SetParameters, '/rrl_node/set_parameters',
                                     SetParameters.Request(parameters=[param])).results[0]
                if not result.successful:
                    raise RuntimeError(f'fixed_weights refused: {result.reason}')
                start = np.radians(m.start).tolist()
                reset = client.call(ResetJoints, f'/{node_name}/reset', ResetJoints.Request(positions=start))
                if not reset.success:
                    raise RuntimeError(f'reset refused: {reset.message}')
                joint_states.clear()
                wait_for(lambda: _at(joint_states.last(), start), 10, f'{m.name}: the arm did not reach its start')
                time.sleep(0.2)  # the rrl_node must have this state too
                label.publish(String(data=m.name))
                time.sleep(0.05)
                if m.twist:
                    response = _drive_twist(client, m, twists, scene, label, joint_states)
                else:
                    request = MoveTo.Request(target=_target(arm, m), steps=m.steps, algorithm=m.algorithm,
                                             abig=m.abig, tolerance=float(np.radians(m.tolerance)),
                                             execute=m.execute, task_axes=m.task_axes)
                    response = client.call(MoveTo, '/rrl_node/move_to', request, timeout=120)
                print(f'[demo]           -> {"ok" if response.success else "FAILED"}: {response.message}', flush=True)
                results.append((m.name, response))
                time.sleep(0.1)
        finally:
            rrl.stop()
            mock.stop()
        for topic in PUBLISHERS:  # the next pair's publishers are told from these by the recorder's 0 between
            if topic != '/krpm_demo/maneuver':
                wait_for(lambda: recorder_matched(recorder, topic) == 0, 30,
                         f'bag_record is still matched with a stopped publisher of {topic}')
    return results


class TwistRun:
    """What the demo says of a twist maneuver (a move_to answers with a response; a twist has none)."""

    def __init__(self, success, message):
        self.success, self.message = success, message


def _drive_twist(client, maneuver, twists, scene, label, joint_states):
    """Put the maneuver's ball on collision_object, stream its twist for its seconds (at 50 Hz; the maneuver's
    command_timeout lets a loaded machine pause this process longer than the default's 0.25 s), stop the arm
    with ~/stop, wait for it to stand still, end the label ('') and take the ball away."""
    from geometry_msgs.msg import Pose, TwistStamped
    from krpm_interfaces.msg import CollisionObject
    from rclpy.duration import Duration
    from shape_msgs.msg import SolidPrimitive
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from krpm_ros.harness.processes import wait_for

    (x, y, z), radius = maneuver.obstacle
    ball = CollisionObject(id='demo_ball', operation=CollisionObject.ADD,
                           primitives=[SolidPrimitive(type=SolidPrimitive.SPHERE, dimensions=[radius])],
                           primitive_poses=[Pose()])
    ball.primitive_poses[0].position.x, ball.primitive_poses[0].position.y, ball.primitive_poses[0].position.z = x, y, z
    ball.primitive_poses[0].orientation.w = 1.0
    wait_for(lambda: scene.get_subscription_count() > 0, 30, 'rrl_node does not subscribe to collision_object')
    scene.publish(ball)
    if not scene.wait_for_all_acked(Duration(seconds=10)):
        return TwistRun(False, 'rrl_node did not take the ball on collision_object')
    dx, dz, dp = maneuver.twist
    msg = TwistStamped()
    msg.header.frame_id = 'base_link'
    msg.twist.linear.x, msg.twist.linear.z, msg.twist.angular.y = dx, dz, float(np.radians(dp))
    end = time.monotonic() + maneuver.seconds
    while time.monotonic() < end:
        twists.publish(msg)
        time.sleep(0.02)
    client.call(Trigger, '/rrl_node/stop', Trigger.Request())
    wait_for(lambda: _at_rest(joint_states), 10, f'{maneuver.name}: the arm did not stop')
    label.publish(String(data=''))
    scene.publish(CollisionObject(id='demo_ball', operation=CollisionObject.REMOVE))
    scene.wait_for_all_acked(Duration(seconds=10))
    return TwistRun(True, f'twist {maneuver.twist} for {maneuver.seconds:g} s past a ball of {radius:g} m')


def _target(arm, maneuver):
    """The move_to target Pose of a maneuver: a planar hand state (X, Z, P deg), or a spatial arm's hand
    position with the orientation the hand has at the start."""
    from krpm_ros.core.arm import PLANAR
    from krpm_ros.core.kinematics import Pose, forward_kinematics, planar_pose
    from krpm_ros.nodes.conversions import pose_to_msg

    if arm.kind == PLANAR:
        X, Z, P = maneuver.target
        return pose_to_msg(*planar_pose(X, Z, np.radians(P)))
    start = forward_kinematics(arm, np.radians(maneuver.start))
    return pose_to_msg(*Pose(np.asarray(maneuver.target, dtype=float), start.rotation))


def _at_rest(joint_states, count=10):
    """The last `count` joint_states (a MessageLog) all hold the same angles."""
    last = joint_states.snapshot()[-count:]
    return len(last) == count and all(np.array_equal(m.position, last[0].position) for m in last)


def _at(msg, positions):
    return msg is not None and len(msg.position) == len(positions) and np.allclose(msg.position, positions, atol=1e-9)


def main(argv=None):
    """Entry point of `ros2 run krpm_ros demo`."""
    parser = argparse.ArgumentParser(prog='demo', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('-o', '--output', default=None, help='output folder (default out/demo-DATE-TIME)')
    parser.add_argument('--quick', action='store_true', help='arm driven at full speed, for a short run')
    parser.add_argument('--only', default='', help='run only maneuvers whose name contains this, or one of these '
                        'separated by commas (e.g. figure4,collision)')
    parser.add_argument('--arm', choices=ARM_NODES, default='mock',
                        help='mock: the kinematic mock_arm_node (default); sim: the MuJoCo sim_arm_node')
    args = parser.parse_args(argv)
    from krpm_ros.demo.report import plot
    from krpm_ros.harness.processes import NodeProcess, RosClient, isolate_ros

    isolate_ros(DOMAINS)  # the demo must not drive, or hear, anybody's robot

    out = Path(args.output or Path('out') / datetime.now().strftime('demo-%Y%m%d-%H%M%S'))
    out.mkdir(parents=True, exist_ok=True)
    maneuvers = [m for m in MANEUVERS if any(part in m.name for part in args.only.split(','))]
    if not maneuvers:
        parser.error(f'no maneuver name contains {args.only!r}')
    logs = out / 'logs'
    logs.mkdir(exist_ok=True)
    t0 = time.monotonic()
    print(f'[demo] {len(maneuvers)} maneuvers; output in {out}', flush=True)
    client = RosClient('krpm_demo')
    recorder = NodeProcess('bag_record', logs, cli=['-o', str(out / 'bag'), *TOPICS])
    try:
        results = run_maneuvers(client, recorder, maneuvers, logs, 1.0 if args.quick else 0.5, ARM_NODES[args.arm])
    except KeyboardInterrupt:
        print('[demo] interrupted: stopping the nodes', file=sys.stderr)
        return 130
    finally:
        if recorder.stop() != 0:
            print(f'[demo] bag_record did not stop cleanly: see {recorder.log_path}', file=sys.stderr)
        client.close()
    print(f'[demo] recorded {out / "bag"}; plotting...', flush=True)
    files = plot(out / 'bag', out)
    failed = [name for name, r in results if not r.success and dict((m.name, m) for m in maneuvers)[name].execute]
    table = out / 'table.md'
    tabled = {line.split('|')[1].strip() for line in table.read_text().splitlines()[2:]} if table.exists() else set()
    missing = [m.name for m in maneuvers if m.name not in tabled]
    if missing:
        print(f'[demo] not in the bag (the recorder missed their move_to events): {missing}', file=sys.stderr)
    print(f'[demo] done in {time.monotonic() - t0:.0f} s. Outputs:')
    for f in files:
        print(f'  {f}')
    if failed:
        print(f'[demo] executed maneuvers that failed: {failed}', file=sys.stderr)
    return 1 if failed or missing else 0


if __name__ == '__main__':
    sys.exit(main())
