"""Helpers for tests that run the installed nodes as separate processes.

Each test session gets its own ROS_DOMAIN_ID and localhost-only discovery, so
parallel runs on one machine do not hear each other.  Importing this module
sets that environment, so import it before anything that imports rclpy.
"""

import os

import numpy as np

os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')

from krpm_ros.processes import NodeProcess, Recorder, RosClient, executable, wait_for  # noqa: E402,F401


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
