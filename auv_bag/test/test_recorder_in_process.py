"""recorder_node in-process, through its parameter services and the ROS graph: a
start-only parameter refused at run time with the reason, and the loop topics
subscribed with the reliability ``loop_reliability`` asks for (the recorder as a
process: test_recorder_node.py)."""
from pathlib import Path

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy

from auv_bag.recorder_node import RecorderNode
from auv_common.ros import topics
from auv_common.testing import WAIT_S, NodeUnderTest

pytestmark = pytest.mark.dds        # an rclpy context


@pytest.fixture
def recorder(ros_context, tmp_path: Path):
    made = []

    def make(**parameters) -> NodeUnderTest:
        node = RecorderNode(context=ros_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in {'bag_dir': str(tmp_path / 'bag'),
                                               **parameters}.items()])
        made.append(NodeUnderTest(node, ros_context))
        return made[-1]
    yield make
    for r in made:
        r.node.close()
        r.close()


def test_bag_dir_is_refused_at_run_time(recorder, tmp_path: Path):
    r = recorder()
    result = r.set_parameters(bag_dir='')
    assert not result.successful and 'read-only' in result.reason, result.reason
    assert r.get_parameters('bag_dir') == {'bag_dir': str(tmp_path / 'bag')}


def test_loop_topics_are_subscribed_with_loop_reliability(recorder):
    r = recorder(loop_reliability='best_effort')
    names = [topics.resolve(t, r.node.get_namespace()) for t in topics.TYPES]

    def subscriptions() -> list:
        return [e for name in names for e in r.probe.get_subscriptions_info_by_topic(name)
                if e.node_name == 'recorder']
    r.spin_until(lambda: len(subscriptions()) == len(names), WAIT_S,
                 'the recorder\'s subscriptions in the graph')
    assert {e.qos_profile.reliability for e in subscriptions()} == \
        {ReliabilityPolicy.BEST_EFFORT}
