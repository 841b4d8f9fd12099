"""The control loops' fast message path (krpm_ros.nodes.fixed_cdr) against rclpy's own serialization and rosbags'.

rclpy's serialize_message leaves its padding bytes (and a few after the end) as they were in
memory, so the bytes written here are compared byte for byte with rosbags' serializer (which
zeroes them) and decoded by rclpy's deserialize_message; the bytes read here come from rclpy.
"""

import numpy as np
import pytest
from hypothesis import given, strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from krpm_ros.nodes.fixed_cdr import (Float64MultiArrayEncoder, JointStateDecoder, JointStateEncoder,
                                      float64_multi_array_data)

STORE = get_typestore(Stores.ROS2_KILTED)
T = STORE.types
names = st.lists(st.text(st.characters(blacklist_categories=('Cs',), blacklist_characters='\x00'), max_size=12),
                 max_size=9)
floats = st.lists(st.floats(allow_nan=False, width=64), max_size=9)


def rosbags_joint_state(sec, nanosec, frame_id, name, position, velocity, effort):
    header = T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec),
                                      frame_id=frame_id)
    msg = T['sensor_msgs/msg/JointState'](header=header, name=list(name), position=np.array(position, float),
                                          velocity=np.array(velocity, float), effort=np.array(effort, float))
    return STORE.serialize_cdr(msg, 'sensor_msgs/msg/JointState').tobytes()


@given(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1), st.text(max_size=10).filter(lambda s: '\0' not in s),
       names, floats, floats, floats)
def test_joint_states_of_rclpy_are_read_field_by_field(sec, nanosec, frame_id, name, position, velocity, effort):
    msg = JointState(name=name, position=position, velocity=velocity, effort=effort)
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame_id
    view = JointStateDecoder()(serialize_message(msg))
    assert (view.sec, view.nanosec, view.frame_id, view.name) == (sec, nanosec, frame_id, tuple(name))
    for got, sent in zip((view.position, view.velocity, view.effort), (position, velocity, effort)):
        assert got.tolist() == sent


def test_the_names_of_a_second_message_are_read_from_the_cache_only_when_their_bytes_are_the_same():
    decode = JointStateDecoder()
    first = decode(serialize_message(JointState(name=['j1', 'j2'], position=[1.0, 2.0])))
    renamed = decode(serialize_message(JointState(name=['j1', 'j3'], position=[3.0, 4.0])))
    again = decode(serialize_message(JointState(name=['j1', 'j2'], position=[5.0, 6.0])))
    assert (first.name, renamed.name, again.name) == (('j1', 'j2'), ('j1', 'j3'), ('j1', 'j2'))
    assert again.position.tolist() == [5.0, 6.0]


def test_a_new_frame_with_the_same_names_is_read_and_unread_arrays_come_empty():
    decode = JointStateDecoder(arrays=('position',))  # as rrl_node reads them
    encoders = [JointStateEncoder(['j1', 'j2'], frame, ('position', 'velocity')) for frame in ('base', 'tool0')]
    views = [decode(encoders[k](k, 0, [k, 1.0], [2.0, 3.0])) for k in (0, 1, 0)]
    assert [(v.frame_id, v.name, v.position.tolist()) for v in views] == [
        ('base', ('j1', 'j2'), [0.0, 1.0]), ('tool0', ('j1', 'j2'), [1.0, 1.0]), ('base', ('j1', 'j2'), [0.0, 1.0])]
    assert all(v.velocity.size == 0 and v.effort.size == 0 for v in views)


@pytest.mark.parametrize('filled', [('velocity',), ('position', 'velocity'), ('position', 'velocity', 'effort'), ()])
@pytest.mark.parametrize('joints', [['joint1', 'joint2', 'joint3', 'joint4'], ['a'], [f'panda_joint{i}' for i in range(1, 8)]])
def test_joint_states_written_are_the_bytes_of_rosbags_and_read_back_by_rclpy(filled, joints):
    encode = JointStateEncoder(joints, 'base_link', filled)
    values = {field: np.linspace(-1.5, 2.5, len(joints)) + k for k, field in enumerate(filled)}
    for sec, nanosec in [(1_700_000_000, 123_456_789), (0, 0)]:
        raw = encode(sec, nanosec, *values.values())
        arrays = [values.get(field, []) for field in ('position', 'velocity', 'effort')]
        assert raw == rosbags_joint_state(sec, nanosec, 'base_link', joints, *arrays)
        msg = deserialize_message(raw, JointState)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, list(msg.name)) == (
            sec, nanosec, 'base_link', joints)
        assert [list(msg.position), list(msg.velocity), list(msg.effort)] == [list(a) for a in arrays]


@given(floats)
def test_float64_multi_arrays_written_are_the_bytes_of_rosbags_and_read_back_by_rclpy(data):
    encode = Float64MultiArrayEncoder(len(data))
    encode([0.5] * len(data))  # the bytes of one call are not those of the next
    raw = encode(data)
    layout = T['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
    assert raw == STORE.serialize_cdr(T['std_msgs/msg/Float64MultiArray'](layout=layout, data=np.array(data, float)),
                                      'std_msgs/msg/Float64MultiArray').tobytes()
    assert list(deserialize_message(raw, Float64MultiArray).data) == data
    assert float64_multi_array_data(raw).tolist() == data


@given(floats, st.lists(st.tuples(st.text(max_size=6).filter(lambda s: '\0' not in s), st.integers(0, 2**32 - 1),
                                  st.integers(0, 2**32 - 1)), max_size=3), st.integers(0, 2**32 - 1))
def test_float64_multi_arrays_of_rclpy_are_read_whatever_their_layout(data, dims, data_offset):
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride) for label, size, stride in dims]
    msg.layout.data_offset = data_offset
    assert float64_multi_array_data(serialize_message(msg)).tolist() == data


def test_big_endian_bytes_take_rclpys_own_reader():
    little = bytearray(rosbags_joint_state(5, 6, 'base', ['j'], [1.5], [], []))
    big = STORE.serialize_cdr(STORE.deserialize_cdr(bytes(little), 'sensor_msgs/msg/JointState'),
                              'sensor_msgs/msg/JointState', little_endian=False).tobytes()
    assert big[:4] == b'\x00\x00\x00\x00'
    view = JointStateDecoder()(big)
    assert (view.sec, view.nanosec, view.name, view.position.tolist()) == (5, 6, ('j',), [1.5])
    command = STORE.serialize_cdr(T['std_msgs/msg/Float64MultiArray'](
        layout=T['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0), data=np.array([0.25, -1.0])),
        'std_msgs/msg/Float64MultiArray', little_endian=False).tobytes()
    assert float64_multi_array_data(command).tolist() == [0.25, -1.0]


def test_a_name_that_is_no_utf8_is_read_as_a_name_no_joint_has_not_an_error():
    raw = JointStateEncoder(['jx'], 'base', ('position',))(1, 2, [0.5])
    view = JointStateDecoder()(raw.replace(b'jx\x00', b'j\xff\x00'))
    assert view.name == ('j\ufffd',) and view.position.tolist() == [0.5]
