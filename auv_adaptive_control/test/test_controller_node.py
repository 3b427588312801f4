"""controller_node in-process: the command rule, input checks, run-time parameters."""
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
from auv_adaptive_control.laws.base import AdaptiveController
from auv_adaptive_control.laws.paper import PAPER_PARAM_NAMES
from auv_common.core import frames
from auv_common.core.reference import ReferenceSample
from auv_common.ros import qos
from auv_common.ros.messages import (
    alpha_hat_names,
    fill_odometry,
    reference_message,
    reference_window,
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
    assert node._cmd_pub.messages == [] and node.rejected['odom_invalid'] == 1


def test_non_finite_reference_is_rejected(node):
    set_clock(node, 0)
    bad = samples(10)
    bad[3] = ReferenceSample(np.array([np.nan, 0, 0, 0]), np.zeros(4), np.zeros(4))
    node._on_reference(reference_message(0, DT, bad, frames.WORLD_FRAME))
    node._on_odom(odom(0))
    assert node._cmd_pub.messages == [] and node.rejected['reference_invalid'] == 1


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

def test_wrong_frame_and_bad_quaternion_and_jump_are_rejected(node):
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(50), frames.WORLD_FRAME))
    wrong = odom(0)
    wrong.header.frame_id = 'map_of_somewhere_else'
    node._on_odom(wrong)
    bad_q = odom(0)
    bad_q.pose.pose.orientation.w = 2.0
    node._on_odom(bad_q)
    zero_q = odom(0)
    zero_q.pose.pose.orientation.z = zero_q.pose.pose.orientation.w = 0.0
    node._on_odom(zero_q)
    assert node._cmd_pub.messages == []
    assert node.rejected['odom_frame'] == 1 and node.rejected['odom_invalid'] == 2
    node._on_odom(odom(0))
    node._on_odom(odom(DT, eta=(50.0, 9.0, 9.0, 1.0)))     # 50 m in 10 ms
    assert len(node._cmd_pub.messages) == 1 and node.rejected['odom_jump'] == 1


def test_enu_flu_odometry_gives_the_same_physical_command():
    """The same vehicle state in NED/FRD and in REP-103 ENU/FLU: the controller computes
    the same physical wrench, published in each vehicle's own body convention."""
    ctx_results = []
    for world, body in ((frames.WORLD_FRAME, frames.BODY_FRAME), ('odom', 'base_link')):
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=32)
        try:
            n = ControllerNode(context=ctx, parameter_overrides=ACTIVE + PAPER)
            capture_controller_outputs(n)
            set_clock(n, 0)
            n._on_reference(reference_message(0, DT, samples(10), frames.WORLD_FRAME))
            eta_ned, nu_frd = np.array([1.0, 9.0, 9.5, 0.7]), np.array([0.2, 0.1, -0.1, 0.05])
            msg = odom(0, eta_ned, nu_frd)
            if world == 'odom':      # express the same state in ENU / FLU
                p, q = frames.ned_to_enu_pose(
                    (msg.pose.pose.position.x, msg.pose.pose.position.y,
                     msg.pose.pose.position.z),
                    (msg.pose.pose.orientation.x, msg.pose.pose.orientation.y,
                     msg.pose.pose.orientation.z, msg.pose.pose.orientation.w))
                lin, ang = frames.flu_to_frd(tuple(nu_frd[:3]), (0.0, 0.0, nu_frd[3]))
                msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = p
                (msg.pose.pose.orientation.x, msg.pose.pose.orientation.y,
                 msg.pose.pose.orientation.z, msg.pose.pose.orientation.w) = q
                t = msg.twist.twist
                t.linear.x, t.linear.y, t.linear.z = lin
                t.angular.x, t.angular.y, t.angular.z = ang
            msg.header.frame_id, msg.child_frame_id = world, body
            n._on_odom(msg)
            out = n._cmd_pub.messages[0]
            assert out.header.frame_id == body
            ctx_results.append(wrench_vector(out)[1])    # read back as FRD
            n.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
    np.testing.assert_allclose(ctx_results[0], ctx_results[1], atol=1e-9)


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


def test_a_second_source_with_old_stamps_is_a_conflict_and_counted(node):
    set_clock(node, 10 * 10**9)
    node._on_reference(reference_message(10 * 10**9, DT, samples(100), frames.WORLD_FRAME))
    node._on_odom(odom(10 * 10**9))
    node._on_odom(odom(10 * 10**9 + DT))
    n = len(node._cmd_pub.messages)
    node._on_odom(odom(9 * 10**9 + 900_000_000))       # 110 ms back: another vehicle
    assert node.state == 'CONFLICT' and 'odometry stamps went back' in node.reason
    assert node.supervisor.source_conflicts == 1 and node.rejected['odom_out_of_order'] == 1
    node._on_odom(odom(10 * 10**9 + 2 * DT))            # the first source: not answered
    assert len(node._cmd_pub.messages) == n
    node._on_reference(reference_message(9 * 10**9, DT, samples(100), frames.WORLD_FRAME))
    assert node.rejected['reference_out_of_order'] == 1


def test_absurd_finite_odometry_and_reference_are_rejected_by_bounds(node):
    set_clock(node, 0)
    absurd = [ReferenceSample(np.array([0.0, 10.0, 10.0, 0.0]), np.array([1e4, 0, 0, 0]),
                              np.zeros(4))] * 10
    node._on_reference(reference_message(0, DT, absurd, frames.WORLD_FRAME))
    assert node.rejected['reference_bounds'] == 1
    node._on_reference(reference_message(0, DT, samples(50), 'map'))
    assert node.rejected['reference_frame'] == 1
    node._on_reference(reference_message(0, DT, samples(50), frames.WORLD_FRAME))
    for nu in ((1e3, 0, 0, 0), (0, 0, 0, 50.0)):        # first sample: speed, yaw rate
        node._on_odom(odom(0, nu=nu))
    node._on_odom(odom(0, eta=(1e6, 9.0, 9.0, 1.0)))
    assert node.rejected['odom_bounds'] == 3 and node._cmd_pub.messages == []
    node._on_odom(odom(0))
    node._on_odom(odom(DT, nu=(5.0, 0, 0, 0)))           # 5 m/s in 10 ms: 500 m/s^2
    assert node.rejected['odom_bounds'] == 4 and len(node._cmd_pub.messages) == 1
