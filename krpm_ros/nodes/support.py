"""What the nodes share: parameters declared from their tables, the arm from parameters or the
robot_description topic, a loop node, a clean spin."""

import os
import sys
from pathlib import Path

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from std_msgs.msg import String

from krpm_ros.core.arm_file import arm_from_urdf, find_arm_file, load_arm
from krpm_ros.core.parameters import ARM
from krpm_ros.nodes import stops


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


# As robot_state_publisher publishes robot_description: a late subscriber still gets the last URDF.
ROBOT_DESCRIPTION_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class LoopNode(Node):
    """A node whose hot work runs in a MessageLoop of its own (`self.loop`, made by the subclass).

    Its arm comes from the arm parameters: an arm file or a robot_description parameter at once,
    or the robot_description topic (robot_description_topic: true), in which case `arm` is None
    until the URDF comes (when_arm).  spin() asks alive() and calls halt() at the end.
    """

    def __init__(self, name):
        super().__init__(name)
        self.clock_handle = self.get_clock().handle
        self.arm = self.loop = None
        self.urdf = None  # the URDF text the arm came from (robot_description parameter or topic), else None
        self.start_failure = None  # why the node could not start with the arm of the topic
        self.arm_parameters = p = declare(self, ARM)
        if not p['robot_description_topic']:  # robot_description (a URDF string) wins over arm_file when set
            # ArmFileError (a ValueError) with the file, field and problem: spin says it and exits 1
            self.arm = (arm_from_urdf(p['robot_description'], p['base_link'], p['tip_link'])
                        if p['robot_description'] else load_arm(find_arm_file(p['arm_file'])))
            self.urdf = p['robot_description'] or None

    def when_arm(self, start):
        """Call start() once the arm is known: now, or when the robot_description topic brings its URDF.

        A URDF the arm cannot be built from is logged and the node waits for the next; the first
        good one makes the arm for the node's life (the parameters of the arm are fixed at start).
        """
        if self.arm is not None:
            self.warn_unread_geometry()
            start()
            return
        p = self.arm_parameters

        def take(msg):
            if self.arm is not None:
                return
            try:
                self.arm = arm_from_urdf(msg.data, p['base_link'], p['tip_link'])
                self.urdf = msg.data
            except ValueError as e:
                self.get_logger().error(f'robot_description topic: {e}; waiting for another')
                return
            self.warn_unread_geometry()
            try:
                start()
            except (ValueError, ParameterException) as e:  # a bad parameter for this arm: as at start-up, exit 1
                self.start_failure = str(e)
                self.get_logger().error(self.start_failure)
        self.create_subscription(String, 'robot_description', take, ROBOT_DESCRIPTION_QOS)
        self.get_logger().info('waiting for the URDF on the robot_description topic')

    def warn_unread_geometry(self):
        """Say which <collision> meshes of the URDF gave no geometry: those links are not checked."""
        for reason in self.arm.unread_geometry:
            self.get_logger().warn(f'{reason}; collisions of that link are not checked (install the package, or '
                                   'give the arm capsules in an arm file: config/README.md)')

    def now(self):
        """The node's clock (ROS time), s; without making an rclpy Time (5x the cost, twice a tick)."""
        return self.clock_handle.get_now().nanoseconds * 1e-9

    def wake(self, done):
        """Resume what awaits the Future `done` (an action's or service's callback), from any thread: the loop
        thread, where a goal or execution ends, has no executor of its own to run it."""
        done.set_result(True)
        if (executor := self.executor) is not None:
            executor.wake()  # the executor resumes the waiting callback now, not at its next spin timeout

    def alive(self):
        """False once the loop thread has failed or the node could not start (spin then stops the node)."""
        return self.start_failure is None and (self.loop is None or not self.loop.failed)

    def halt(self):
        """Stop the loop thread (if the arm came and it started)."""
        if self.loop is not None:
            self.loop.stop()

    def unfinished(self):
        """What a thread of the node still does that the interpreter's exit must not tear down, or None."""
        return None


def spin(node_class, executor_class=SingleThreadedExecutor, args=None):
    """Run a node until Ctrl-C or SIGTERM, then stop it cleanly; returns the exit code.

    The signal handlers only take note: raised inside a callback, a KeyboardInterrupt would
    leave that entity in use and destroy_node would spin forever; the loop checks the note
    every 0.1 s, then the node commands zero velocity before it goes (halt).  A LoopNode whose
    loop thread failed (alive() false) is stopped too.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stops.note()  # (the executables noted them before their imports already: krpm_ros.nodes.entry)
    try:
        node = node_class()
    except (ValueError, ParameterException) as e:  # a bad arm file or parameter: say which, no traceback
        print(f'{Path(sys.argv[0]).name}: {e}', file=sys.stderr)
        rclpy.try_shutdown()
        return 1
    executor = executor_class()
    executor.add_node(node)
    try:
        while not stops.NOTED and rclpy.ok() and node.alive():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        node.halt()
        executor.shutdown()
        unfinished = node.unfinished()
        if unfinished:
            node.get_logger().info(f'stopped before the control loop started ({unfinished}); the kernels '
                                   'compiled so far stay cached')
        node.destroy_node()
        rclpy.try_shutdown()
    code = 0 if node.alive() else 1  # a failed loop thread: exit code 1
    if unfinished:
        # A thread inside numba's compiler (LLVM, which runs without the GIL) would crash in the interpreter's
        # exit, which destroys LLVM's globals under it (SIGSEGV, SIGABRT): leave without that exit, once the
        # middleware's participant is gone (left to the exit, a participant never destroyed wedges the other
        # processes' shared-memory transport as a crash would)
        rclpy.get_default_context().destroy()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code
