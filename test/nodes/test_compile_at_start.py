"""rrl_node started without its compiled core (a workspace built without setup.py's compile, a numba
upgrade): it says so once, serves ~/status and answers its services at once while it compiles."""

import os

from ros_support import NodeProcess, RosClient, move_to, wait_for

from krpm_interfaces.msg import Status  # noqa: E402 (ros_support sets the environment)
from std_srvs.srv import SetBool, Trigger

from krpm_ros.core.kinematics import planar_pose
from krpm_ros.core.status import Code


def test_rrl_node_says_it_compiles_and_answers_meanwhile(tmp_path):
    ros = RosClient('krpm_compile_test')
    status = ros.record(Status, '/rrl_node/status')
    # An empty numba cache: the node must compile all its kernels (tens of seconds); it is stopped before.
    node = NodeProcess('rrl_node', tmp_path, env={**os.environ, 'NUMBA_CACHE_DIR': str(tmp_path / 'numba')})
    try:
        wait_for(lambda: status.last() is not None, 30, f'no ~/status while compiling:\n{node.output()}')
        last = status.last()
        assert (last.mode, last.code) == (Status.MODE_IDLE, Code.NO_JOINT_STATE)
        assert last.message.startswith('compiling the core'), last.message
        planned = move_to(ros, planar_pose(0.4, 0.3, 0.0), timeout=10)
        assert not planned.success and planned.code == Code.NO_JOINT_STATE
        assert planned.message.startswith('not ready: compiling the core'), planned.message
        for srv_type, name, request in ((Trigger, 'stop', Trigger.Request()),
                                        (SetBool, 'pause', SetBool.Request(data=True))):
            answer = ros.call(srv_type, f'/rrl_node/{name}', request, timeout=10)
            assert not answer.success and answer.message.startswith('not ready: compiling the core'), name
        assert status.last().message.startswith('compiling the core'), 'compiled already: the answers prove nothing'
        log = node.output()
        assert log.count('the compiled core is missing or stale for this install') == 1, log
        assert f'kernels not cached in {tmp_path / "numba"}' in log, log
    finally:
        ros.close()
        assert node.stop() == 0, node.output()
