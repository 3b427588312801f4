"""allocator_node in one process over DDS (the in-process test domain): a command in, setpoints,
normalised commands and the achievable wrench out; bad or stale input gives zero thrust."""
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from auv_adaptive_control.allocator_node import (
    ACHIEVABLE,
    NORMALIZED,
    SETPOINTS,
    AllocatorNode,
    wrench6_of,
)
from auv_common import testing
from auv_common.core.allocation import Allocator
from auv_common.core.thrusters import layout
from auv_common.core.timebase import ns_to_stamp
from auv_common.ros import qos, topics
from auv_common.ros.messages import alpha_hat_names

pytestmark = pytest.mark.dds

WAIT_S = 30.0          # generous: a loaded machine


@pytest.fixture
def loop():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=testing.in_process_domain())
    node = AllocatorNode(context=ctx, parameter_overrides=[
        Parameter('layout', value='vectored4'), Parameter('command_timeout', value=1.0)])
    peer = rclpy.create_node('peer', context=ctx)
    got = {SETPOINTS: [], NORMALIZED: [], ACHIEVABLE: []}
    for topic, kind in ((SETPOINTS, Float64MultiArray), (NORMALIZED, Float64MultiArray),
                        (ACHIEVABLE, WrenchStamped)):
        peer.create_subscription(kind, topic, got[topic].append, qos.COMMAND)
    pub = peer.create_publisher(WrenchStamped, topics.CMD_WRENCH, qos.COMMAND)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(peer)

    def spin_until(done):
        end = time.monotonic() + WAIT_S
        while not done() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        assert done(), {k: len(v) for k, v in got.items()}

    def send(force, torque=(0.0, 0.0, 0.0), frame='base_link_frd', age_s=0.0):
        msg = WrenchStamped()
        msg.header.frame_id = frame
        ns_to_stamp(node.get_clock().now().nanoseconds - int(age_s * 1e9), msg.header.stamp)
        (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) = force
        (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = torque
        count = len(got[ACHIEVABLE])
        pub.publish(msg)
        spin_until(lambda: min(len(v) for v in got.values()) > count)
        return got[SETPOINTS][-1], got[NORMALIZED][-1], got[ACHIEVABLE][-1]

    spin_until(lambda: pub.get_subscription_count() > 0
               and all(node.count_subscribers(t) > 0 for t in got))
    yield node, send, got, spin_until
    ex.shutdown()
    peer.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def test_command_gives_labelled_setpoints_and_the_achievable_wrench(loop):
    node, send, _, _ = loop
    expected = Allocator(layout('vectored4')).allocate([20.0, -5.0, 10.0, 0, 0, 2.0])
    setpoints, normalized, achievable = send((20.0, -5.0, 10.0), (0.0, 0.0, 2.0))
    assert alpha_hat_names(setpoints) == ['t1', 't2', 't3', 't4', 't5', 't6']
    np.testing.assert_allclose(setpoints.data, expected.forces, atol=1e-12)
    np.testing.assert_allclose(normalized.data, expected.normalized, atol=1e-12)
    assert max(abs(v) for v in normalized.data) <= 1.0
    got = wrench6_of(achievable)
    np.testing.assert_allclose(got[[0, 1, 2, 5]], [20.0, -5.0, 10.0, 2.0], atol=1e-9)
    # beyond the limits: scaled, direction kept, in the command's (FLU) frame
    _, normalized, achievable = send((0.0, 0.0, -1000.0), frame='base_link')
    assert achievable.header.frame_id == 'base_link'
    assert wrench6_of(achievable)[2] == pytest.approx(2 * 51.5)     # FLU -z is FRD +z
    assert max(abs(v) for v in normalized.data) == pytest.approx(1.0)


@pytest.mark.parametrize('kwargs,what', [
    (dict(force=(float('nan'), 0.0, 0.0)), 'absurd'),
    (dict(force=(2e5, 0.0, 0.0)), 'absurd'),
    (dict(force=(10.0, 0.0, 0.0), frame=''), 'absurd'),
    (dict(force=(10.0, 0.0, 0.0), age_s=5.0), 'stale'),
])
def test_bad_or_stale_command_gives_zero_thrust(loop, kwargs, what):
    node, send, _, _ = loop
    assert any(send((30.0, 0.0, 0.0))[0].data)
    setpoints, normalized, achievable = send(**kwargs)
    assert not any(setpoints.data) and not any(normalized.data)
    assert not any(wrench6_of(achievable)) and node.rejected[what] == 1


def test_silence_gives_zero_thrust(loop):
    node, send, got, spin_until = loop
    assert any(send((30.0, 0.0, 0.0))[0].data)
    count = len(got[SETPOINTS])
    # command_timeout is 1 s: the 10 Hz check then sends zero thrust
    spin_until(lambda: len(got[SETPOINTS]) > count and not any(got[SETPOINTS][-1].data))
