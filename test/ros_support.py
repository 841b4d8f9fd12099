"""Helpers for tests (and benchmarks) that run the installed nodes as separate processes.

Each test session gets its own ROS_DOMAIN_ID and localhost-only discovery, so
parallel runs on one machine do not hear each other.  Importing this module
sets that environment, so import it before anything that starts ROS.
"""

import os
from contextlib import contextmanager

import numpy as np

from krpm_ros.nodes.processes import NodeProcess, RosClient, executable, isolate_ros, wait_for  # noqa: F401

DOMAINS = range(10, 100)  # the ROS domains of the tests and benchmarks: none of the demo's
isolate_ros(DOMAINS)
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')

from geometry_msgs.msg import TwistStamped  # noqa: E402
from krpm_interfaces.msg import Status  # noqa: E402
from krpm_interfaces.srv import MoveTo  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402

from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from krpm_ros.nodes.conversions import pose_to_msg  # noqa: E402
from krpm_ros.core.status import Code  # noqa: E402


@contextmanager
def arm_and_rrl_node(logs, arm_file, mock_params=(), rrl_params=()):
    """mock_arm_node and rrl_node running (timeouts wider than the defaults: a loaded machine
    pauses processes), and a RosClient recording joint_states, the commands and ~/status
    (client.joint_states, .commands, .status; the processes as client.mock, client.rrl).
    Both nodes must stop cleanly (exit 0 on SIGTERM) at the end."""
    mock = NodeProcess('mock_arm_node', logs, arm_file=arm_file, **{'command_timeout': 0.3, **dict(mock_params)})
    rrl = NodeProcess('rrl_node', logs, arm_file=arm_file, **{'joint_state_timeout': 0.5, **dict(rrl_params)})
    client = RosClient()
    client.mock, client.rrl = mock, rrl
    client.joint_states = client.record(JointState, '/joint_states')  # as a default rclpy user subscribes
    client.commands = client.record(Float64MultiArray, '/velocity_controller/commands')
    client.status = client.record(Status, '/rrl_node/status')
    try:
        # rrl_node has heard the mock arm (not only this client): discovery can take seconds on a loaded machine
        wait_for(lambda: client.status.last() is not None and client.status.last().code != Code.NO_JOINT_STATE
                 and client.joint_states.last() is not None, 30,
                 f'nodes did not come up:\n{rrl.output()}\n{mock.output()}')
        yield client
    finally:
        client.close()
        assert (rrl.stop(), mock.stop()) == (0, 0), (rrl.output(), mock.output())


def positions(joint_states, names):
    """(k, n) joint positions, in the order of `names`, of recorded JointState messages."""
    rows = []
    for msg in joint_states:
        index = [list(msg.name).index(n) for n in names]
        rows.append(np.asarray(msg.position)[index])
    return np.array(rows)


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

    `ros.status` must record NODE/status.  Destroy the client when done.
    """
    from krpm_interfaces.msg import Status
    client = ros.node.create_client(MoveTo, f'{node}/move_to')
    assert client.wait_for_service(15), f'no {node}/move_to'
    future = client.call_async(MoveTo.Request(target=pose_to_msg(*target), steps=steps, algorithm=algorithm,
                                              execute=True))
    wait_for(lambda: ros.status.last().mode == Status.MODE_TRAJECTORY, 15,  # a loaded machine is slow to match
             f'the move did not start (move_to answered: {future.done() and future.result().message})')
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


def set_parameter(ros, name, value, node='/rrl_node'):
    """Set one parameter of a node; its SetParametersResult."""
    request = SetParameters.Request(parameters=[parameter_msg(name, value)])
    return ros.call(SetParameters, f'{node}/set_parameters', request).results[0]
