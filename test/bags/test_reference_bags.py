"""The reference maneuvers in bags/ (recorded from the real nodes by scripts/record_reference_bags.sh),
replayed through the current code: a change of behaviour shows up here.

Tolerances: a replanned goal move matches the recorded plan to 1e-9 rad in every joint, with the same
status and NR iterations; an executed move ended with the hand within 1e-6 m / 1e-6 rad of the target
and the joints within 1e-4 rad of the plan's end.
"""

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import CONFIG
from krpm_ros.core.arm_file import load_arm
from krpm_ros.bag.reader import read_bag, read_info
from krpm_ros.nodes.conversions import pose_from_msg
from krpm_ros.core.goal_move import goal_move
from krpm_ros.demo.maneuvers import BY_NAME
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
