"""controller_node in-process: the command rule, input checks, run-time parameters."""
import math

import numpy as np
import pytest
import rclpy
from capture_publisher import CapturePublisher
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from auv_adaptive_control import frames, qos
from auv_adaptive_control.controller_node import ControllerNode
from auv_adaptive_control.law import PAPER_PARAM_NAMES, AdaptiveController, PaperLawParams
from auv_adaptive_control.messages import (alpha_hat_names, fill_odometry, reference_message,
                                           reference_window, wrench_vector)
from auv_adaptive_control.reference import ReferenceSample

DT = 10_000_000


def samples(n, psi=math.pi / 3):
    return [ReferenceSample(np.array([0.1 * i, 10.0, 10.0, psi]), np.array([0.1, 0, 0, 0]),
                            np.zeros(4)) for i in range(n)]


def odom(t_ns, eta=(0.0, 9.0, 9.0, 1.0), nu=(0.0, 0.0, 0.0, 0.0)):
    return fill_odometry(Odometry(), t_ns, np.array(eta, float), np.array(nu, float))


@pytest.fixture
def node(ros_context):
    n = ControllerNode(context=ros_context,
                       parameter_overrides=[Parameter('use_sim_time', value=True)])
    n._cmd_pub, n._alpha_pub = CapturePublisher(), CapturePublisher()
    yield n
    n.destroy_node()


def set_clock(node, t_ns):
    node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))


def test_command_needs_a_covering_reference_and_matches_the_core(node):
    set_clock(node, 0)
    node._on_odom(odom(0))
    assert node._cmd_pub.messages == []                 # no reference yet: nothing
    node._on_reference(reference_message(0, DT, samples(10), frames.WORLD_FRAME))
    assert len(node._cmd_pub.messages) == 1             # the waiting sample is answered
    t_ns, tau_body = wrench_vector(node._cmd_pub.messages[0])
    assert t_ns == 0 and node._cmd_pub.messages[0].header.frame_id == frames.BODY_FRAME
    # the same numbers as the core, rotated into the body frame
    core = AdaptiveController(node.config.law)
    ref = reference_window(reference_message(0, DT, samples(10), 'odom_ned')).sample_at(0)
    eta, eta_dot = frames.state_from_odometry(*frames.odometry_fields(
        np.array([0.0, 9.0, 9.0, 1.0]), np.zeros(4)))
    out = core.update(0, eta, eta_dot, ref)
    np.testing.assert_array_equal(tau_body, frames.world_to_body(eta[3], out.tau))
    est = node._alpha_pub.messages[0]
    assert alpha_hat_names(est) == list(PAPER_PARAM_NAMES)
    np.testing.assert_array_equal(est.data, core.theta_hat)


def test_repeat_gets_the_same_command_and_old_stamps_are_dropped(node):
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(10), frames.WORLD_FRAME))
    node._on_odom(odom(DT))
    node._on_odom(odom(DT))                              # resent by a lockstep plant
    assert len(node._cmd_pub.messages) == 2
    assert node._cmd_pub.messages[0] == node._cmd_pub.messages[1]
    assert len(node._alpha_pub.messages) == 1            # the estimate moved once
    node._on_odom(odom(0))
    assert len(node._cmd_pub.messages) == 2 and node.rejected['odom_out_of_order'] == 1


def test_stale_odometry_and_stale_reference_give_no_command(node):
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(200), frames.WORLD_FRAME))
    set_clock(node, 1_000_000_000)                      # 1 s later, timeout 0.5 s
    node._on_odom(odom(DT))
    assert node._cmd_pub.messages == [] and node.rejected['odom_stale'] == 1
    node._on_odom(odom(990_000_000))                    # fresh odom, but reference is 1 s old
    assert node._cmd_pub.messages == []


@pytest.mark.parametrize('bad', [
    dict(eta=(float('nan'), 0, 0, 0)), dict(nu=(0, float('inf'), 0, 0)),
])
def test_non_finite_odometry_is_rejected(node, bad):
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(10), frames.WORLD_FRAME))
    node._on_odom(odom(0, **bad))
    assert node._cmd_pub.messages == [] and node.rejected['odom_nonfinite'] == 1


def test_non_finite_reference_is_rejected(node):
    set_clock(node, 0)
    bad = samples(10)
    bad[3] = ReferenceSample(np.array([np.nan, 0, 0, 0]), np.zeros(4), np.zeros(4))
    node._on_reference(reference_message(0, DT, bad, frames.WORLD_FRAME))
    node._on_odom(odom(0))
    assert node._cmd_pub.messages == [] and node.rejected['reference_invalid'] == 1


def test_bad_gain_at_run_time_is_refused_and_old_one_kept(node):
    old = node.config.law.k_d
    result = node.set_parameters([Parameter('k_d', value=[1.0, -2.0, 3.0, 4.0])])[0]
    assert not result.successful and 'k_d[1] must be > 0' in result.reason
    assert node.config.law.k_d == old
    result = node.set_parameters([Parameter('k_d', value=[1.0, 2.0, 3.0, 4.0])])[0]
    assert result.successful and node.config.law.k_d == (1.0, 2.0, 3.0, 4.0)
    assert node._ctrl._ctrl.params.k_d == (1.0, 2.0, 3.0, 4.0)


def test_invalid_start_parameter_refuses_to_start(ros_context):
    with pytest.raises(ValueError, match='gamma_preset must be one of'):
        ControllerNode(context=ros_context,
                       parameter_overrides=[Parameter('gamma_preset', value='fast')])


def test_round_trip_over_dds_in_process(ros_context):
    """Real publishers and subscriptions in one process: odom + reference in, wrench out."""
    ctrl = ControllerNode(context=ros_context)
    peer = Node('peer', context=ros_context, namespace='/')
    got = []
    peer.create_subscription(WrenchStamped, 'cmd_wrench', got.append, qos.COMMAND)
    est = []
    peer.create_subscription(Float64MultiArray, 'alpha_hat', est.append, qos.ESTIMATE)
    odom_pub = peer.create_publisher(Odometry, 'odom', qos.STATE)
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    ref_pub = peer.create_publisher(MultiDOFJointTrajectory, 'reference', qos.REFERENCE)
    ex = SingleThreadedExecutor(context=ros_context)
    ex.add_node(ctrl)
    ex.add_node(peer)
    try:
        for _ in range(100):
            if odom_pub.get_subscription_count() and ref_pub.get_subscription_count() \
                    and ctrl.count_subscribers('cmd_wrench'):
                break
            ex.spin_once(timeout_sec=0.05)
        now = ctrl.get_clock().now().nanoseconds
        ref_pub.publish(reference_message(now, DT, samples(20), frames.WORLD_FRAME))
        for _ in range(20):
            ex.spin_once(timeout_sec=0.02)
        odom_pub.publish(odom(now + DT))
        for _ in range(200):
            if got and est:
                break
            ex.spin_once(timeout_sec=0.02)
        assert got and wrench_vector(got[0])[0] == now + DT
        assert np.all(np.isfinite(wrench_vector(got[0])[1]))
        assert alpha_hat_names(est[0]) == list(PAPER_PARAM_NAMES)
    finally:
        ex.shutdown()
        ctrl.destroy_node()
        peer.destroy_node()
