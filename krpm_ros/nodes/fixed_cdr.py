"""The control loops' two message types to and from their CDR bytes with numpy: the fast path of the hot topics.

rclpy turns each message into a Python object field by field (its take), and a
message object back into bytes (its publish); for the joint_states taken and the
two commands published every control tick this costs more CPU than the RRL step
itself.  A subscription made with `raw=True` takes the bytes, and `publish`
sends bytes as they are, so the loops read and write these two fixed layouts here:

    sensor_msgs/JointState:      Header header (int32 sec, uint32 nanosec, string frame_id),
                                 string[] name, float64[] position, float64[] velocity, float64[] effort
    std_msgs/Float64MultiArray:  MultiArrayLayout layout (MultiArrayDimension[] dim: string label,
                                 uint32 size, uint32 stride; uint32 data_offset), float64[] data

The encoding is the one ROS 2's middlewares write by default: a 4-byte encapsulation header
00 01 00 00 (CDR, little endian), then each primitive aligned to its size from the end of that
header, a string as uint32 length (its NUL counted) + bytes + NUL, a sequence as uint32 count +
elements (OMG DDS-XTypes 1.3, 7.4.1: Extended CDR encoding version 1, PLAIN_CDR; the rosbags
library's serializer writes the same bytes, which test/nodes/test_fixed_cdr.py checks).  Any other encapsulation (big endian,
XCDR2) is read by rclpy's own deserialize_message: this is a fast path for two layouts, not a CDR
library.
"""

import struct
from typing import NamedTuple

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

CDR_LE = b'\x00\x01\x00\x00'  # encapsulation header: plain CDR, little endian, no options
HEADER = len(CDR_LE)  # alignment counts from after it
UINT32 = struct.Struct('<I')
STAMP = struct.Struct('<iI')  # builtin_interfaces/Time: int32 sec, uint32 nanosec
FLOAT64 = np.dtype('<f8')
JOINT_STATE_ARRAYS = ('position', 'velocity', 'effort')
EMPTY = np.empty(0)  # the arrays a JointStateDecoder does not read
EMPTY.flags.writeable = False
EMPTY_LAYOUT = CDR_LE + bytes(8)  # Float64MultiArray's start when its layout is empty: dim count 0, data_offset 0


class JointStateView(NamedTuple):
    """The fields of a sensor_msgs/JointState (arrays read-only, over the message's bytes)."""

    sec: int
    nanosec: int
    frame_id: str
    name: tuple
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def _padded(offset, size):
    """`offset` (from the start of the bytes) moved up to a multiple of `size` counted after the header."""
    return offset + (-(offset - HEADER) % size)


# where the doubles of a Float64MultiArray with an empty layout start: after the data count, 8-aligned
EMPTY_LAYOUT_DATA = _padded(len(EMPTY_LAYOUT) + 4, 8)


def _read_string(raw, offset):
    """(string, offset after it) of the CDR string at `offset`."""
    offset = _padded(offset, 4)
    (length,) = UINT32.unpack_from(raw, offset)
    start = offset + 4
    # bytes that are no UTF-8 (a C++ publisher may send them) make a name no joint has, not a crash
    return raw[start:start + length - 1].decode(errors='replace'), start + length


def _read_float64s(raw, offset):
    """(read-only float64 array, offset after it) of the CDR float64 sequence at `offset`."""
    offset = _padded(offset, 4)
    (count,) = UINT32.unpack_from(raw, offset)
    offset += 4
    if not count:
        return EMPTY, offset
    offset = _padded(offset, 8)
    return np.frombuffer(raw, FLOAT64, count, offset), offset + 8 * count


class JointStateDecoder:
    """sensor_msgs/JointState bytes (a raw take) -> JointStateView.

    The frame and the names are decoded once: a driver sends the same ones every message, so after
    the first only their bytes are compared (a string and a name sequence are self-delimiting, so
    bytes that begin with the last message's whole frame and names hold the same ones).

    arrays: the fields of JOINT_STATE_ARRAYS to read (those after the last of them are not read and
    come empty: rrl_node reads the positions only).
    """

    def __init__(self, arrays=JOINT_STATE_ARRAYS):
        self._count = max((JOINT_STATE_ARRAYS.index(field) + 1 for field in arrays), default=0)
        self._block, self._frame_id, self._names = None, '', ()  # the bytes of the last frame and names, decoded

    def __call__(self, raw):
        if raw[:HEADER] != CDR_LE:
            return _view(deserialize_message(raw, JointState))
        sec, nanosec = STAMP.unpack_from(raw, HEADER)
        offset = HEADER + STAMP.size
        if self._block is not None and raw.startswith(self._block, offset):
            offset += len(self._block)
        else:
            offset = self._read_frame_and_names(raw, offset)
        arrays = [EMPTY] * len(JOINT_STATE_ARRAYS)
        for k in range(self._count):
            arrays[k], offset = _read_float64s(raw, offset)
        return JointStateView(sec, nanosec, self._frame_id, self._names, *arrays)

    def _read_frame_and_names(self, raw, start):
        frame_id, offset = _read_string(raw, start)
        offset = _padded(offset, 4)
        (count,) = UINT32.unpack_from(raw, offset)
        names, end = [], offset + 4
        for _ in range(count):
            name, end = _read_string(raw, end)
            names.append(name)
        self._block, self._frame_id, self._names = raw[start:end], frame_id, tuple(names)
        return end


def _view(msg):
    """JointStateView of a JointState message object (the slow path's result)."""
    return JointStateView(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, tuple(msg.name),
                          *(np.asarray(getattr(msg, field), dtype=float) for field in JOINT_STATE_ARRAYS))


def _write_string(out, text):
    out += bytes(_padded(len(out), 4) - len(out))
    data = text.encode() + b'\x00'
    out += UINT32.pack(len(data)) + data


class JointStateEncoder:
    """sensor_msgs/JointState bytes to publish: fixed names and frame, a new stamp and values each time.

    filled: which of position, velocity, effort carry n values (the others are empty), in the order
    the values are given to each call.
    """

    def __init__(self, names, frame_id, filled):
        self.n = len(names)
        out = bytearray(CDR_LE + STAMP.pack(0, 0))
        _write_string(out, frame_id)
        out += bytes(_padded(len(out), 4) - len(out)) + UINT32.pack(len(names))
        for name in names:
            _write_string(out, name)
        self._slots = {}  # filled field -> offset of its first value
        for field in JOINT_STATE_ARRAYS:
            count = self.n if field in filled else 0
            out += bytes(_padded(len(out), 4) - len(out)) + UINT32.pack(count)
            if count:
                out += bytes(_padded(len(out), 8) - len(out))
                self._slots[field] = len(out)
                out += bytes(8 * count)
        self._buffer = out
        self._values = [np.frombuffer(out, FLOAT64, self.n, self._slots[field]) for field in filled]

    def __call__(self, sec, nanosec, *values):
        """The bytes of the message with this stamp and the filled fields' values (n each, in filled's order)."""
        STAMP.pack_into(self._buffer, HEADER, sec, nanosec)
        for slot, value in zip(self._values, values, strict=True):
            slot[:] = value
        return bytes(self._buffer)


class Float64MultiArrayEncoder:
    """std_msgs/Float64MultiArray bytes of n values with an empty layout (what a JointGroupVelocityController
    reads): the bytes are laid out once, each call writes the values into them."""

    def __init__(self, n):
        head = EMPTY_LAYOUT + UINT32.pack(n)  # dim count 0, data_offset 0, data count
        data = EMPTY_LAYOUT_DATA if n else len(head)  # no alignment padding before an empty sequence
        self._buffer = bytearray(head.ljust(data + 8 * n, b'\x00'))
        self._values = np.frombuffer(self._buffer, FLOAT64, n, data)

    def __call__(self, data):
        """The bytes of the message whose data are `data` (n values)."""
        self._values[:] = data
        return bytes(self._buffer)


def float64_multi_array_data(raw):
    """The data (float64 array, read-only) of std_msgs/Float64MultiArray bytes (a raw take); the layout is skipped."""
    if raw.startswith(EMPTY_LAYOUT):  # as every command sender writes it: the data at a fixed place
        (count,) = UINT32.unpack_from(raw, len(EMPTY_LAYOUT))
        return np.frombuffer(raw, FLOAT64, count, EMPTY_LAYOUT_DATA) if count else EMPTY
    if raw[:HEADER] != CDR_LE:
        return np.asarray(deserialize_message(raw, Float64MultiArray).data, dtype=float)
    (dims,) = UINT32.unpack_from(raw, HEADER)
    offset = HEADER + 4
    for _ in range(dims):  # label, size, stride
        _, offset = _read_string(raw, offset)
        offset = _padded(offset, 4) + 8
    data, _ = _read_float64s(raw, _padded(offset, 4) + 4)  # past data_offset
    return data
