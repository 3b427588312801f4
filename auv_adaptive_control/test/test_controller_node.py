"""controller_node in-process over real publishers and subscriptions: inputs from
drivers of any reliability and durability, and the QoS of its endpoints as the ROS graph
shows them (lifecycle, outputs, parameters and inputs: the other test_controller_*
files)."""
import numpy as np
import pytest
from controller_harness import DT, LAG, WAIT_S, ControllerUnderTest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from auv_adaptive_control.laws.paper import PAPER_PARAM_NAMES
from auv_common.ros import topics
from auv_common.ros.messages import alpha_hat_names

pytestmark = pytest.mark.dds            # a node on its own context, in-process

DRIVERS = {
    'reliable': QoSProfile(depth=10),
    'best_effort': QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT),
    'transient_local': QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL),
}


@pytest.mark.parametrize('driver', DRIVERS)
def test_round_trip_whatever_qos_the_drivers_publishers_use(ros_context, driver):
    """odom + reference in, wrench and estimate out, whatever reliability and durability
    the driver's publishers use."""
    c = ControllerUnderTest(ros_context, driver_qos=DRIVERS[driver])
    try:
        c.set_clock(DT + LAG)
        c.reference(0, n=20)
        c.odom(DT)
        tau = c.wait_answer(DT)
        c.spin_until(lambda: c.estimates.messages, WAIT_S, 'the estimate')
        estimate = c.estimates.messages[0]
    finally:
        c.close()
    assert np.all(np.isfinite(tau)) and np.any(tau != 0.0), tau
    assert alpha_hat_names(estimate) == list(PAPER_PARAM_NAMES)


def endpoints(c, kind: str, topic: str) -> list:
    """The controller's publishers or subscriptions on ``topic`` as the graph shows
    them (waited for: the graph learns of endpoints by discovery)."""
    name = topics.resolve(topic, c.node.get_namespace())
    info = getattr(c.probe, f'get_{kind}_info_by_topic')

    def own() -> list:
        return [e for e in info(name) if e.node_name == c.node.get_name()]
    c.spin_until(own, WAIT_S, f'the controller\'s {kind} on {name} in the graph')
    return own()


def test_inputs_match_any_publisher_and_the_estop_has_two_subscriptions(ros_context):
    c = ControllerUnderTest(ros_context)
    try:
        inputs = [endpoints(c, 'subscriptions', t) for t in ('odom', 'reference')]
        c.spin_until(lambda: len(endpoints(c, 'subscriptions', 'estop')) == 2, WAIT_S,
                     'both e-stop subscriptions in the graph')
        estop = endpoints(c, 'subscriptions', 'estop')
        commands = endpoints(c, 'publishers', 'cmd_wrench')
    finally:
        c.close()
    for (sub,) in inputs:                   # best effort, volatile: any publisher matches
        assert sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert sub.qos_profile.durability == DurabilityPolicy.VOLATILE
    assert {(s.qos_profile.reliability, s.qos_profile.durability) for s in estop} == {
        (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
        (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)}
    (command,) = commands
    assert command.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert command.qos_profile.durability == DurabilityPolicy.VOLATILE
