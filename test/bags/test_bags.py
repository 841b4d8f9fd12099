"""bag_record, bag_play, bag_info and krpm_ros.bag.reader: recorded bags read back by independent readers.

The load comes from test/load_publisher.py in its own process: 1 kHz
JointState (sensor-data QoS), 100 Hz Float64MultiArray and 10 Hz Status,
message i carrying i, under a namespace of these tests.  What bag_record (the
`mcap` library underneath) writes is read back with rosbags' AnyReader and
with mcap-ros2-support's decoder, which share no code with it.
"""

import json
import shutil
from contextlib import contextmanager
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ros_support import KILLABLE, NodeProcess, RosClient, executable, wait_for

from mcap.reader import make_reader  # noqa: E402 (ros_support sets the ROS environment first)
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from krpm_interfaces.msg import Status
from krpm_ros.bag.reader import Bag, BagError, read_bag, read_info
from krpm_ros.bag.types import make_typestore, message_definition
from krpm_ros.bag.writer import BagWriter

PREFIX = '/bag_test'
JS, CMD, STATUS = PREFIX + '/joint_states', PREFIX + '/velocity_controller/commands', PREFIX + '/rrl_node/status'
TOPICS = [JS, CMD, STATUS]
TYPES = {JS: 'sensor_msgs/msg/JointState', CMD: 'std_msgs/msg/Float64MultiArray', STATUS: 'krpm_interfaces/msg/Status'}
LOAD_PUBLISHER = Path(__file__).resolve().parents[1] / 'load_publisher.py'
SECONDS = 2.0


def publish_load(duration=SECONDS, **rates):
    """Start the load publisher (it waits for subscribers, then publishes for `duration` s)."""
    args = [sys.executable, str(LOAD_PUBLISHER), '--duration', str(duration), '--prefix', PREFIX]
    for name, rate in rates.items():
        args += [f'--{name.replace("_", "-")}', str(rate)]
    return subprocess.Popen(args, stdout=subprocess.PIPE, text=True)


def published_counts(publisher, timeout=60):
    output, _ = publisher.communicate(timeout=timeout)
    counts = json.loads(output.strip().splitlines()[-1])
    assert 'error' not in counts, counts
    return counts


def interrupt(node_process, sig=signal.SIGINT, timeout=20):
    """Send `sig` and wait for the exit code."""
    node_process.process.send_signal(sig)
    code = node_process.process.wait(timeout)
    node_process.log.close()
    return code


@contextmanager
def cleaned_up(*node_processes):
    """Whatever happens in the block, no process is left running after it."""
    try:
        yield
    finally:
        for node_process in node_processes:
            if node_process.process.poll() is None:
                node_process.stop()


def run_tool(name, *args, timeout=30):
    return subprocess.run([str(executable(name)), *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    """A bag recorded under load by bag_record (started before the publisher: its topics appear later)."""
    tmp = tmp_path_factory.mktemp('recorded')
    bag = tmp / 'load_bag'
    recorder = NodeProcess('bag_record', tmp, cli=['-o', bag, '--progress-interval', '1', *TOPICS])
    with cleaned_up(recorder):
        counts = published_counts(publish_load())
        time.sleep(0.5)  # the recorder takes what is still queued every 5 ms
        code = interrupt(recorder)
    assert code == 0, recorder.output()
    return {'bag': bag, 'published': counts, 'output': recorder.output(), 'tmp': tmp}


def messages_by_topic(path):
    by_topic = {t: [] for t in TOPICS}
    for topic, _, log_time, msg in read_bag(path):
        by_topic.setdefault(topic, []).append((log_time, msg))
    return by_topic


def test_no_message_lost(recorded):
    info = read_info(recorded['bag'])
    assert recorded['published'][JS] == SECONDS * 1000
    for topic in TOPICS:
        assert info.topics[topic].count == recorded['published'][topic], (topic, recorded['output'])
    assert 'recording ' + JS in recorded['output']  # found by the periodic graph scan
    for topic in TOPICS:  # ...and said when matched with the publisher, the line the demo waits for
        assert f'[bag_record] {topic}: 1 publisher(s) matched' in recorded['output'].splitlines()


def test_sigint_leaves_a_complete_bag(recorded):
    bag = recorded['bag']
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert metadata['version'] == 9 and metadata['storage_identifier'] == 'mcap'
    assert metadata['message_count'] == sum(recorded['published'].values())
    topics = {t['topic_metadata']['name']: t for t in metadata['topics_with_message_count']}
    assert {t: topics[t]['topic_metadata']['type'] for t in TOPICS} == TYPES
    # Recorded with the publishers' QoS: joint_states best effort (sensor data), the others reliable.
    assert topics[JS]['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert topics[CMD]['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert topics[STATUS]['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    mcap_file = bag / metadata['relative_file_paths'][0]
    with open(mcap_file, 'rb') as f:
        summary = make_reader(f).get_summary()  # the summary section and its indexes are there
    assert summary.statistics.message_count == metadata['message_count']
    assert summary.chunk_indexes
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    result = run_tool('bag_info', bag)
    assert result.returncode == 0, result.stderr
    assert 'Status:' in result.stdout and 'complete' in result.stdout
    assert f'Topic: {JS} | Type: sensor_msgs/msg/JointState | Count: {int(SECONDS * 1000)}' in result.stdout


def test_rosbags_reads_what_was_recorded(recorded):
    """Second reader: rosbags' AnyReader (its own mcap parser; types from the bag's schemas, hashes checked)."""
    with AnyReader([recorded['bag']]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES
        values = {t: [] for t in TOPICS}
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            values[connection.topic].append(msg)
    for topic in TOPICS:
        assert len(values[topic]) == recorded['published'][topic]
    assert [m.position[0] for m in values[JS]] == list(range(len(values[JS])))  # every one, in order
    assert list(values[JS][-1].name) == [f'joint{i}' for i in range(1, 8)]
    assert [m.data[0] for m in values[CMD]] == list(range(len(values[CMD])))
    status = values[STATUS][-1]
    assert (status.bad_messages, status.algorithm, status.mode) == (len(values[STATUS]) - 1, 'graded', 1)
    assert list(status.weights) == [1.0] * 7 and status.condition == 3.5


def test_mcap_ros2_decodes_the_schemas(recorded):
    """Third reader: mcap-ros2-support, as Foxglove-style tools decode: from the schema text in the mcap."""
    mcap_file = next(recorded['bag'].glob('*.mcap'))
    counts = {t: 0 for t in TOPICS}
    with open(mcap_file, 'rb') as f:
        for _, channel, message, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            if channel.topic == JS:
                assert msg.position[0] == counts[JS] and len(msg.name) == 7
            elif channel.topic == STATUS:
                assert msg.bad_messages == counts[STATUS] and msg.message == 'ok'
            counts[channel.topic] += 1
    assert counts == recorded['published']


def test_krpm_reader_gives_fields_and_times(recorded):
    by_topic = messages_by_topic(recorded['bag'])
    times = np.array([t for t, _ in by_topic[JS]]) * 1e-9
    assert [m.position[0] for _, m in by_topic[JS]] == list(range(len(by_topic[JS])))
    assert np.all(np.diff(times) >= 0)
    assert abs((times[-1] - times[0]) - (SECONDS - 0.001)) < 0.05  # log times are reception times: 1 kHz
    status = by_topic[STATUS][-1][1]
    assert status.joint_names[0] == 'joint1' and status.code == Status.OK


def test_refuses_to_overwrite(recorded, tmp_path):
    before = sorted(p.name for p in recorded['bag'].iterdir())
    result = run_tool('bag_record', '-a', '-o', recorded['bag'])
    assert result.returncode == 1 and '--overwrite' in result.stderr and 'Traceback' not in result.stderr
    assert sorted(p.name for p in recorded['bag'].iterdir()) == before
    other = tmp_path / 'not_a_bag'
    other.mkdir()
    (other / 'notes.txt').write_text('keep me')
    result = run_tool('bag_record', '-a', '--overwrite', '-o', other)
    assert result.returncode == 1 and 'does not look like a bag' in result.stderr
    assert (other / 'notes.txt').exists()


def test_sigkill_leaves_a_bag_readable_to_its_last_chunk(tmp_path):
    bag = tmp_path / 'killed'
    recorder = NodeProcess('bag_record', tmp_path, cli=['-o', bag, '--flush-interval', '0.2', JS], env=KILLABLE)
    with cleaned_up(recorder):
        publisher = publish_load(duration=3.0, command_rate=0, status_rate=0)
        mcap_file = bag / 'killed_0.mcap'
        wait_for(lambda: mcap_file.exists() and mcap_file.stat().st_size > 20_000, 30, 'no chunk flushed')
        time.sleep(0.3)
        assert interrupt(recorder, signal.SIGKILL) == -signal.SIGKILL
        published = published_counts(publisher)[JS]

    assert not (bag / 'metadata.yaml').exists()
    info = read_info(bag)
    assert info.truncated and any('without the mcap summary' in p for p in info.problems)
    positions = [msg.position[0] for _, _, _, msg in read_bag(bag)]
    assert 0 < len(positions) < published
    assert positions == list(range(len(positions)))  # everything up to the last flushed chunk, in order
    assert info.topics[JS].count == len(positions)
    result = run_tool('bag_info', bag)
    assert result.returncode == 2 and 'TRUNCATED' in result.stdout and 'Traceback' not in result.stderr


def test_cut_mcap_is_read_to_the_last_complete_chunk(recorded, tmp_path):
    whole = Bag(recorded['bag'])
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = whole.info.files[0].read_bytes()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 2])  # in the middle of a chunk, as a crash or a copy
    info = read_info(cut)
    assert info.truncated and 0 < info.message_count < whole.info.message_count
    assert any('in the middle of a record' in p for p in info.problems)
    positions = [m.position[0] for _, _, _, m in read_bag(cut, topics=[JS])]
    assert positions == list(range(info.topics[JS].count))


def test_damaged_and_foreign_files_give_a_clear_error(recorded, tmp_path):
    garbage = tmp_path / 'garbage.mcap'
    garbage.write_bytes(b'this is no mcap file\n' * 100)
    empty = tmp_path / 'empty'
    empty.mkdir()
    for path, says in [(garbage, 'is not an mcap file'), (tmp_path / 'missing', 'no such file'),
                       (empty, 'is not a bag')]:
        result = run_tool('bag_info', path)
        assert result.returncode == 1 and says in result.stderr, result.stderr
        assert 'Traceback' not in result.stderr and len(result.stderr.strip().splitlines()) == 1
        with pytest.raises(BagError, match=says):
            read_info(path)
    damaged = tmp_path / 'damaged'
    shutil.copytree(recorded['bag'], damaged)
    mcap_file = next(damaged.glob('*.mcap'))
    with open(mcap_file, 'rb') as f:
        chunk = make_reader(f).get_summary().chunk_indexes[0]
    data = bytearray(mcap_file.read_bytes())
    middle = chunk.chunk_start_offset + chunk.chunk_length // 2
    data[middle:middle + 64] = bytes(64)  # zeros in the middle of a chunk: it no longer decompresses
    mcap_file.write_bytes(bytes(data))
    # The index and the summary are intact: plain bag_info reads them and exits 0, as the README says; only
    # --verify reads the chunk
    assert run_tool('bag_info', damaged).returncode == 0
    result = run_tool('bag_info', '--verify', damaged)
    assert result.returncode == 2 and 'damaged' in result.stdout and 'Traceback' not in result.stderr
    with pytest.raises(BagError, match='damaged'):
        list(read_bag(damaged))


def test_play_keeps_timing_rate_topic_filter_and_clock(recorded):
    """bag_play at rate 2, two topics and /clock, recorded by bag_record (whose log times are reception times)."""
    tmp = recorded['tmp']
    replayed = tmp / 'replayed'
    recorder = NodeProcess('bag_record', tmp, cli=['-o', replayed, *TOPICS, '/clock'])
    player = NodeProcess('bag_play', tmp, cli=[recorded['bag'], '--rate', '2', '--topics', JS, STATUS,
                                               '--clock', '50', '--wait-for-subscribers', '1'])
    with cleaned_up(recorder, player):
        assert player.process.wait(30) == 0, player.output()
        time.sleep(0.5)
        assert interrupt(recorder) == 0, recorder.output()

    original = read_info(recorded['bag'])
    by_topic = messages_by_topic(replayed)
    assert not by_topic[CMD]  # filtered out
    assert [m.bad_messages for _, m in by_topic[STATUS]] == list(range(original.topics[STATUS].count))
    positions = [m.position[0] for _, m in by_topic[JS]]
    assert len(positions) >= 0.99 * original.topics[JS].count  # best effort: allow the odd lost sample
    assert positions == sorted(positions)
    times = np.array([t for t, _ in by_topic[JS]]) * 1e-9
    assert times[-1] - times[0] == pytest.approx(original.duration_ns / 1e9 / 2, rel=0.05)  # rate 2
    clock_wall = np.array([t for t, _ in by_topic['/clock']]) * 1e-9
    clock = np.array([m.clock.sec + m.clock.nanosec * 1e-9 for _, m in by_topic['/clock']])
    assert len(clock) >= 0.8 * 50 * (times[-1] - times[0]) and np.all(np.diff(clock) > 0)
    assert original.start_ns * 1e-9 - 0.05 <= clock[0] and clock[-1] <= original.end_ns * 1e-9 + 0.05
    assert (clock[-1] - clock[0]) / (clock_wall[-1] - clock_wall[0]) == pytest.approx(2.0, rel=0.05)


def test_play_start_offset_and_loop_until_sigint(recorded):
    client = RosClient('bag_play_loop_client')
    try:
        status = client.record(Status, STATUS)
        player = NodeProcess('bag_play', recorded['tmp'], cli=[
            recorded['bag'], '--topics', STATUS, '--start-offset', '1.0', '--rate', '4', '--loop',
            '--wait-for-subscribers', '1'])  # discovered before the first message, however loaded the machine
        with cleaned_up(player):
            wait_for(lambda: len(status.snapshot()) > 25, 20, 'bag_play did not loop')
            assert interrupt(player) == 0
    finally:
        client.close()
    values = [m.bad_messages for m in status.snapshot()]
    # Looped: the count starts over, each time 1 s into the 10 Hz topic.  The first pass starts there too (the
    # player waited for this client), not before; its first few may be lost, as the player's writer can match
    # this reader before this reader has matched the writer (volatile: nothing is sent again).
    restarts = [after for before, after in zip(values, values[1:]) if after < before]
    assert 9 <= values[0] and restarts and all(9 <= value <= 11 for value in restarts), values


def test_service_types_and_status_decode_from_installed_definitions(tmp_path):
    """krpm_interfaces Status and MoveTo request/response/event: definitions from the .msg/.srv files."""
    from ament_index_python.packages import get_package_share_directory
    share = Path(get_package_share_directory('krpm_interfaces'))
    store = make_typestore(extra_types=['krpm_interfaces/msg/Status', 'krpm_interfaces/srv/MoveTo_Event'])
    hashes = {h['type_name']: h['hash_string'] for f in ('msg/Status.json', 'srv/MoveTo.json')
              for h in json.loads((share / f).read_text())['type_hashes']}
    for name in ('krpm_interfaces/msg/Status', 'krpm_interfaces/srv/MoveTo_Request',
                 'krpm_interfaces/srv/MoveTo_Response'):
        assert store.hash_rihs01(name) == hashes[name], name  # the same type as rosidl generated
    types = store.types
    request = types['krpm_interfaces/srv/MoveTo_Request'](
        target=types['geometry_msgs/msg/Pose'](types['geometry_msgs/msg/Point'](1.5, 0.0, -2.0),
                                               types['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0)),
        steps=80, algorithm='graded', abig=100.0, tolerance=0.1, execute=True, omit_trajectory=False,
        joint_names=[], joint_positions=np.zeros(0), task_axes='')
    info = types['service_msgs/msg/ServiceEventInfo'](
        event_type=1, stamp=types['builtin_interfaces/msg/Time'](3, 4), client_gid=np.zeros(16, np.uint8),
        sequence_number=7)
    event = types['krpm_interfaces/srv/MoveTo_Event'](info=info, request=[request], response=[])
    writer = BagWriter(tmp_path / 'srv')
    channel = writer.add_topic('/rrl_node/move_to/_service_event', 'krpm_interfaces/srv/MoveTo_Event',
                               message_definition('krpm_interfaces/srv/MoveTo_Event'))
    writer.write(channel, 1_000, bytes(store.serialize_cdr(event, 'krpm_interfaces/srv/MoveTo_Event')))
    writer.close()
    [(topic, msgtype, _, msg)] = list(read_bag(tmp_path / 'srv'))
    assert msgtype == 'krpm_interfaces/srv/MoveTo_Event' and msg.info.sequence_number == 7
    assert (msg.request[0].steps, msg.request[0].algorithm, msg.request[0].target.position.z) == (80, 'graded', -2.0)
    assert len(msg.response) == 0


def test_ros2idl_schemas_are_understood():
    """rosbag2 stores a type with no .msg file as ros2idl: IDL sections (with #include lines) per type."""
    from ament_index_python.packages import get_package_share_directory
    sections = []
    for name in ('builtin_interfaces/msg/Time', 'std_msgs/msg/Header', 'krpm_interfaces/msg/Status'):
        package, _, _ = name.split('/')
        idl = (Path(get_package_share_directory(package)) / name.split('/', 1)[1]).with_suffix('.idl').read_text()
        sections.append(f'{"=" * 80}\nIDL: {name}\n{idl}')
    store = make_typestore({'krpm_interfaces/msg/Status': ('ros2idl', '\n'.join(sections))})
    assert store.hash_rihs01('krpm_interfaces/msg/Status') == make_typestore(
        extra_types=['krpm_interfaces/msg/Status']).hash_rihs01('krpm_interfaces/msg/Status')


def test_a_type_nobody_defines_fails_alone(tmp_path):
    """A topic recorded without definition, of a type not installed: the other topics still decode."""
    store = make_typestore(extra_types=['std_msgs/msg/String'])
    writer = BagWriter(tmp_path / 'mixed')
    known = writer.add_topic('/known', 'std_msgs/msg/String', message_definition('std_msgs/msg/String'))
    unknown = writer.add_topic('/unknown', 'nobody_msgs/msg/Secret', '')
    data = bytes(store.serialize_cdr(store.types['std_msgs/msg/String']('hello'), 'std_msgs/msg/String'))
    writer.write(known, 1, data)
    writer.write(unknown, 2, data)
    writer.close()
    assert [m.data for _, _, _, m in read_bag(tmp_path / 'mixed', ['/known'])] == ['hello']
    with pytest.raises(BagError, match='nobody_msgs/msg/Secret'):
        list(read_bag(tmp_path / 'mixed', ['/unknown']))
