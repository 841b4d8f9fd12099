"""Write a rosbag2 bag (mcap storage) from serialized messages: metadata.yaml plus <bag>_0.mcap.

No rclpy here.  The layout is what `ros2 bag record -s mcap` writes, so
`ros2 bag info/play`, Foxglove and the `mcap` CLI read the result:
- the mcap has profile ros2, one schema per type (encoding ros2msg, the
  complete message definition) and one channel per topic (encoding cdr,
  metadata offered_qos_profiles and topic_type_hash), and on close a
  'rosbag2' metadata record with the serialized bag metadata;
- metadata.yaml is rosbag2's version 9 format (Jazzy and later), written on
  close (atomically, through a temporary file).

Crash safety: messages go into mcap chunks; `flush()` finishes the chunk in
progress and hands it to the OS, so a process killed with SIGKILL leaves
every chunk flushed so far readable (krpm_ros.bag.reader reads such a bag and says
it is truncated).  The caller calls flush() periodically (bag_record: every
second); a chunk is also finished when it exceeds chunk_size.
"""

import os
from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.rosbag2.metadata import dump_qos_v9

METADATA_VERSION = 9  # rosbag2 metadata format of Jazzy and Kilted
COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, 'none': CompressionType.NONE}
DEFAULT_CHUNK_SIZE = 1024 * 1024


def dump_yaml(data):
    """YAML text in rosbag2's layout (block style, keys in the given order)."""
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


def qos_yaml(offered_qos):
    """offered_qos_profiles as rosbag2 stores it in mcap channel metadata: a YAML list (v9 names)."""
    return dump_yaml(dump_qos_v9(list(offered_qos))) if offered_qos else ''


@dataclass
class TopicRecord:
    """One recorded topic: what goes into metadata.yaml's topics_with_message_count."""

    name: str
    msgtype: str
    offered_qos: list = field(default_factory=list)  # rosbags.interfaces.Qos
    type_hash: str = ''
    serialization_format: str = 'cdr'
    count: int = 0


def bag_metadata(files, topics, start_ns, end_ns, ros_distro=''):
    """The rosbag2_bagfile_information mapping (metadata.yaml) of a single-file mcap bag.

    files: [(file name, message count)]; topics: TopicRecord list; times in ns since the epoch.
    """
    count = sum(t.count for t in topics)
    start, duration = (start_ns, end_ns - start_ns) if count else (0, 0)
    return {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.msgtype,
                                'serialization_format': t.serialization_format,
                                'offered_qos_profiles': dump_qos_v9(list(t.offered_qos)),
                                'type_description_hash': t.type_hash},
             'message_count': t.count}
            for t in topics],
        'compression_format': '',   # chunk compression is inside the mcap, not rosbag2 file/message compression
        'compression_mode': '',
        'relative_file_paths': [name for name, _ in files],
        'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': n} for name, n in files],
        'custom_data': None,
        'ros_distro': ros_distro,
    }


def write_metadata_file(bag_dir, information):
    """Write <bag_dir>/metadata.yaml atomically (a reader never sees half a file)."""
    path = Path(bag_dir) / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    tmp.write_text(dump_yaml({'rosbag2_bagfile_information': information}))
    os.replace(tmp, path)


class BagWriter:
    """A new rosbag2 directory with one mcap file; add topics, write serialized messages, close.

    Not thread-safe: call it from one thread (bag_record calls it from its
    executor's single thread only).
    """

    def __init__(self, path, compression='zstd', chunk_size=DEFAULT_CHUNK_SIZE):
        """Create the bag directory `path` (it must not exist: FileExistsError)."""
        if compression not in COMPRESSION:
            raise ValueError(f'compression {compression!r}: use one of {", ".join(COMPRESSION)}')
        self.path = Path(path)
        self.path.mkdir(parents=True)  # FileExistsError when it exists: never write into another bag
        self.mcap_path = self.path / f'{self.path.name}_0.mcap'
        self._file = open(self.mcap_path, 'xb')
        self._mcap = McapWriter(self._file, chunk_size=chunk_size, compression=COMPRESSION[compression])
        self._mcap.start(profile='ros2', library=f'krpm_ros bag_record, mcap {version("mcap")}')
        self.topics = []   # TopicRecord per channel id - 1
        self._schemas = {}  # msgtype -> schema id
        self._counts = []   # per channel id - 1: kept apart from TopicRecord, for a cheap write()
        self.start_ns = None
        self.end_ns = None
        self.closed = False

    def add_topic(self, name, msgtype, definition, type_hash='', offered_qos=(), serialization_format='cdr'):
        """Register a topic; returns its channel id for write().

        definition: the complete ros2msg text of msgtype ('' if unknown: the
        messages are still recorded, but readers cannot decode them without
        the type installed).  offered_qos: rosbags Qos of its publishers.
        """
        if msgtype not in self._schemas:
            encoding = 'ros2msg' if definition else ''
            self._schemas[msgtype] = self._mcap.register_schema(msgtype, encoding, definition.encode())
        metadata = {'offered_qos_profiles': qos_yaml(offered_qos), 'topic_type_hash': type_hash}
        channel_id = self._mcap.register_channel(name, serialization_format, self._schemas[msgtype], metadata)
        self.topics.append(TopicRecord(name, msgtype, list(offered_qos), type_hash, serialization_format))
        self._counts.append(0)
        assert channel_id == len(self.topics), 'channel ids are 1, 2, ... in registration order'
        return channel_id

    def write(self, channel_id, log_time_ns, data, publish_time_ns=None):
        """Append one serialized message (bytes as received, CDR with its encapsulation header)."""
        self._mcap.add_message(channel_id, log_time_ns, data,
                               log_time_ns if publish_time_ns is None else publish_time_ns)
        self._counts[channel_id - 1] += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns

    def counts(self):
        """{topic: messages written so far}."""
        return {t.name: n for t, n in zip(self.topics, self._counts)}

    def bytes_written(self):
        """Size of the mcap file so far (what has been flushed)."""
        return self._file.tell()

    def flush(self):
        """Finish the chunk in progress and pass everything to the OS (survives a SIGKILL from here on)."""
        self._mcap.flush()

    def abandon(self):
        """Close the file as it is, unfinished (the disk is full: nothing more can be written).

        What reached the disk stays: readers take it to its last complete chunk.
        """
        if self.closed:
            return
        self.closed = True
        try:
            self._file.close()  # (it tries to write what is still buffered, and fails again)
        except OSError:
            pass

    def close(self):
        """Finish the mcap (summary, indexes, footer) and write metadata.yaml; returns the metadata mapping."""
        if self.closed:
            return None
        for topic, n in zip(self.topics, self._counts):
            topic.count = n
        information = bag_metadata([(self.mcap_path.name, sum(self._counts))], self.topics,
                                   self.start_ns or 0, self.end_ns or 0, os.environ.get('ROS_DISTRO', ''))
        # As rosbag2's mcap storage does: the bag metadata inside the mcap too.
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(information)})
        self._mcap.finish()
        self._file.close()
        self.closed = True
        write_metadata_file(self.path, information)
        return information
