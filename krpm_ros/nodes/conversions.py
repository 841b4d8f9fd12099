"""ROS messages <-> numpy arrays of the core, with the checks incoming messages need.

Readers return (value, None) or (None, reason): a bad message is a fact to
count and report, not an exception in a callback.
"""

import numpy as np
from geometry_msgs.msg import Point, Pose as PoseMsg, Quaternion
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from builtin_interfaces.msg import Duration, Time

from krpm_ros.core.arm import PLANAR
from krpm_ros.core.follow_trajectory import ReceivedTrajectory
from krpm_ros.core.kinematics import Pose
from krpm_ros.core.collision import BOX, CYLINDER, SPHERE
from krpm_ros.core.markers import LINE_STRIP, SOLIDS, SPHERES, TRIANGLES
from krpm_ros.core.rotations import matrix_quaternions, quaternion_matrix

MARKER_TYPES = {LINE_STRIP: Marker.LINE_STRIP, SPHERES: Marker.SPHERE_LIST, TRIANGLES: Marker.TRIANGLE_LIST,
                SOLIDS[BOX]: Marker.CUBE, SOLIDS[SPHERE]: Marker.SPHERE, SOLIDS[CYLINDER]: Marker.CYLINDER}
MARKER_MIN_POINTS = {LINE_STRIP: 2, SPHERES: 1, TRIANGLES: 3, **{kind: 1 for kind in SOLIDS.values()}}  # fewer: deleted

# Components of a TwistStamped that a planar arm can follow: linear.x, linear.z, angular.y.
PLANAR_TWIST = (0, 2, 4)


class JointStateReader:
    """Picks the arm's joints, by name, out of sensor_msgs/JointState messages."""

    def __init__(self, joint_names):
        self.joint_names = tuple(joint_names)
        self._index = {}  # names of a message -> indices of our joints in it

    def _indices(self, names):
        names = tuple(names)
        if names not in self._index:
            if len(set(names)) != len(names):
                return None, f'duplicated joint names {sorted({n for n in names if names.count(n) > 1})}'
            missing = [j for j in self.joint_names if j not in names]
            if missing:
                return None, f'missing joints {missing}'
            if len(self._index) > 16:  # a publisher that reorders names every message: do not grow
                self._index.clear()
            # None: the arm's joints, in its order (as its driver sends them): no index to pick them with
            self._index[names] = None if names == self.joint_names else np.array(
                [names.index(j) for j in self.joint_names])
        return self._index[names], None

    def read(self, msg):
        """The arm's joint positions (n,) from a JointState, or None and why it was refused."""
        if len(msg.position) != len(msg.name):
            return None, f'{len(msg.name)} names but {len(msg.position)} positions'
        index, problem = self._indices(msg.name)
        if problem:
            return None, problem
        # a copy: the positions of a raw take are a read-only view of its bytes, and a read-only
        # array is another signature for the compiled core (warm_up compiles the writable one)
        q = np.array(msg.position, dtype=float)
        if index is not None:
            q = q[index]
        if not np.isfinite(q).all():
            return None, 'NaN or infinite position'
        return q, None


def twist_to_task(arm, msg):
    """The task velocity of a geometry_msgs/TwistStamped in its own frame (planar: linear.x, linear.z, angular.y)."""
    t = msg.twist
    v = np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z])
    if not np.all(np.isfinite(v)):
        return None, 'NaN or infinite twist component'
    if arm.kind == PLANAR:
        off_plane = np.delete(v, PLANAR_TWIST)
        if np.any(off_plane != 0.0):
            return None, 'a planar arm follows only linear.x, linear.z and angular.y (others must be 0)'
        return v[list(PLANAR_TWIST)], None
    return v, None


def jog_from_msg(msg):
    """(names, velocities, displacements, duration) of a control_msgs/JointJog (its header is not used, as
    MoveIt Servo does not)."""
    return (list(msg.joint_names), np.asarray(msg.velocities, dtype=float), np.asarray(msg.displacements, dtype=float),
            float(msg.duration))


def pose_from_msg(msg):
    """The core Pose of a geometry_msgs/Pose, or None and why it is not a pose."""
    p = np.array([msg.position.x, msg.position.y, msg.position.z])
    q = np.array([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w])
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        return None, 'NaN or infinite pose component'
    norm = np.linalg.norm(q)
    if not 1e-3 < norm < 1e3:
        return None, f'orientation quaternion of norm {norm:.3g} is not a rotation'
    return Pose(p, quaternion_matrix(q)), None


def collision_object_from_msg(msg):
    """(id, operation, frame_id, primitives [(type, dimensions)], poses [(position, quaternion x y z w)]) of a
    krpm_interfaces/CollisionObject, as Controller.collision_object takes them."""
    poses = [((p.position.x, p.position.y, p.position.z), (p.orientation.x, p.orientation.y, p.orientation.z,
                                                          p.orientation.w)) for p in msg.primitive_poses]
    operation = msg.operation if isinstance(msg.operation, int) else int.from_bytes(msg.operation, 'little')
    return (msg.id, operation, msg.header.frame_id,
            [(int(p.type), tuple(float(v) for v in p.dimensions)) for p in msg.primitives], poses)


def pose_msgs(positions, rotations):
    """geometry_msgs/Pose messages of k positions (k, 3) and rotation matrices (k, 3, 3)."""
    quaternions = matrix_quaternions(rotations).tolist()
    return [PoseMsg(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))
            for (x, y, z), (qx, qy, qz, qw) in zip(np.asarray(positions, dtype=float).tolist(), quaternions)]


def pose_to_msg(position, rotation):
    """A geometry_msgs/Pose from a position (3,) and a rotation matrix (3, 3)."""
    return pose_msgs([position], [rotation])[0]


def trajectory_msg(joint_names, timed_path):
    """A trajectory_msgs/JointTrajectory of a TimedPath (positions and the rates between points)."""
    msg = JointTrajectory(joint_names=list(joint_names))
    positions, times = timed_path
    rates = np.zeros_like(positions)
    rates[:-1] = np.diff(positions, axis=0) / np.diff(times)[:, None]
    # Duration fields of every time in one go: a move_to response has s + 1 points
    sec = np.floor(times)
    nanosec = (np.round((times - sec) * 1e9).astype(np.int64) % 1000000000).tolist()
    msg.points = [JointTrajectoryPoint(positions=p, velocities=w, time_from_start=Duration(sec=t, nanosec=ns))
                  for p, w, t, ns in zip(positions.tolist(), rates.tolist(), sec.astype(np.int64).tolist(), nanosec)]
    return msg


def seconds(stamp):
    """s of a builtin_interfaces/Time or Duration."""
    return stamp.sec + stamp.nanosec * 1e-9


def duration_msg(seconds):
    """A builtin_interfaces/Duration of `seconds` (>= 0)."""
    sec, nanosec = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def time_msg(seconds):
    """A builtin_interfaces/Time of `seconds` of a clock."""
    sec, nanosec = divmod(int(round(seconds * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def trajectory_from_msg(msg):
    """The ReceivedTrajectory (core/follow_trajectory.py) of a trajectory_msgs/JointTrajectory: its points'
    fields, time_from_start and header stamp in s (stamp 0: start on receipt)."""
    points = msg.points
    return ReceivedTrajectory(list(msg.joint_names), [seconds(p.time_from_start) for p in points],
                              [list(p.positions) for p in points], [list(p.velocities) for p in points],
                              [list(p.accelerations) for p in points], [list(p.effort) for p in points],
                              seconds(msg.header.stamp))


def fill_plan_response(response, arm, result, timed, with_paths=True):
    """Put a goal-move result and its timed path (Controller.timed) into a MoveTo response: the timed
    trajectory, hand path, errors.

    with_paths false leaves the trajectory and hand path out (a request's omit_trajectory): their
    s + 1 points and poses, built as Python messages and (de)serialized, are most of a plan's answer time.
    """
    if with_paths:
        response.trajectory = trajectory_msg(arm.joint_names, timed)
        response.trajectory.header.frame_id = arm.base_frame
        response.hand_path = pose_msgs(result.hand_path, result.hand_rotations)
    response.position_error, response.orientation_error = result.position_error, result.orientation_error
    response.nr_iterations = result.nr_iterations
    response.max_path_deviation = result.max_path_deviation
    response.limit_margins = result.limit_margins.tolist()
    response.success = result.reached


def marker_array(shapes, header):
    """A visualization_msgs/MarkerArray of core.markers Shapes (namespace = the shape's name, id = its index)."""
    markers = []
    for i, shape in enumerate(shapes):
        marker = Marker(header=header, ns=shape.name, id=i, type=MARKER_TYPES[shape.kind])
        if len(shape.points) < MARKER_MIN_POINTS[shape.kind]:
            marker.action = Marker.DELETE
            markers.append(marker)
            continue
        if shape.rotation is not None:  # a solid at its pose
            marker.pose = pose_to_msg(shape.points[0], shape.rotation)
            marker.scale.x, marker.scale.y, marker.scale.z = (float(v) for v in shape.extent)
        else:
            marker.pose.orientation.w = 1.0
            marker.scale.x = marker.scale.y = marker.scale.z = float(shape.size)
            marker.points = [Point(x=x, y=y, z=z) for x, y, z in shape.points.tolist()]
        if shape.colors.ndim == 2:
            marker.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in shape.colors.tolist()]
            marker.color.a = 1.0
        else:
            r, g, b, a = shape.colors.tolist()
            marker.color = ColorRGBA(r=r, g=g, b=b, a=a)
        markers.append(marker)
    return MarkerArray(markers=markers)
