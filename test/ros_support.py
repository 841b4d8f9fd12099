"""Helpers for tests (and benchmarks) that run the installed nodes as separate processes.

Each test session gets its own ROS_DOMAIN_ID and localhost-only discovery, so
parallel runs on one machine do not hear each other.  Importing this module
sets that environment, so import it before anything that starts ROS.
"""

import os
import time
from contextlib import contextmanager

import numpy as np

from krpm_ros.harness.processes import NodeProcess, RosClient, executable, isolate_ros, wait_for  # noqa: F401

DOMAINS = range(10, 100)  # the ROS domains of the tests and benchmarks: none of the demo's
isolate_ros(DOMAINS)
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')

from geometry_msgs.msg import Pose, TwistStamped  # noqa: E402
from krpm_interfaces.msg import CollisionObject, Status  # noqa: E402
from krpm_interfaces.srv import MoveTo  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.parameter import parameter_value_to_python  # noqa: E402

from sensor_msgs.msg import JointState  # noqa: E402
from shape_msgs.msg import SolidPrimitive  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from krpm_ros.nodes.conversions import pose_to_msg  # noqa: E402
from krpm_ros.core.status import Code  # noqa: E402
# The node's thresholds, imported (never copied) by the tests from this one place.
from krpm_ros.core.controller import SLOW_SHARE  # noqa: E402,F401
from krpm_ros.core.inputs import WARN_PERIOD  # noqa: E402,F401


# The environment of a process a test SIGKILLs: Fast DDS over UDP only.  A process killed while it
# shares memory with others (Fast DDS's default transport on one host) can leave its peers' shared
# ports wedged, so that the survivors, this test process among them, stop receiving for a while
# (eProsima/Fast-DDS#5469): the tests after it then fail for no fault of the code under test.
KILLABLE = {**os.environ, 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}


@contextmanager
def arm_and_rrl_node(logs, arm_file, mock_params=(), rrl_params=(), arm_node='mock_arm_node'):
    """An arm node (mock_arm_node, or sim_arm_node) and rrl_node running (timeouts wider than the defaults:
    a loaded machine pauses processes), and a RosClient recording joint_states, the commands and ~/status
    (client.joint_states, .commands, .status; the processes as client.mock, client.rrl).
    Both nodes must stop cleanly (exit 0 on SIGTERM) at the end."""
    mock = NodeProcess(arm_node, logs, arm_file=arm_file, **{'command_timeout': 0.3, **dict(mock_params)})
    rrl = NodeProcess('rrl_node', logs, arm_file=arm_file, **dict(rrl_params))
    client = RosClient()
    client.mock, client.rrl = mock, rrl
    # Sensor QoS: at 500 Hz a reliable Python reader only adds acknowledgements to the mock's load;
    # test_node_interop subscribes as a default rclpy user does (reliable, depth 10) and hears the mock.
    client.joint_states = client.record_sensor(JointState, '/joint_states')
    client.commands = client.record(Float64MultiArray, '/velocity_controller/commands')
    client.status = client.record(Status, '/rrl_node/status')
    try:
        # rrl_node has heard the mock arm (not only this client): discovery can take seconds on a loaded machine
        wait_for(lambda: client.status.last() is not None and client.status.last().code != Code.NO_JOINT_STATE
                 and client.joint_states.last() is not None, 30,
                 lambda: f'nodes did not come up:\n{rrl.output()}\n{mock.output()}')
        yield client
    finally:
        client.close()
        assert (rrl.stop(), mock.stop()) == (0, 0), (rrl.output(), mock.output())


def sphere_object(object_id, centre, radius, operation=CollisionObject.ADD, frame_id='base_link'):
    """A collision_object message of one sphere of `radius` (m) at `centre` (x, y, z) in `frame_id`."""
    msg = CollisionObject(id=object_id, operation=operation)
    msg.header.frame_id = frame_id
    msg.primitives = [SolidPrimitive(type=SolidPrimitive.SPHERE, dimensions=[float(radius)])]
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(c) for c in centre)
    pose.orientation.w = 1.0
    msg.primitive_poses = [pose]
    return msg


def positions(joint_states, names):
    """(k, n) joint positions, in the order of `names`, of recorded JointState messages."""
    rows = []
    for msg in joint_states:
        index = [list(msg.name).index(n) for n in names]
        rows.append(np.asarray(msg.position)[index])
    return np.array(rows)


def more_joint_states(ros, count, timeout=10.0):
    """Wait until `count` more joint_states have come to ros.joint_states (what a test sees of the arm after a
    command or a refusal, however slow the machine is today); the index of the first of them."""
    seen = len(ros.joint_states.snapshot())
    wait_for(lambda: len(ros.joint_states.snapshot()) >= seen + count, timeout, f'{count} joint_states did not come')
    return seen


def in_mode(ros, mode):
    """Whether the latest ~/status heard (ros.status) is in `mode`; False before any (a fixture may have just
    cleared them)."""
    last = ros.status.last()
    return last is not None and last.mode == mode


def holds(msg, names, q, tolerance=1e-9):
    """Whether a JointState (None: not yet) holds the joint angles q (in the order of `names`)."""
    return msg is not None and np.abs(positions([msg], names)[0] - q).max() < tolerance


def stamps(msgs):
    """Header stamps of messages, s."""
    return np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs])


def twist(x=0.0, z=0.0, pitch=0.0, frame='base_link'):
    """A TwistStamped for a planar arm: linear.x, linear.z, angular.y."""
    msg = TwistStamped()
    msg.header.frame_id = frame
    msg.twist.linear.x, msg.twist.linear.z, msg.twist.angular.y = x, z, pitch
    return msg


def start_move_to(ros, target, steps=80, algorithm='graded', node='/rrl_node'):
    """Call NODE/move_to (executed) without waiting; (client, future) once NODE/status says it runs.

    `ros.status` must record NODE/status (cleared here: a status of an earlier move is not this one's).
    Destroy the client when done.
    """
    from krpm_interfaces.msg import Status
    client = ros.node.create_client(MoveTo, f'{node}/move_to')
    assert client.wait_for_service(15), f'no {node}/move_to'
    ros.status.clear()
    future = client.call_async(MoveTo.Request(target=pose_to_msg(*target), steps=steps, algorithm=algorithm,
                                              execute=True))
    wait_for(lambda: ros.status.last() is not None and ros.status.last().mode == Status.MODE_TRAJECTORY, 15,  # a loaded machine is slow to match
             lambda: f'the move did not start (move_to answered: {future.done() and future.result().message})')
    return client, future


def move_to(ros, target, steps=80, algorithm='graded', execute=True, node='/rrl_node', timeout=60, **fields):
    """Call NODE/move_to for a (position, rotation) target and wait for the response."""
    request = MoveTo.Request(target=pose_to_msg(*target), steps=steps, algorithm=algorithm, execute=execute,
                             **fields)
    return ros.call(MoveTo, f'{node}/move_to', request, timeout=timeout)


PARAMETER_KINDS = {bool: (ParameterType.PARAMETER_BOOL, 'bool_value'),
                   float: (ParameterType.PARAMETER_DOUBLE, 'double_value'),
                   str: (ParameterType.PARAMETER_STRING, 'string_value'),
                   int: (ParameterType.PARAMETER_INTEGER, 'integer_value')}


def parameter_msg(name, value):
    """An rcl_interfaces/Parameter of a Python value (bool, float, str, int, or a list of floats or of ints)."""
    if isinstance(value, list) and all(type(v) is int for v in value) and value:
        value_msg = ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=value)
    elif isinstance(value, list):
        value_msg = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=value)
    else:
        kind, field = PARAMETER_KINDS[type(value)]
        value_msg = ParameterValue(type=kind, **{field: value})
    return Parameter(name=name, value=value_msg)


def get_parameter(ros, name, node='/rrl_node'):
    """The value of one parameter of a node, as Python (a list for an array)."""
    value = ros.call(GetParameters, f'{node}/get_parameters', GetParameters.Request(names=[name])).values[0]
    return parameter_value_to_python(value)


def set_parameter(ros, name, value, node='/rrl_node'):
    """Set one parameter of a node; its SetParametersResult."""
    request = SetParameters.Request(parameters=[parameter_msg(name, value)])
    return ros.call(SetParameters, f'{node}/set_parameters', request).results[0]


def stamp_key(msg):
    """A message's header stamp as (sec, nanosec), exact (a float of epoch seconds keeps only ~0.2 us)."""
    return msg.header.stamp.sec, msg.header.stamp.nanosec


def matched(joint_states, joint_commands, names):
    """(q, w) per ~/joint_command whose stamp is that of a recorded joint_states: rates and their joints."""
    by_stamp = {stamp_key(m): m for m in joint_states}
    return [(positions([by_stamp[stamp_key(c)]], names)[0], np.array(c.velocity))
            for c in joint_commands if stamp_key(c) in by_stamp]


def stream(pub, msg, seconds, until=lambda: False):
    """Publish `msg` at 50 Hz (faster than command_timeout) for `seconds` or until `until()`."""
    end = time.monotonic() + seconds
    while time.monotonic() < end and not until():
        pub.publish(msg)
        time.sleep(0.02)


@contextmanager
def parameters(ros, node='/rrl_node', **values):
    """Set parameters of a node for the block, then put the old values back."""
    names = list(values)
    old = ros.call(GetParameters, f'{node}/get_parameters', GetParameters.Request(names=names)).values
    results = ros.call(SetParameters, f'{node}/set_parameters', SetParameters.Request(
        parameters=[parameter_msg(name, value) for name, value in values.items()])).results
    assert all(r.successful for r in results), [r.reason for r in results]
    try:
        yield
    finally:
        restore = [Parameter(name=name, value=value) for name, value in zip(names, old)]
        assert all(r.successful for r in ros.call(SetParameters, f'{node}/set_parameters',
                                                  SetParameters.Request(parameters=restore)).results)
