"""The tests' own ROS node (krpm_ros.harness.processes.RosClient): what it makes, it makes without killing its spin
thread, which every test of a module shares."""

import threading

import ros_support  # noqa: F401 (sets the environment: the tests' domains, localhost only)
from control_msgs.action import FollowJointTrajectory  # noqa: E402

from krpm_ros.harness import processes  # noqa: E402


def test_an_action_client_is_made_on_the_spin_thread(monkeypatch):
    """rclpy's ActionClient adds itself to the node before it has its lock: an executor counting the node's
    entities meanwhile dies of AttributeError '_lock' (ros2/rclpy#1589), and every later call of the module
    times out.  Made on the spin thread, no executor counts it half made."""
    made_on, real = [], processes.ActionClient

    def recorded(*args, **kwargs):
        made_on.append(threading.current_thread())
        return real(*args, **kwargs)

    ros = processes.RosClient('krpm_test_ros_client')
    try:
        monkeypatch.setattr(processes, 'ActionClient', recorded)
        clients = [ros.action_client(FollowJointTrajectory, f'/no_server_{i}') for i in range(5)]
        monkeypatch.undo()
        assert made_on == [ros.thread] * 5
        assert all(not client.server_is_ready() for client in clients) and ros.thread.is_alive()
    finally:
        ros.close()
