"""README, Bags: `bag_record ... # or -a`: every topic of the graph, without naming them; hidden ones (a name
part starting with _, such as the ~/move_to/_service_event topics) only when named or with
--include-hidden-topics, as `ros2 bag record` does."""

import threading

import pytest

from test_bags import JS, PREFIX, TOPICS, interrupt, publish_load, published_counts
from ros_support import NodeProcess, RosClient, wait_for

from rclpy.duration import Duration  # noqa: E402 (ros_support sets the environment)
from std_msgs.msg import String

from krpm_ros.bag.reader import read_info

HIDDEN = PREFIX + '/rrl_node/move_to/_service_event_stand_in'


@pytest.fixture
def hidden_topic():
    """A hidden topic with messages on it all along (this process publishes it every 20 ms)."""
    client = RosClient('krpm_hidden_publisher')
    publisher = client.node.create_publisher(String, HIDDEN, 10)
    closing = threading.Event()

    def publish():
        while not closing.wait(0.02):
            publisher.publish(String(data='hidden'))
    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    yield publisher
    closing.set()
    thread.join(2.0)
    client.close()


@pytest.mark.parametrize('hidden_too', [False, True])
def test_record_all_takes_every_topic_and_hidden_ones_only_when_asked(hidden_topic, tmp_path, hidden_too):
    bag = tmp_path / 'all'
    cli = ['-a', '-o', bag] + (['--include-hidden-topics'] if hidden_too else [])
    recorder = NodeProcess('bag_record', tmp_path, cli=cli)
    try:
        counts = published_counts(publish_load())  # it waits until -a has subscribed to its three topics
        if hidden_too:  # -a takes topics as discovery brings them: the hidden one may come after the three
            wait_for(lambda: hidden_topic.get_subscription_count() > 0, 20, '-a did not subscribe to the hidden topic')
            hidden_topic.publish(String(data='hidden'))
            assert hidden_topic.wait_for_all_acked(Duration(seconds=10)), 'the recorder did not take a hidden message'
        assert interrupt(recorder) == 0, recorder.output()
    finally:
        recorder.stop()
    info = read_info(bag)
    for topic in TOPICS:
        assert info.topics[topic].count == counts[topic], (topic, recorder.output())
    assert counts[JS] > 1000
    assert (HIDDEN in info.topics) == hidden_too, sorted(info.topics)
