"""controller_node in-process: lifecycle, e-stop, watchdog, faults, run-time parameters,
diagnostics and outputs (its inputs: test_controller_inputs.py)."""
import math

import numpy as np
import pytest
import rclpy
from capture_publisher import capture_controller_outputs
from diagnostic_msgs.msg import DiagnosticStatus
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

def test_estop_latches_zeroes_and_freezes_until_released_by_the_service(node):
    from std_msgs.msg import Bool
    from std_srvs.srv import Trigger
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(500), frames.WORLD_FRAME))
    node._on_odom(odom(0))
    node._on_odom(odom(DT))
    theta = node.theta_hat.copy()
    node._on_estop(Bool(data=True), 'estop (best effort)', False)
    assert node.state == 'ESTOP'
    zero = node._cmd_pub.messages[-1]
    assert wrench_vector(zero)[1].tolist() == [0.0, 0.0, 0.0, 0.0]
    n = len(node._cmd_pub.messages)
    node._on_odom(odom(2 * DT))
    node._on_odom(odom(3 * DT))
    assert len(node._cmd_pub.messages) == n                 # nothing computed while stopped
    np.testing.assert_array_equal(node.theta_hat, theta)
    node._on_estop(Bool(data=False), 'estop (transient local)', True)
    assert node.state == 'ESTOP'                            # a false never releases
    # the best-effort source said true less than 2 s ago: refused, with the reason
    res = node._on_release_estop(Trigger.Request(), Trigger.Response())
    assert not res.success and 'ago' in res.message and node.state == 'ESTOP'
    node._on_estop(Bool(data=False), 'estop (best effort)', False)
    res = node._on_release_estop(Trigger.Request(), Trigger.Response())
    assert res.success and node.state != 'ESTOP'
    set_clock(node, 4 * DT)
    node._on_odom(odom(4 * DT))
    assert len(node._cmd_pub.messages) == n + 1 and node.state == 'ACTIVE'


def test_no_command_while_listening_for_a_latched_estop_after_the_start(ros_context):
    """A restarted controller with autostart hears a latched e-stop before it drives: in
    its first estop_listen seconds it computes nothing and says why (WAITING)."""
    from std_msgs.msg import Bool
    ctrl = ControllerNode(context=ros_context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('autostart', value=True),
        Parameter('estop_listen', value=10.0)] + PAPER)
    capture_controller_outputs(ctrl)
    try:
        set_clock(ctrl, 0)
        ctrl._on_reference(reference_message(0, DT, samples(500), frames.WORLD_FRAME))
        ctrl._on_odom(odom(0))
        ctrl._on_odom(odom(DT))
        assert all(not np.any(wrench_vector(m)[1]) for m in ctrl._cmd_pub.messages)
        assert ctrl.state == 'WAITING' and 'e-stop' in ctrl.reason
        ctrl._on_estop(Bool(data=True), 'estop (transient local)', True)   # delivered late
        assert ctrl.state == 'ESTOP'
        ctrl._listen_until = 0.0                 # the window is over: still stopped
        ctrl._on_odom(odom(2 * DT))
        assert all(not np.any(wrench_vector(m)[1]) for m in ctrl._cmd_pub.messages)
    finally:
        ctrl.destroy_node()


def test_estop_from_a_transient_local_source_refuses_release_while_it_says_true(node):
    from std_msgs.msg import Bool
    from std_srvs.srv import Trigger
    node._on_estop(Bool(data=True), 'estop (transient local)', True)
    set_clock(node, 10 * 10**9)                             # long ago: still its state
    res = node._on_release_estop(Trigger.Request(), Trigger.Response())
    assert not res.success and 'transient local' in res.message


def test_output_watchdog_goes_stale_with_the_reason_and_recovers_on_restart(node):
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(50), frames.WORLD_FRAME))
    node._on_odom(odom(0))
    node._on_odom(odom(DT))
    assert node.state == 'ACTIVE'
    set_clock(node, DT + 400_000_000)                       # 0.4 s without a command
    n = len(node._cmd_pub.messages)
    node._on_safe_output_tick()
    assert node.state == 'STALE' and node.reason.startswith('no command for 0.41 s')
    assert node._ctrl.frozen
    assert wrench_vector(node._cmd_pub.messages[n])[1].tolist() == [0.0] * 4
    # odometry stamped too far ahead of the clock: rejected, and the reason says so
    node._on_odom(odom(DT + 2 * 10**9))
    set_clock(node, DT + 500_000_000)
    node._on_supervise_tick()
    assert node.state == 'STALE' and 'odom_future' in node.reason
    # the plant restarted at t = 0 (after an outage): a new time history, commands resume
    set_clock(node, 2 * 10**9)
    node._on_reference(reference_message(2 * 10**9, DT, samples(50), frames.WORLD_FRAME))
    n = len(node._cmd_pub.messages)
    node._on_odom(odom(2 * 10**9))
    assert node.state == 'ACTIVE' and not node._ctrl.frozen
    assert wrench_vector(node._cmd_pub.messages[n])[0] == 2 * 10**9


def test_reset_and_freeze_services(node):
    from std_srvs.srv import SetBool, Trigger
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(50), frames.WORLD_FRAME))
    for k in range(5):
        node._on_odom(odom(k * DT))
    theta0 = np.array(node.config.law.theta0)
    assert not np.array_equal(node.theta_hat, theta0)
    node._on_freeze(SetBool.Request(data=True), SetBool.Response())
    frozen = node.theta_hat.copy()
    node._on_odom(odom(5 * DT))
    node._on_odom(odom(6 * DT))
    np.testing.assert_array_equal(node.theta_hat, frozen)
    res = node._on_reset(Trigger.Request(), Trigger.Response())
    assert res.success
    np.testing.assert_array_equal(node.theta_hat, theta0)


def test_diagnostics_report_state_reason_and_every_key(node):
    got = []
    node._diag_pub = type('P', (), {'publish': lambda self, m: got.append(m)})()
    node._publish_diagnostics()
    status = got[0].status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert values['state'] == 'WAITING' and status.message.startswith('WAITING: ')
    assert status.level == status.ERROR and values['lifecycle'] == 'active'
    for key in ('reason', 'estop', 'output_age_s', 'saturated_axes', 'estimates_in_bounds',
                'adaptation_frozen', 'odom_publishers', 'reference_publishers',
                'source_conflicts', 'qos_incompatible', 'messages_lost',
                'rejected_odom_future', 'rejected_reference_bounds'):
        assert key in values, key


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


def test_a_fault_gives_zero_at_once_and_holds_until_reset(node):
    from std_srvs.srv import Trigger
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(100), frames.WORLD_FRAME))
    node._on_odom(odom(0))
    theta = node.theta_hat.copy()
    step = node._ctrl.step_values

    def overflowing(*args):             # what the core does on an overflowing update
        node._ctrl.fault = 'the estimate overflowed at t = 10000000 ns: update reverted'
        return None
    node._ctrl.step_values = overflowing
    node._on_odom(odom(DT))
    assert node.state == 'FAULT' and 'overflowed' in node.reason and node._ctrl.frozen
    assert wrench_vector(node._cmd_pub.messages[-1])[1].tolist() == [0.0] * 4
    node._ctrl.step_values = step
    n = len(node._cmd_pub.messages)
    node._on_odom(odom(2 * DT))
    assert len(node._cmd_pub.messages) == n and node.state == 'FAULT'   # nothing computed
    np.testing.assert_array_equal(node.theta_hat, theta)
    assert node._on_reset(Trigger.Request(), Trigger.Response()).success
    node._on_odom(odom(3 * DT))
    assert node.state == 'ACTIVE' and len(node._cmd_pub.messages) == n + 1


def test_deactivate_sends_zero_at_once_and_activation_is_refused_while_estopped(node):
    from rclpy.lifecycle import TransitionCallbackReturn
    from std_msgs.msg import Bool
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(100), frames.WORLD_FRAME))
    node._on_odom(odom(0))
    assert np.any(wrench_vector(node._cmd_pub.messages[-1])[1])
    node.trigger_deactivate()
    assert node.state == 'INACTIVE' and node.reason == 'lifecycle inactive'
    assert wrench_vector(node._cmd_pub.messages[-1])[1].tolist() == [0.0] * 4
    n = len(node._cmd_pub.messages)
    node._on_odom(odom(DT))
    assert len(node._cmd_pub.messages) == n                            # nothing computed
    node._on_estop(Bool(data=True))
    assert node.on_activate(None) == TransitionCallbackReturn.FAILURE
    assert node.supervisor.lifecycle == 'inactive'


def feed(node, period_ns, n, delay_ns=0):
    for k in range(n):
        set_clock(node, k * period_ns + delay_ns)
        node._on_reference(reference_message(k * period_ns, period_ns, samples(3),
                                             frames.WORLD_FRAME))
        node._on_odom(odom(k * period_ns, eta=(0.001 * k, 9.0, 9.0, 1.0), nu=(0.1, 0, 0, 0)))


class _Sink:
    def __init__(self):
        self.messages = []

    def publish(self, msg):
        self.messages.append(msg)


def diagnostics(node):
    node._diag_pub = _Sink()
    node._publish_diagnostics()
    status = node._diag_pub.messages[-1].status[0]
    return status, {kv.key: kv.value for kv in status.values}


@pytest.mark.parametrize('period_ns, delay_ns, warned', [(DT, 0, False),
                                                        (20 * DT, 10 * DT, True)])
def test_diagnostics_warn_when_the_odometry_is_too_slow_for_the_gains(node, period_ns,
                                                                      delay_ns, warned):
    status, values = diagnostics(node)
    assert values['odom_rate_hz'] == '' and values['rate_warning'] == ''    # not measured
    feed(node, period_ns, 12, delay_ns)
    assert len(node._cmd_pub.messages) == 12            # every sample answered
    status, values = diagnostics(node)
    assert float(values['odom_rate_hz']) == pytest.approx(1e9 / period_ns)
    assert float(values['odom_delay_s']) == pytest.approx(delay_ns / 1e9)
    assert (status.level == DiagnosticStatus.WARN) == warned, status.message
    assert bool(values['rate_warning']) == warned
    if warned:
        assert 'odometry at 5 Hz, 0.1 s late' in values['rate_warning']
        assert values['rate_warning'] in status.message


def achievable(t_ns, tau):
    msg = WrenchStamped()
    msg.header.frame_id = frames.BODY_FRAME
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = map(float, tau[:3])
    msg.wrench.torque.z = float(tau[3])
    return msg


def test_axes_the_thrusters_cannot_give_stop_adapting(node):
    """The allocator's achievable wrench short of the command in X: the X rows stop
    adapting from the next update, as if the law had saturated X itself; the other
    axes adapt as before; an achievable wrench equal to the command releases X."""
    from auv_adaptive_control.controller_core import ControllerCore
    free = ControllerCore(node.config)          # the same law, no actuator limit
    set_clock(node, 0)
    node._on_reference(reference_message(0, DT, samples(10), frames.WORLD_FRAME))
    node._on_odom(odom(0))
    tau0 = list(wrench_vector(node._cmd_pub.messages[-1])[1])
    node._on_achievable(achievable(DT, [0.5 * tau0[0], *tau0[1:]]))      # another stamp
    assert node._ctrl.actuator_limited == [False] * 4
    node._on_achievable(achievable(0, [0.5 * tau0[0], *tau0[1:]]))
    assert node._ctrl.actuator_limited == [True, False, False, False]
    ref = reference_window(reference_message(0, DT, samples(10), 'odom_ned'))
    eta, eta_dot = frames.state_values_from_odometry(
        *frames.odometry_fields(np.array([0.0, 9.0, 9.0, 1.0]), np.zeros(4)))
    free.step_values(0, eta, eta_dot, ref.values_at(0))
    # the estimate integrates the rate of the previous update: the limit shows one later
    for k in (1, 2):
        set_clock(node, k * DT)
        before, before_free = node.theta_hat.copy(), free.theta_hat.copy()
        node._on_odom(odom(k * DT))
        free.step_values(k * DT, eta, eta_dot, ref.values_at(k * DT))
    _, values = diagnostics(node)
    assert values['actuator_limited_axes'] == 'X' and 'X' in values['saturated_axes']
    moved, moved_free = node.theta_hat != before, free.theta_hat != before_free
    # the paper law's rows are world axes: body X limited stops x and y (m11..d22)
    assert moved_free[1] and not moved[:4].any()
    assert (moved[4:] == moved_free[4:]).all()
    node._on_achievable(achievable(2 * DT,
                                   list(wrench_vector(node._cmd_pub.messages[-1])[1])))
    assert node._ctrl.actuator_limited == [False] * 4


def test_diagnostics_warn_when_the_odometry_is_slower_than_the_supervisor_timeouts(ros_context):
    """Odometry every 0.6 s with output_timeout 1 s and watchdog_timeout 0.5 s: the
    watchdog trips between samples, and the warning says to raise it."""
    n = ControllerNode(context=ros_context, parameter_overrides=ACTIVE + PAPER + [
        Parameter('output_timeout', value=1.0), Parameter('stale_timeout', value=2.0)])
    capture_controller_outputs(n)
    try:
        feed(n, 60 * DT, 8)
        status, values = diagnostics(n)
        assert status.level != DiagnosticStatus.OK
        assert 'not faster than watchdog_timeout 0.5 s' in values['rate_warning']
        assert 'output_timeout' not in values['rate_warning']
    finally:
        n.destroy_node()
