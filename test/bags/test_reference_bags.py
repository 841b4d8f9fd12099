"""The reference maneuvers in bags/ (recorded from the real nodes by scripts/record_reference_bags.sh),
replayed through the current code: a change of behaviour shows up here.

Independent of the replay: the maneuver judges of krpm_ros/demo/maneuvers.py (the paper's statements)
hold on the recorded data, and each topic's type hash in metadata.yaml is the one rosidl generated
(the installed package's share/<package>/<msg|srv>/<Type>.json, type_hashes).

Tolerances: a replanned goal move matches the recorded plan to 1e-9 rad in every joint, with the same
status and NR iterations; an executed move ended with the hand within 1e-6 m / 1e-6 rad of the target
and the joints within 1e-4 rad of the plan's end.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import CONFIG
from krpm_ros.core.arm_file import load_arm
from krpm_ros.bag.reader import read_bag, read_info
from krpm_ros.nodes.conversions import pose_from_msg
from krpm_ros.core.goal_move import goal_move
from krpm_ros.demo.maneuvers import BY_NAME
from krpm_ros.demo.report import load_run, trace_of
from krpm_ros.core.status import Code
from krpm_ros.core.weighting import make_weighting

BAGS = sorted(p.parent for p in (Path(__file__).resolve().parents[2] / 'bags').glob('*/metadata.yaml'))
REQUEST_RECEIVED, RESPONSE_SENT = 1, 2  # service_msgs/msg/ServiceEventInfo


def maneuvers(bag):
    """{name: (request, response, joint_states until the response)} of a bag of the demo."""
    found, name = {}, None
    for topic, msgtype, stamp, msg in read_bag(bag):
        if topic == '/krpm_demo/maneuver':
            name = msg.data
            found[name] = [None, None, []]
        elif name is None:
            continue
        elif msgtype == 'krpm_interfaces/srv/MoveTo_Event':
            if msg.info.event_type == REQUEST_RECEIVED:
                found[name][0] = msg.request[0]
            elif msg.info.event_type == RESPONSE_SENT:
                found[name][1] = msg.response[0]
        elif topic == '/joint_states' and found[name][1] is None:
            found[name][2].append(msg)
    return found


def test_every_figure_has_a_small_reference_bag():
    names = {b.name for b in BAGS}
    assert {'figure2', 'figure3', 'figure4', 'figure5', 'figure6', 'steps'} <= names
    for bag in BAGS:
        assert sum(f.stat().st_size for f in bag.iterdir()) < 3_000_000, bag
        assert not read_info(bag).truncated


@pytest.mark.parametrize('bag', BAGS, ids=lambda b: b.name)
def test_an_independent_reader_sees_the_same_bag(bag):
    counts = {}
    for path in bag.glob('*.mcap'):
        with open(path, 'rb') as f:
            for schema, channel, message, decoded in make_reader(f, decoder_factories=[DecoderFactory()]) \
                    .iter_decoded_messages(topics=['/joint_states', '/krpm_demo/maneuver']):
                counts[channel.topic] = counts.get(channel.topic, 0) + 1
                if channel.topic == '/joint_states':
                    assert schema.name == 'sensor_msgs/msg/JointState' and len(decoded.position) == 4
                    assert np.all(np.isfinite(decoded.position))
    info = {name: t.count for name, t in read_info(bag).topics.items()}
    assert counts == {t: info[t] for t in counts} and counts['/krpm_demo/maneuver'] >= 1


@pytest.mark.parametrize('bag', BAGS, ids=lambda b: b.name)
def test_replanning_the_recorded_requests_gives_the_recorded_plans(bag):
    recorded = maneuvers(bag)
    assert recorded
    for name, (request, response, joint_states) in recorded.items():
        m = BY_NAME[name]
        arm = load_arm(CONFIG / m.arm_file)
        start = np.array(response.trajectory.points[0].positions)
        weighting = make_weighting(request.algorithm, request.abig, request.tolerance, list(m.fixed_weights) or None)
        target, problem = pose_from_msg(request.target)
        assert problem is None
        plan = goal_move(arm, start, target, int(request.steps), weighting, hard_limits=True)
        planned = np.array([p.positions for p in response.trajectory.points])
        assert int(plan.code) == response.code or (response.code == Code.OK and plan.reached), name
        assert plan.nr_iterations == response.nr_iterations, name
        assert np.abs(plan.positions - planned).max() < 1e-9, name
        if m.execute:
            assert response.success and response.position_error < 1e-6 and response.orientation_error < 1e-6
            last = joint_states[-1]
            final = np.array(last.position)[[list(last.name).index(j) for j in arm.joint_names]]
            assert np.abs(final - planned[-1]).max() < 1e-4, name


@pytest.mark.parametrize('bag', BAGS, ids=lambda b: b.name)
def test_the_recorded_maneuvers_bear_out_the_papers_statements(bag):
    run = load_run(bag)
    assert run.segments
    traces = {name: trace_of(segment, load_arm(CONFIG / BY_NAME[name].arm_file))
              for name, segment in run.segments.items()}
    for name, trace in traces.items():
        m = BY_NAME[name]
        assert trace is not None, f'{name}: no move_to response recorded'
        assert m.holds(trace, traces), f'{name}: the paper says "{m.claim}"; the recording does not'


def rosidl_hash(msgtype):
    """The type hash rosidl generated for msgtype ('pkg/msg/Name', 'pkg/srv/Name_Event', ...)."""
    package, kind, name = msgtype.split('/')
    base = name.removesuffix('_Event').removesuffix('_Request').removesuffix('_Response')
    description = Path(get_package_share_directory(package)) / kind / f'{base}.json'
    return {h['type_name']: h['hash_string'] for h in json.loads(description.read_text())['type_hashes']}[msgtype]


@pytest.mark.parametrize('bag', BAGS, ids=lambda b: b.name)
def test_type_hashes_are_rosidls(bag):
    topics = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    checked = set()
    for entry in topics['topics_with_message_count']:
        topic = entry['topic_metadata']
        assert topic['type_description_hash'] == rosidl_hash(topic['type']), topic['name']
        checked.add(topic['type'])
    assert 'krpm_interfaces/srv/MoveTo_Event' in checked
