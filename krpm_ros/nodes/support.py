"""What the nodes share: parameters declared from their tables, the arm from parameters, a loop node, a clean spin."""

import signal
import sys
from pathlib import Path

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from krpm_ros.core.arm_file import arm_from_urdf, find_arm_file, load_arm
from krpm_ros.core.parameters import ARM


def descriptor(spec, read_only=None):
    """The ParameterDescriptor of a table entry: description, range of a number, choices, read-only.

    Dynamically typed, so that rclpy lets an integer for a double through to take_typed's
    conversion, and a wrong type through to the node's check, which refuses it in our words.
    read_only: overrides the entry's (declare sets a read-only parameter once, after converting it).
    """
    described = ParameterDescriptor(description=spec.description, dynamic_typing=True,
                                    read_only=spec.read_only if read_only is None else read_only)
    if spec.range is not None and spec.type is int:
        described.integer_range = [IntegerRange(from_value=spec.range[0], to_value=spec.range[1], step=1)]
    elif spec.range is not None and spec.type is float:
        described.floating_point_range = [FloatingPointRange(from_value=float(spec.range[0]),
                                                             to_value=float(spec.range[1]))]
    if spec.choices:
        described.additional_constraints = f"one of: {', '.join(spec.choices)}"
    return described


def declare(node, specs, arm=None):
    """Declare the parameters of a table (per-joint defaults from `arm`); returns {name: value}.

    A value given at start-up (-p, a params file) is taken as a user types it: `-p rate:=50`
    is 50.0 (Spec.convert); a wrong type raises ValueError naming the parameter, the type and the value.
    """
    values = {}
    for name, spec in specs.items():
        given = node.declare_parameter(name, spec.default_for(arm), descriptor(spec, read_only=False)).value
        value = values[name] = spec.convert(given)
        if Parameter.Type.from_parameter_value(value) != Parameter.Type.from_parameter_value(given):
            result = node.set_parameters([Parameter(name, value=value)])[0]  # the range check of a double
            if not result.successful:
                raise ValueError(result.reason)
        if spec.read_only:
            node.set_descriptor(name, descriptor(spec))
    return values


def take_typed(node, specs):
    """Convert what a user sets at run time (`ros2 param set /rrl_node rate 50`) to the parameter's type.

    A pre-set callback (rclpy calls it before the descriptors and the node's checks): an integer
    for a double becomes a double, integers in a list doubles; a value it cannot convert is left
    as given, for the node's check to refuse (krpm_ros.core.parameters.converted).
    """
    def convert(parameters):
        return [_typed(specs.get(p.name), p) for p in parameters]
    node.add_pre_set_parameters_callback(convert)


def _typed(spec, parameter):
    if spec is None:
        return parameter
    try:
        return Parameter(parameter.name, value=spec.convert(parameter.value))
    except ValueError:
        return parameter


def declare_arm(node):
    """Declare the arm parameters of a node and load the arm they name.

    robot_description (a URDF string) wins over arm_file when set.  Raises
    ArmFileError (a ValueError) with the file, field and problem.
    """
    p = declare(node, ARM)
    if p['robot_description']:
        return arm_from_urdf(p['robot_description'], p['base_link'], p['tip_link'])
    return load_arm(find_arm_file(p['arm_file']))


class LoopNode(Node):
    """A node whose hot work runs in a MessageLoop of its own (`self.loop`, made by the subclass).

    Its arm comes from the arm parameters; spin() asks alive() and calls halt() at the end.
    """

    def __init__(self, name):
        super().__init__(name)
        self.arm = declare_arm(self)
        self.clock_handle = self.get_clock().handle

    def now(self):
        """The node's clock (ROS time), s; without making an rclpy Time (5x the cost, twice a tick)."""
        return self.clock_handle.get_now().nanoseconds * 1e-9

    def alive(self):
        """False once the loop thread has failed (spin then stops the node)."""
        return not self.loop.failed

    def halt(self):
        """Stop the loop thread."""
        self.loop.stop()


def spin(node_class, executor_class=SingleThreadedExecutor, args=None):
    """Run a node until Ctrl-C or SIGTERM, then stop it cleanly; returns the exit code.

    The signal handlers only take note: raised inside a callback, a KeyboardInterrupt would
    leave that entity in use and destroy_node would spin forever; the loop checks the note
    every 0.1 s, then the node commands zero velocity before it goes (halt).  A LoopNode whose
    loop thread failed (alive() false) is stopped too.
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
    try:
        while not stop and rclpy.ok() and node.alive():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        node.halt()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if node.alive() else 1  # a failed loop thread: exit code 1
