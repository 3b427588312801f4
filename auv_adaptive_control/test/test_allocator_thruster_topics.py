"""Each thruster's force on its own std_msgs/Float64 topic (thruster_topic_pattern): the
names a pattern gives, the patterns refused with the reason, and the node publishing the
allocated forces there, driven through its topics."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, Float64MultiArray

from auv_adaptive_control.allocator_config import ALLOCATOR_PARAMETERS, thruster_topics
from auv_adaptive_control.allocator_node import SETPOINTS, AllocatorNode
from auv_common.core.allocation import Allocator
from auv_common.core.thrusters import layout
from auv_common.core.timebase import ns_to_stamp
from auv_common.ros import qos, topics
from auv_common.testing import NodeUnderTest

GAZEBO = '/model/bluerov2_heavy/joint/thruster{number}_joint/cmd_thrust'


def test_a_pattern_names_one_topic_per_thruster() -> None:
    names = layout('bluerov2-heavy').names
    assert thruster_topics(GAZEBO, names)[:2] == (
        '/model/bluerov2_heavy/joint/thruster1_joint/cmd_thrust',
        '/model/bluerov2_heavy/joint/thruster2_joint/cmd_thrust')
    assert thruster_topics('thrusters/{name}/force', names)[7] == 'thrusters/t8/force'
    assert thruster_topics('thruster_{index}', names)[0] == 'thruster_0'
    assert thruster_topics('', names) == ()


@pytest.mark.parametrize('pattern,message', [
    ('thrusters/force', 'gives two thrusters the same topic'),
    ('thrusters/{id}', r'only \{name\}, \{index\} and \{number\} can be filled in'),
    ('thrusters/{', r'only \{name\}'),
    ('thrusters/{index}', "gives 'thrusters/0', not a ROS topic name"),
    ('thrusters {name}', 'not a ROS topic name'),
])
def test_a_pattern_that_cannot_name_the_thrusters_is_refused(pattern, message) -> None:
    with pytest.raises(ValueError, match=message):
        ALLOCATOR_PARAMETERS.build_from({'thruster_topic_pattern': pattern})


@pytest.mark.dds
def test_each_thruster_force_goes_out_on_its_topic(ros_context) -> None:
    node = AllocatorNode(context=ros_context, namespace='/auv', parameter_overrides=[
        Parameter('layout', value='bluerov2-heavy'),
        Parameter('thruster_topic_pattern', value=GAZEBO)])
    under = NodeUnderTest(node, ros_context)
    try:
        names = layout('bluerov2-heavy').names
        forces = [under.capture(Float64, t, 10) for t in thruster_topics(GAZEBO, names)]
        setpoints = under.capture(Float64MultiArray, SETPOINTS, qos.COMMAND)
        pub = under.probe.create_publisher(WrenchStamped, topics.CMD_WRENCH, 10)
        under.spin_until(lambda: pub.get_subscription_count() > 0
                         and all(c.get_publisher_count() for c in _subs(under)), 10,
                         'the allocator and the thruster topics matched')
        msg = WrenchStamped()
        msg.header.frame_id = 'base_link_frd'
        ns_to_stamp(node.get_clock().now().nanoseconds, msg.header.stamp)
        msg.wrench.force.x, msg.wrench.force.z, msg.wrench.torque.z = 40.0, -20.0, 3.0
        pub.publish(msg)
        under.spin_until(lambda: all(len(c) for c in forces) and len(setpoints), 10,
                         'a force on every thruster topic')
        expected = Allocator(layout('bluerov2-heavy')).allocate([40.0, 0, -20.0, 0, 0, 3.0])
        got = [c.messages[-1].data for c in forces]
        np.testing.assert_allclose(got, expected.forces, atol=1e-12)
        np.testing.assert_allclose(got, setpoints.messages[-1].data, atol=0)
        assert any(got)
    finally:
        under.close()


def _subs(under: NodeUnderTest):
    return [s for s in under.probe.subscriptions if s.msg_type is Float64]


@pytest.mark.dds
def test_a_thruster_topic_nobody_takes_gives_nothing_in_the_achievable_wrench(
        ros_context) -> None:
    """A driver listening on only some thruster topics: the achievable wrench is what
    those thrusters give, so the controller does not adapt on what never arrives."""
    node = AllocatorNode(context=ros_context, namespace='/auv', parameter_overrides=[
        Parameter('layout', value='bluerov2-heavy'),
        Parameter('thruster_topic_pattern', value=GAZEBO)])
    under = NodeUnderTest(node, ros_context)
    try:
        heavy = layout('bluerov2-heavy')
        listened = thruster_topics(GAZEBO, heavy.names)[:4]          # the horizontal four
        forces = [under.capture(Float64, t, 10) for t in listened]
        achievable = under.capture(WrenchStamped, topics.CMD_WRENCH_ACHIEVABLE, qos.COMMAND)
        pub = under.probe.create_publisher(WrenchStamped, topics.CMD_WRENCH, 10)
        under.spin_until(lambda: pub.get_subscription_count() > 0
                         and all(c.get_publisher_count() for c in _subs(under))
                         and achievable_matched(under), 10, 'the allocator matched')
        msg = WrenchStamped()
        msg.header.frame_id = 'base_link_frd'
        ns_to_stamp(node.get_clock().now().nanoseconds, msg.header.stamp)
        msg.wrench.force.x, msg.wrench.force.z, msg.wrench.torque.z = 40.0, -20.0, 3.0
        pub.publish(msg)
        under.spin_until(lambda: len(achievable) and all(len(c) for c in forces), 10,
                         'the achievable wrench')
        f = np.array(Allocator(heavy).allocate([40.0, 0, -20.0, 0, 0, 3.0]).forces)
        assert np.any(f[4:]), 'the command needs the vertical thrusters'
        f[4:] = 0.0
        heard = heavy.full_matrix @ f
        w = achievable.messages[-1].wrench
        got = [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
        np.testing.assert_allclose(got, heard, atol=1e-9)
        assert abs(got[2]) < 1e-9 and got[0] == pytest.approx(40.0)    # no heave arrives
    finally:
        under.close()


def achievable_matched(under: NodeUnderTest) -> bool:
    return all(s.get_publisher_count() for s in under.probe.subscriptions
               if s.msg_type is WrenchStamped)
