"""Bags as `ros2 bag record -s mcap` writes them (Humble to Kilted), made with the `mcap` writer directly.

Not our BagWriter: these follow rosbag2's own conventions, so the reader is
tested on what other recorders produce.
- metadata.yaml of version 4 to 9 with the keys rosbag2_storage's yaml.hpp
  reads and writes per version (offered_qos_profiles from 4, a YAML string
  until 8 and a list in 9; files from 5; custom_data from 6;
  type_description_hash from 7; ros_distro from 8);
- one mcap per split, each with its own schemas and channels;
- schemas as LocalMessageDefinitionSource writes them: the .msg file text,
  then each dependency after 80 '=' and `MSG: <type as the field spells it>`;
  a service event's schema is the .srv text (request `---` response);
- channel metadata offered_qos_profiles (YAML text) and, from Iron on,
  topic_type_hash.
"""

import re
from pathlib import Path

import numpy as np
import yaml
from mcap.writer import Writer
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v8, dump_qos_v9
from rosbags.typesys import get_types_from_msg

from krpm_ros.bag.types import interface_text, make_typestore

SEPARATOR = '=' * 80
JOINT_STATE = 'sensor_msgs/msg/JointState'
EVENT = 'krpm_interfaces/srv/MoveTo_Event'
# A type not installed here, defined only by its schema in the bag.
READING, READING_TEXT = 'other_msgs/msg/Reading', 'std_msgs/Header header\nfloat64 value\n'
BROKEN = 'broken_msgs/msg/Garbled'  # its schema text does not parse: the topic cannot be decoded
TOPICS = {'/joint_states': JOINT_STATE, '/rrl_node/move_to/_service_event': EVENT, '/reading': READING,
          '/garbled': BROKEN}
DISTROS = {4: 'foxy', 5: 'humble', 6: 'humble', 7: 'iron', 8: 'iron', 9: 'jazzy'}
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32',
              'int64', 'uint64', 'string'}
RELIABLE = Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, QosDurability.VOLATILE, QosTime(0, 0),
               QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)
START_NS = 1_700_000_000_000_000_000
SRV_FILE = Path(__file__).resolve().parents[2] / 'krpm_interfaces' / 'srv' / 'MoveTo.srv'


def _text(msgtype):
    return READING_TEXT if msgtype == READING else interface_text(msgtype)


def rosbag2_definition(msgtype, text=None):
    """The ros2msg schema text rosbag2 writes: the file's text, then each dependency once, named as spelled."""
    package = msgtype.split('/')[0]
    seen = set()

    def append(text, package):
        result = text
        deps = set()
        for spelled in re.findall(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', text):
            if spelled not in PRIMITIVES:
                deps.add(spelled if '/' in spelled else f'{package}/{spelled}')
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                dep_package, name = dep.split('/')[0], dep.split('/')[-1]
                result += f'\n{SEPARATOR}\nMSG: {dep}\n' + append(_text(f'{dep_package}/msg/{name}'), dep_package)
        return result

    return append(text if text is not None else _text(msgtype), package)


def _schemas(short_names):
    schemas = {
        JOINT_STATE: rosbag2_definition(JOINT_STATE),
        EVENT: rosbag2_definition(EVENT, SRV_FILE.read_text()),
        READING: rosbag2_definition(READING),
        BROKEN: 'this is ] not a message definition [\n',
    }
    return {(t.replace('/msg/', '/') if short_names else t): text for t, text in schemas.items()}


def _serializer():
    store = make_typestore(extra_types=[JOINT_STATE, EVENT, 'std_msgs/msg/Header'])
    store.register(get_types_from_msg(READING_TEXT, READING))
    return store


def _messages(store, count):
    """(topic, log_time_ns, cdr bytes) of `count` joint states, one move_to request and response, readings."""
    t = store.types
    stamp = t['builtin_interfaces/msg/Time'](1, 2)
    header = t['std_msgs/msg/Header'](stamp, 'base_link')
    out = []
    for i in range(count):
        msg = t[JOINT_STATE](header, [f'joint{j}' for j in range(1, 5)], np.array([float(i), 0.1, -0.2, 0.3]),
                              np.zeros(0), np.zeros(0))
        out.append(('/joint_states', START_NS + i * 10_000_000, store.serialize_cdr(msg, JOINT_STATE)))
        if i % 10 == 0:
            msg = t[READING](header, float(i))
            out.append(('/reading', START_NS + i * 10_000_000 + 1, store.serialize_cdr(msg, READING)))
    pose = t['geometry_msgs/msg/Pose'](t['geometry_msgs/msg/Point'](2.5, 0.0, -1.0),
                                       t['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0))
    request = t['krpm_interfaces/srv/MoveTo_Request'](pose, 10, 'graded', 0.0, 0.0, False, False)
    info = t['service_msgs/msg/ServiceEventInfo'](1, stamp, np.zeros(16, np.uint8), 1)
    event = t[EVENT](info, [request], [])
    out.append(('/rrl_node/move_to/_service_event', START_NS + 5, store.serialize_cdr(event, EVENT)))
    out.append(('/garbled', START_NS + 6, b'\x00\x01\x00\x00garbage'))
    return sorted(out, key=lambda m: m[1])


def write_rosbag2_bag(path, version, files=2, short_names=False, count=40):
    """A bag directory as ros2 bag record -s mcap of `version` writes it; returns {topic: messages written}."""
    path.mkdir(parents=True)
    schemas = _schemas(short_names)
    types = {topic: (msgtype.replace('/msg/', '/') if short_names else msgtype) for topic, msgtype in TOPICS.items()}
    messages = [(topic, log_time, bytes(data)) for topic, log_time, data in _messages(_serializer(), count)]
    qos_text = (yaml.safe_dump(dump_qos_v9([RELIABLE]), sort_keys=False) if version >= 9
                else dump_qos_v8([RELIABLE]))
    per_file = -(-len(messages) // files)
    file_info, counts = [], {topic: 0 for topic in TOPICS}
    for index in range(files):
        name = f'{path.name}_{index}.mcap'
        part = messages[index * per_file:(index + 1) * per_file]
        with open(path / name, 'wb') as stream:
            writer = Writer(stream)
            writer.start(profile='ros2', library='rosbag2_storage_mcap')
            channels = {}
            for topic, msgtype in types.items():
                schema = writer.register_schema(msgtype, 'ros2msg', schemas[msgtype].encode())
                metadata = {'offered_qos_profiles': qos_text}
                if version >= 7:
                    metadata['topic_type_hash'] = ''
                channels[topic] = writer.register_channel(topic, 'cdr', schema, metadata)
            for topic, log_time, data in part:
                writer.add_message(channels[topic], log_time, data, log_time)
                counts[topic] += 1
            writer.finish()
        file_info.append({'path': name, 'starting_time': {'nanoseconds_since_epoch': part[0][1]},
                          'duration': {'nanoseconds': part[-1][1] - part[0][1]}, 'message_count': len(part)})
    (path / 'metadata.yaml').write_text(yaml.safe_dump(
        {'rosbag2_bagfile_information': _metadata(version, types, counts, file_info, qos_text, messages)},
        sort_keys=False))
    return counts


def _metadata(version, types, counts, file_info, qos_text, messages):
    topics = []
    for topic, msgtype in types.items():
        meta = {'name': topic, 'type': msgtype, 'serialization_format': 'cdr'}
        if version >= 4:
            meta['offered_qos_profiles'] = dump_qos_v9([RELIABLE]) if version >= 9 else qos_text
        if version >= 7:
            meta['type_description_hash'] = ''
        topics.append({'topic_metadata': meta, 'message_count': counts[topic]})
    data = {'version': version, 'storage_identifier': 'mcap',
            'duration': {'nanoseconds': messages[-1][1] - messages[0][1]},
            'starting_time': {'nanoseconds_since_epoch': messages[0][1]},
            'message_count': len(messages), 'topics_with_message_count': topics,
            'compression_format': '', 'compression_mode': '',
            'relative_file_paths': [f['path'] for f in file_info]}
    if version >= 5:
        data['files'] = file_info
    if version >= 6:
        data['custom_data'] = None
    if version >= 8:
        data['ros_distro'] = DISTROS[version]
    return data
