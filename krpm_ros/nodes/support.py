"""What the nodes share: parameter declaration, the arm from parameters, a clean spin."""

import signal
import sys
from pathlib import Path

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from krpm_ros.core.arm_file import DEFAULT_ARM, arm_from_urdf, find_arm_file, load_arm

def declare(node, name, default, description, low=None, high=None, read_only=False):
    """Declare a parameter with its description and, for numbers, its range; return its value."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if low is not None:
        if isinstance(default, int) and not isinstance(default, bool):
            descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high))]
    return node.declare_parameter(name, default, descriptor).value


def declare_arm(node):
    """Declare the arm parameters of a node and load the arm they name.

    robot_description (a URDF string) wins over arm_file when set.  Raises
    ArmFileError (a ValueError) with the file, field and problem.
    """
    arm_file = declare(node, 'arm_file', '',
                       'Arm data file (YAML, see config/README.md); empty: the paper\'s 4-joint arm, '
                       f'share/krpm_ros/config/{DEFAULT_ARM}. A bare file name is looked up in that folder.',
                       read_only=True)
    urdf = declare(node, 'robot_description', '',
                   'URDF of the robot (as robot_state_publisher takes it); when set it is used instead of '
                   'arm_file, with the chain from base_link to tip_link.', read_only=True)
    base = declare(node, 'base_link', 'base_link', 'URDF link the chain starts at (robot_description only).',
                   read_only=True)
    tip = declare(node, 'tip_link', 'tool0', 'URDF link of the hand (robot_description only).', read_only=True)
    if urdf:
        return arm_from_urdf(urdf, base, tip)
    return load_arm(find_arm_file(arm_file))


def spin(node_class, executor_class=SingleThreadedExecutor, args=None):
    """Run a node until Ctrl-C or SIGTERM, then stop it cleanly; returns the exit code.

    The signal handlers only take note: raised inside a callback, a KeyboardInterrupt would
    leave that entity in use and destroy_node would spin forever; the loop checks the note
    every 0.1 s, then the node commands zero velocity before it goes.  A node may have an
    alive() method (false when a loop thread of its own failed): spin then stops it too.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    try:
        node = node_class()
    except (ValueError, ParameterException) as e:  # a bad arm file or parameter: say which, no traceback
        print(f'{Path(sys.argv[0]).name}: {e}', file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    executor = executor_class()
    executor.add_node(node)
    alive = getattr(node, 'alive', lambda: True)  # a node whose own loop thread failed stops (exit code 1)
    try:
        while not stop and rclpy.ok() and alive():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        node.halt()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if alive() else 1
