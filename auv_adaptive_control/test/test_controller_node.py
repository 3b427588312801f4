"""controller_node in-process: lifecycle, e-stop, watchdog, faults, run-time parameters,
diagnostics and outputs (its inputs: test_controller_inputs.py)."""
import math

import numpy as np
import pytest
import rclpy
from capture_publisher import capture_controller_outputs
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from auv_adaptive_control.controller_node import ControllerNode
from auv_adaptive_control.laws.paper import PAPER_PARAM_NAMES
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.ros import qos
from auv_common.ros.messages import (
    alpha_hat_names,
    fill_odometry,
    reference_message,
    wrench_vector,
)

# every test runs the node in-process on its own rclpy context
pytestmark = pytest.mark.dds

DT = 10_000_000


def samples(n, psi=math.pi / 3):
    return [ReferenceSample(np.array([0.1 * i, 10.0, 10.0, psi]), np.array([0.1, 0, 0, 0]),
                            np.zeros(4)) for i in range(n)]


def odom(t_ns, eta=(0.0, 9.0, 9.0, 1.0), nu=(0.0, 0.0, 0.0, 0.0)):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = frames.WORLD_FRAME, frames.BODY_FRAME
    return fill_odometry(msg, t_ns, np.array(eta, float), np.array(nu, float))


# the command rule is tested with the paper's law as printed and its (unreached) limits,
# so that the numbers can be compared with the bare law; the defaults: test_supervisor_node
PAPER = [Parameter('saturation_preset', value='paper'), Parameter('adaptation', value='none')]
# estop_listen 0: these tests feed the node at once (the listen window has its own test)
ACTIVE = [Parameter('use_sim_time', value=True), Parameter('autostart', value=True),
          Parameter('estop_listen', value=0.0)]


@pytest.fixture
def node(ros_context):
    n = ControllerNode(context=ros_context, parameter_overrides=ACTIVE + PAPER)
    capture_controller_outputs(n)
    yield n
    n.destroy_node()


def set_clock(node, t_ns):
    node.get_clock().set_ros_time_override(rclpy.time.Time(nanoseconds=t_ns))


@pytest.mark.parametrize('driver_qos', ['reliable', 'best_effort', 'transient_local'])
def test_round_trip_over_dds_in_process(ros_context, driver_qos):
    """Real publishers and subscriptions in one process: odom + reference in, wrench out,
    whatever reliability and durability the driver's publishers use."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('autostart', value=True), Parameter('estop_listen', value=0.0)])
    peer = Node('peer', context=ros_context, namespace='/')
    got = []
    peer.create_subscription(WrenchStamped, 'cmd_wrench', got.append, qos.COMMAND)
    est = []
    peer.create_subscription(Float64MultiArray, 'alpha_hat', est.append, qos.ESTIMATE)
    driver = QoSProfile(depth=10, reliability=(ReliabilityPolicy.BEST_EFFORT
                                               if driver_qos == 'best_effort'
                                               else ReliabilityPolicy.RELIABLE),
                        durability=(DurabilityPolicy.TRANSIENT_LOCAL
                                    if driver_qos == 'transient_local'
                                    else DurabilityPolicy.VOLATILE))
    odom_pub = peer.create_publisher(Odometry, 'odom', driver)
    ref_pub = peer.create_publisher(MultiDOFJointTrajectory, 'reference', driver)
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

        def answers():      # the command for the sample (the rest: the safe output, zero)
            return [g for g in got if wrench_vector(g)[0] == now + DT]
        for _ in range(200):
            if answers() and est:
                break
            ex.spin_once(timeout_sec=0.02)
        assert answers() and np.all(np.isfinite(wrench_vector(answers()[0])[1]))
        assert np.any(wrench_vector(answers()[0])[1] != 0.0)
        assert alpha_hat_names(est[0]) == list(PAPER_PARAM_NAMES)
    finally:
        ex.shutdown()
        ctrl.destroy_node()
        peer.destroy_node()


# --- safety (issue: ready for a real vehicle) -------------------------------------------


def test_inputs_match_any_publisher_and_the_estop_has_two_subscriptions(ros_context):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    n = ControllerNode(context=ros_context)
    try:
        for sub in (n._odom_sub, n._ref_sub):
            assert sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
            assert sub.qos_profile.durability == DurabilityPolicy.VOLATILE
        assert {(s.qos_profile.reliability, s.qos_profile.durability) for s in n._estop_subs} \
            == {(ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE),
                (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)}
        assert n._cmd_pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    finally:
        n.destroy_node()


