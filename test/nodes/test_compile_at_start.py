"""rrl_node started without its compiled core (a workspace built without setup.py's compile, a numba
upgrade): it says so once, serves ~/status and answers its services at once while it compiles."""

import os

import numpy as np
from ros_support import NodeProcess, RosClient, move_to, wait_for

from krpm_interfaces.msg import Status  # noqa: E402 (ros_support sets the environment)
from std_srvs.srv import SetBool, Trigger

from krpm_ros.core.arm_file import find_arm_file, load_arm
from krpm_ros.core.controller import Controller
from krpm_ros.core.joint_commands import VELOCITY, CommandShaper
from krpm_ros.core.kinematics import planar_pose
from krpm_ros.core.parameters import RRL_NODE, defaults
from krpm_ros.core.servo import within_limits
from krpm_ros.core.status import Code
from krpm_ros.core.warm_up import kernels, warm_up
from krpm_ros.nodes.conversions import JointStateReader
from krpm_ros.nodes.fixed_cdr import JointStateDecoder, JointStateEncoder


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


def test_a_control_tick_from_raw_joint_states_compiles_nothing():
    # The loop hands the core what a raw take decodes to; a kernel called with another layout than warm_up's
    # (a read-only view of the message's bytes is another numba type) compiles in the first control period:
    # seconds in which the arm gets no command.
    arm = load_arm(find_arm_file())
    warm_up(arm)
    signatures = {kernel: len(kernel.signatures) for kernel in kernels()}
    controller = Controller(arm, defaults(RRL_NODE, arm), lambda: 1000.0)
    raw = JointStateEncoder(arm.joint_names, '', ('position', 'velocity'))(1000, 0, arm.default_positions,
                                                                           np.zeros(arm.n))
    q, problem = JointStateReader(arm.joint_names).read(JointStateDecoder()(raw))
    assert controller.joint_state(q, problem, 1000.0) == (True, None)
    assert controller.twist(np.array([0.05, 0.0, 0.0]), None) is None
    out = controller.tick(1.0)
    assert out.code == Code.OK and np.abs(out.rates).max() > 0.01, out  # solved the RRL (eq. 8), not stopped
    assert within_limits(out.rates, controller.servo.settings.velocity_limits)
    controller.joint_command(CommandShaper(arm, VELOCITY), out)
    compiled_meanwhile = [kernel.__name__ for kernel in kernels() if len(kernel.signatures) != signatures[kernel]]
    assert compiled_meanwhile == []
