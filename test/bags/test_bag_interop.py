"""Bags of other recorders, the tools without ROS, exit codes a script can trust, a full disk.

The foreign bags are made by rosbag2_bags.py the way `ros2 bag record -s mcap`
writes them (metadata versions 4 to 9, two files, short type names, service
events with the .srv text as schema, a type not installed here, a topic whose
schema does not parse), and a sqlite3 bag by rosbags' writer.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ros_support import JointState, MoveTo, NodeProcess, RosClient, executable, wait_for

from rosbags.rosbag2 import StoragePlugin, Writer as RosbagsWriter

from conftest import CONFIG
from rosbag2_bags import BROKEN, EVENT, JOINT_STATE, TOPICS, write_rosbag2_bag
from test_architecture import HIDE_ROS
from test_bags import JS, cleaned_up, publish_load, published_counts
from krpm_ros.bag.reader import CDR_SLACK, Bag, BagError, read_info
from krpm_ros.bag.types import make_typestore, message_definition
from krpm_ros.bag.writer import BagWriter
from krpm_ros.core.arm_file import load_arm
from krpm_ros.core.kinematics import forward_kinematics
from krpm_ros.tools import bag_info, plot_bag

REPO = Path(__file__).resolve().parents[2]
COUNT = 40  # joint states per foreign bag


def run_tool(name, *args, timeout=60):
    return subprocess.run([str(executable(name)), *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def foreign(tmp_path_factory):
    """{version: bag directory} of bags as ros2 bag record writes them; version 5 with short type names."""
    tmp = tmp_path_factory.mktemp('foreign')
    return {v: (tmp / f'v{v}', write_rosbag2_bag(tmp / f'v{v}', v, short_names=v == 5, count=COUNT))
            for v in range(4, 10)}


@pytest.mark.parametrize('version', range(4, 10))
def test_ros2_bag_record_bags_are_read_topic_by_topic(foreign, version):
    path, written = foreign[version]
    bag = Bag(path)
    assert bag.info.complete and len(bag.info.files) == 2
    assert {t.name: t.count for t in bag.info.topics.values()} == written
    assert {t.name: t.msgtype for t in bag.info.topics.values()} == TOPICS  # short names as pkg/msg/Name
    assert set(bag.undecodable()) == {'/garbled'} and BROKEN in bag.undecodable()['/garbled']
    by_topic = {}
    for topic, msgtype, _, msg in bag.messages():
        by_topic.setdefault(topic, []).append(msg)
    assert bag.skipped.keys() == {'/garbled'} and '/garbled' not in by_topic
    assert [m.position[0] for m in by_topic['/joint_states']] == list(range(COUNT))  # across both files
    assert [m.value for m in by_topic['/reading']] == [0.0, 10.0, 20.0, 30.0]  # type only in the bag
    [event] = by_topic['/rrl_node/move_to/_service_event']  # schema: the .srv text
    assert (event.request[0].steps, event.request[0].algorithm, event.request[0].target.position.x) == (
        10, 'graded', 2.5)
    assert bag.info.topics['/joint_states'].offered_qos[0].reliability.name == 'RELIABLE'


def test_messages_as_rclpy_serializes_them_are_read_whatever_follows_their_cdr_data(foreign):
    """A bag written with rosbag2_py and rclpy's serialize_message holds its buffers whole: here a
    JointState's is 8 bytes longer than its CDR data (rosbags alone refuses it), which rclpy ignores."""
    from rclpy.serialization import serialize_message
    from rosbags.serde import SerdeError
    msg = JointState(name=['joint1', 'joint2'], position=[1.5, -0.5])
    msg.header.frame_id = 'base_link'
    data = serialize_message(msg)
    bag = Bag(foreign[9][0])
    with pytest.raises(SerdeError, match='size mismatch'):
        bag.typestore.deserialize_cdr(data, JOINT_STATE)
    read = bag.deserialize(data, JOINT_STATE)
    assert (read.header.frame_id, list(read.name), read.position.tolist()) == ('base_link', ['joint1', 'joint2'],
                                                                             [1.5, -0.5])
    with pytest.raises(BagError, match='size mismatch'):  # more than that is not a message of this type
        bag.deserialize(data + bytes(CDR_SLACK), JOINT_STATE)


def test_bag_info_names_what_it_cannot_decode_and_exits_0_for_a_complete_bag(foreign, capsys):
    assert bag_info.main([str(foreign[9][0])]) == 0
    out = capsys.readouterr().out
    assert 'Status:               readable, with problems' in out
    assert f'/garbled cannot be decoded: {BROKEN}' in out and f'Type: {EVENT}' in out


def test_metadata_less_bags_are_not_complete(foreign, tmp_path, capsys):
    """A complete indexed mcap without metadata.yaml: exit 2 and what is missing, not a guessed crash."""
    path = tmp_path / 'no_metadata'
    path.mkdir()
    for f in foreign[9][0].glob('*.mcap'):
        (path / f.name).write_bytes(f.read_bytes())
    assert bag_info.main([str(path)]) == 2  # the README's exit code for a bag without metadata.yaml
    out = capsys.readouterr().out
    assert 'INCOMPLETE: no metadata.yaml' in out and 'metadata.yaml is missing' in out
    assert 'did not finish' not in out and 'TRUNCATED' not in out
    assert bag_info.main([str(next(path.glob('*.mcap')))]) == 0  # a lone mcap file is whole by itself


def test_sqlite3_bags_are_read_through_rosbags(tmp_path, capsys):
    store = make_typestore(extra_types=[JOINT_STATE])
    t = store.types
    path = tmp_path / 'humble_db3'
    with RosbagsWriter(path, version=8, storage_plugin=StoragePlugin.SQLITE3) as writer:
        connection = writer.add_connection('/joint_states', JOINT_STATE, typestore=store)
        for i in range(5):
            msg = t[JOINT_STATE](t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](i, 0), ''), ['joint1'],
                                 np.array([float(i)]), np.zeros(0), np.zeros(0))
            writer.write(connection, 1_000 + i, store.serialize_cdr(msg, JOINT_STATE))
    assert next(path.glob('*.db3'))
    bag = Bag(path)
    assert (bag.info.storage_id, bag.info.message_count, bag.info.start_ns, bag.info.end_ns) == (
        'sqlite3', 5, 1_000, 1_004)
    assert [m.position[0] for _, _, _, m in bag.messages(['/joint_states'], start_ns=1_002)] == [2.0, 3.0, 4.0]
    assert bag_info.main([str(path)]) == 0
    assert 'Storage id:           sqlite3' in capsys.readouterr().out


def test_offline_tools_run_with_ros_hidden(foreign, tmp_path):
    """bag_info, plot_bag and the bag library in a Python where rclpy and the message packages cannot load."""
    path = foreign[9][0]
    code = HIDE_ROS + (
        'from krpm_ros.bag.reader import read_bag\n'
        'from krpm_ros.tools import bag_info, plot_bag\n'
        f'assert sum(1 for _ in read_bag({str(path)!r})) == {COUNT + 5}\n'
        f'assert bag_info.main([{str(path)!r}]) == 0\n'
        f'assert plot_bag.main([{str(REPO / "bags" / "figure5")!r}, "-o", {str(tmp_path / "plots")!r}]) == 0\n'
        f'assert plot_bag.main([{str(path)!r}, "-o", {str(tmp_path / "foreign")!r}]) == 0\n'
        'print("offline tools ran without ROS")\n')
    run = subprocess.run([sys.executable, '-c', code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and 'offline tools ran without ROS' in run.stdout, run.stderr
    assert (tmp_path / 'plots' / 'figure5.png').is_file() and (tmp_path / 'foreign' / 'hand_path.png').is_file()
    assert 'not plotted: /garbled skipped' in run.stderr  # said, with why


def test_plot_bag_says_why_it_plots_nothing(tmp_path, capsys):
    path = tmp_path / 'no_joints'
    writer = BagWriter(path)
    writer.add_topic('/chatter', 'std_msgs/msg/String', '')
    writer.close()
    assert plot_bag.main([str(path), '-o', str(tmp_path / 'out')]) == 1
    err = capsys.readouterr().err
    assert 'nothing plotted' in err and 'no sensor_msgs/msg/JointState' in err and 'Traceback' not in err
    assert not (tmp_path / 'out').exists()


def _panda_bag(path, rows, moves):
    """A bag of Panda joint_states (`rows`, rad) and answered move_to events (start row, target xyz) each."""
    arm = load_arm(CONFIG / 'panda.yaml')
    store = make_typestore(extra_types=[JOINT_STATE, EVENT])
    t = store.types
    header = t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](0, 0), 'base')
    writer = BagWriter(path)
    js = writer.add_topic('/joint_states', JOINT_STATE, message_definition(JOINT_STATE))
    events = writer.add_topic('/rrl_node/move_to/_service_event', EVENT, message_definition(EVENT))
    for i, q in enumerate(rows):
        msg = t[JOINT_STATE](header, list(arm.joint_names), np.asarray(q, float), np.zeros(0), np.zeros(0))
        writer.write(js, 1_000_000 * (i + 1), bytes(store.serialize_cdr(msg, JOINT_STATE)))
    for k, (start, target) in enumerate(moves):
        position = forward_kinematics(arm, rows[start]).position

        def pose(p):
            return t['geometry_msgs/msg/Pose'](t['geometry_msgs/msg/Point'](*map(float, p)),
                                               t['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0))
        request = t['krpm_interfaces/srv/MoveTo_Request'](pose(target), 10, 'graded', 0.0, 0.0, True, False, [],
                                                          np.zeros(0), '')
        response = t['krpm_interfaces/srv/MoveTo_Response'](
            True, 0, 'ok', t['trajectory_msgs/msg/JointTrajectory'](header, [], []), [pose(position)], 0.0, 0.0,
            0, 0.0, np.zeros(0))
        for kind, parts in ((1, ([request], [])), (2, ([], [response]))):
            info = t['service_msgs/msg/ServiceEventInfo'](kind, header.stamp, np.zeros(16, np.uint8), k)
            writer.write(events, 1_000_000 * (start + 1) + kind,
                         bytes(store.serialize_cdr(t[EVENT](info, *parts), EVENT)))
    writer.close()
    return arm


def test_plot_bag_finds_a_spatial_arm_by_its_joints_and_labels_its_views(tmp_path, monkeypatch, capsys):
    drawn = []
    from krpm_ros.demo import figures
    original = figures.hand_paths
    monkeypatch.setattr(figures, 'hand_paths', lambda path, paths, lines, title='', axes=('X', 'Z'): (
        drawn.append((Path(path).name, lines, title, axes)), original(path, paths, lines, title, axes)))
    rows = np.linspace(np.zeros(7), np.full(7, 0.3), 20)
    arm = _panda_bag(tmp_path / 'panda', rows, [(0, (0.5, 0.1, 0.4)), (10, (0.3, -0.2, 0.6))])
    assert plot_bag.main([str(tmp_path / 'panda'), '-o', str(tmp_path / 'out')]) == 0  # no --arm-file
    assert 'not plotted: no krpm_interfaces/msg/Status' in capsys.readouterr().err
    assert [(name, axes) for name, _, _, axes in drawn] == [('hand_path_xy.png', ('X', 'Y')),
                                                            ('hand_path_xz.png', ('X', 'Z'))]
    assert all(('X-Y' if axes == ('X', 'Y') else 'X-Z') in title for _, _, title, axes in drawn)
    start = forward_kinematics(arm, rows[10]).position
    _, lines, _, _ = drawn[1]
    assert len(lines) == 2  # one straight line per move_to, from where it started to its target
    np.testing.assert_allclose(lines[1][0], start[[0, 2]])
    np.testing.assert_allclose(lines[1][1], [0.3, 0.6])


def test_plot_bag_draws_each_arm_of_a_bag_that_drives_two(tmp_path, capsys):
    """The demo drives the paper's arm, then the Panda: each arm's joint_states get their own figures."""
    krpm4, panda = load_arm(CONFIG / 'krpm4.yaml'), load_arm(CONFIG / 'panda.yaml')
    store = make_typestore(extra_types=[JOINT_STATE])
    t = store.types
    header = t['std_msgs/msg/Header'](t['builtin_interfaces/msg/Time'](0, 0), 'base')
    writer = BagWriter(tmp_path / 'two')
    js = writer.add_topic('/joint_states', JOINT_STATE, message_definition(JOINT_STATE))
    for i, arm in enumerate([krpm4] * 10 + [panda] * 10):
        names = list(arm.joint_names)[::-1]  # in an order of their own: matched by name
        msg = t[JOINT_STATE](header, names, np.full(arm.n, 0.01 * i), np.zeros(0), np.zeros(0))
        writer.write(js, 1_000_000 * (i + 1), bytes(store.serialize_cdr(msg, JOINT_STATE)))
    writer.close()
    assert plot_bag.main([str(tmp_path / 'two'), '-o', str(tmp_path / 'out')]) == 0
    for name in ('joints.png', 'hand_path.png', 'panda_joints.png', 'panda_hand_path_xy.png'):
        assert (tmp_path / 'out' / name).is_file(), name
    err = capsys.readouterr().err
    assert 'for krpm4' in err and 'for panda' in err  # no ~/status for either: said for each


def test_plot_bag_says_which_arm_file_to_give(tmp_path, capsys):
    _panda_bag(tmp_path / 'panda', np.zeros((3, 7)), [])
    assert plot_bag.main([str(tmp_path / 'panda'), '--arm-file', 'krpm4.yaml', '-o', str(tmp_path / 'o')]) == 1
    err = capsys.readouterr().err
    assert 'give the right --arm-file' in err and 'panda_joint1' in err and 'Traceback' not in err


def test_bag_play_reads_foreign_bags_and_fails_when_nothing_plays(foreign, tmp_path):
    client = RosClient('bag_play_foreign_client')
    try:
        # Every message counted: a history of 10 loses some of the player's 100 Hz when this process stalls for
        # a tenth of a second (a loaded machine), which says nothing of the player
        heard = client.record(JointState, '/joint_states', qos=1000)
        events = client.record(MoveTo.Event, '/rrl_node/move_to/_service_event')  # every topic played is heard
        player = NodeProcess('bag_play', tmp_path, cli=[foreign[8][0], '--wait-for-subscribers', '1'])
        with cleaned_up(player):
            assert player.process.wait(30) == 0, player.output()
        output = player.output()
        assert 'not playing /garbled' in output and 'not playing /reading' in output  # types not installed
        wait_for(lambda: len(heard.snapshot()) == COUNT, 5, lambda: f'heard {len(heard.snapshot())}:\n{output}')
        wait_for(lambda: len(events.snapshot()) == 1, 5, lambda: f'heard {len(events.snapshot())} service events')
    finally:
        client.close()
    result = run_tool('bag_play', foreign[8][0], '--topics', '/garbled')
    assert result.returncode == 1 and 'nothing to play' in result.stderr
    result = run_tool('bag_play', foreign[8][0], '--start-offset', '5')
    assert result.returncode == 1 and 'nothing to play' in result.stderr


@pytest.fixture
def small_disk(tmp_path):
    """A 256 KiB tmpfs (skipped when this machine cannot mount one)."""
    mount = tmp_path / 'disk'
    mount.mkdir()
    made = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs', str(mount)], capture_output=True,
                          text=True)
    if made.returncode:
        pytest.skip(f'cannot mount a small tmpfs here: {made.stderr.strip()}')
    yield mount
    subprocess.run(['umount', str(mount)], check=True)


def test_a_full_disk_stops_bag_record_with_one_line_and_a_readable_bag(small_disk, tmp_path):
    bag = small_disk / 'full'
    recorder = NodeProcess('bag_record', tmp_path, cli=['-o', bag, '--compression', 'none', '--chunk-size',
                                                        '16384', '--flush-interval', '0.1', JS])
    with cleaned_up(recorder):
        publisher = publish_load(duration=4.0, command_rate=0, status_rate=0)
        code = recorder.process.wait(30)
        published_counts(publisher)
    errors = [line for line in recorder.output().splitlines() if line.startswith('bag_record:')]
    assert code == 1 and len(errors) == 1 and 'full disk' in errors[0], recorder.output()
    assert 'Traceback' not in recorder.output()
    info = read_info(bag)
    assert info.truncated and info.topics[JS].count > 0
    positions = [m.position[0] for _, _, _, m in Bag(bag).messages([JS])]
    assert positions == list(range(len(positions)))  # every message up to the last complete chunk
    result = run_tool('bag_info', bag)
    assert result.returncode == 2 and 'TRUNCATED' in result.stdout
