"""controller_node in-process, through its topics, services and parameters: the output
watchdog (STALE with the reason, hold bounded and never restamped), FAULT until reset,
freeze and reset of the estimate, the allocator's achievable wrench, and /diagnostics."""
import numpy as np
import pytest
from controller_harness import DT, PAPER, ControllerUnderTest, samples
from diagnostic_msgs.msg import DiagnosticStatus

from auv_adaptive_control.laws.paper import PAPER_PARAM_NAMES
from auv_common.ros.messages import alpha_hat_names

pytestmark = pytest.mark.dds

MS = 1_000_000


@pytest.fixture
def ctrl(ros_context):
    c = ControllerUnderTest(ros_context, PAPER)
    yield c
    c.close()


def test_the_output_watchdog_goes_stale_with_the_reason_and_recovers(ctrl):
    ctrl.set_clock(0)
    ctrl.reference(0, n=300)
    ctrl.odom(0)
    ctrl.wait_command(0)
    ctrl.set_clock(400 * MS)                             # 0.4 s without a command
    stale = ctrl.wait_state('STALE')
    assert stale.reason.startswith('no command for 0.4')
    assert stale.values['adaptation_frozen'] == 'true'
    ctrl.spin_until(lambda: ctrl.wrenches()[-1][0] >= 400 * MS, 10.0, 'the safe output')
    assert not np.any(ctrl.wrenches()[-1][1])
    ctrl.odom(400 * MS + 2 * 10**9)                      # stamped 2 s ahead: rejected
    ctrl.set_clock(500 * MS)
    ctrl.wait_status(lambda s: 'odom_future' in s.reason, 'the rejection named')
    ctrl.odom(500 * MS)                                  # a good one: commanding again
    ctrl.wait_command(500 * MS)
    active = ctrl.wait_state('ACTIVE', since=len(ctrl.statuses()) - 1)
    assert active.values['adaptation_frozen'] == 'false'


def test_hold_repeats_the_last_command_as_it_was_and_ends_within_hold_timeout(ros_context):
    ctrl = ControllerUnderTest(ros_context, {**PAPER, 'watchdog_action': 'hold',
                                             'hold_timeout': 0.5})
    try:
        ctrl.set_clock(0)
        ctrl.reference(0, n=300)
        ctrl.odom(0)
        law = ctrl.wait_command(0)
        n = len(ctrl.commands)
        for t in range(50 * MS, 1500 * MS, 50 * MS):     # the vehicle stalls: sim time goes on
            ctrl.set_clock(t)
            ctrl.take_ready()                            # the safe output due now
        after = ctrl.wrenches()[n:]
    finally:
        ctrl.close()
    held = [(t, tau) for t, tau in after if np.any(tau)]
    zeros = [(t, tau) for t, tau in after if not np.any(tau)]
    assert held and zeros, after
    assert all(t == 0 and np.array_equal(tau, law) for t, tau in held)   # never restamped
    first_zero = next(k for k, (_, tau) in enumerate(after) if not np.any(tau))
    assert all(not np.any(tau) for _, tau in after[first_zero:])     # then zero, for good
    assert 500 * MS < after[first_zero][0] <= 600 * MS               # within hold_timeout


def test_a_fault_gives_zero_at_once_and_holds_until_reset(ros_context):
    # gains at their bounds and a reference 100 m away: the law's force overflows
    ctrl = ControllerUnderTest(ros_context, {**PAPER, 'k_d': [1e5] * 4, 'lambda': [1e3] * 4})
    try:
        ctrl.set_clock(0)
        far = samples(300)
        for s in far:
            s.eta[0] += 100.0
        ctrl.reference(0, window=far)
        ctrl.odom(0)
        fault = ctrl.wait_state('FAULT')
        assert 'update reverted' in fault.reason and fault.values['adaptation_frozen'] == 'true'
        ctrl.take_ready()
        zero = ctrl.answers(0)
        assert zero and not any(np.any(tau) for tau in zero)     # zero at once, no law
        ctrl.set_clock(DT)
        ctrl.odom(DT)
        ctrl.take_ready()
        assert ctrl.law_commands(DT) == []                  # nothing computed meanwhile
        assert ctrl.set_parameters(k_d=[10.0, 20.0, 50.0, 10.0],
                                   **{'lambda': [50.0, 10.0, 20.0, 20.0]}).successful
        assert ctrl.reset_estimates().success
        ctrl.set_clock(2 * DT)
        ctrl.odom(2 * DT)
        assert np.any(ctrl.wait_command(2 * DT))
    finally:
        ctrl.close()


def test_freeze_keeps_the_estimate_and_reset_returns_it_to_its_start(ctrl):
    ctrl.set_clock(0)
    ctrl.reference(0)
    for k in range(5):
        ctrl.odom(k * DT)
        ctrl.wait_command(k * DT)
    ctrl.spin_until(lambda: len(ctrl.estimates) >= 5, 10.0, 'the estimates')
    first = ctrl.estimates.messages[0]
    assert alpha_hat_names(first) == list(PAPER_PARAM_NAMES)
    assert ctrl.freeze(True).success
    frozen = list(ctrl.estimates.messages[-1].data)
    for k in (5, 6):
        ctrl.odom(k * DT)
        ctrl.wait_command(k * DT)
    ctrl.spin_until(lambda: len(ctrl.estimates) >= 7, 10.0, 'the estimates')
    assert list(ctrl.estimates.messages[-1].data) == frozen
    assert ctrl.freeze(False).success and ctrl.reset_estimates().success
    ctrl.odom(7 * DT)
    ctrl.wait_command(7 * DT)
    ctrl.spin_until(lambda: len(ctrl.estimates) >= 8, 10.0, 'the estimate after the reset')
    # one update from the initial estimate: back near the start, not where it was
    start = np.array(ctrl.estimates.messages[0].data)
    after = np.array(ctrl.estimates.messages[-1].data)
    assert np.abs(after - start).max() < np.abs(np.array(frozen) - start).max()


def test_axes_the_thrusters_cannot_give_stop_adapting(ros_context):
    """The allocator's achievable wrench short of the command in X: the rows of X (and,
    for the paper law's world rows, of Y) stop adapting from the next update, the others
    go on; given in full again, X is released."""
    ctrl = ControllerUnderTest(ros_context, {**PAPER, 'gamma_preset': 'recommended'})
    moving = {'nu': (0.1, 0.05, 0.05, 0.05)}
    try:
        ctrl.set_clock(0)
        ctrl.reference(0, window=samples(100, velocity=(0.1, 0.1, 0.1, 0.1),
                                         acceleration=(0.05, 0.05, 0.05, 0.05)))
        ctrl.odom(0, **moving)
        tau0 = ctrl.wait_command(0)
        ctrl.achievable(DT, [0.5 * tau0[0], *tau0[1:]])      # another command's stamp
        ctrl.achievable(0, [0.5 * tau0[0], *tau0[1:]])       # X short of the command
        for k in (1, 2, 3):
            ctrl.set_clock(k * DT)
            ctrl.odom(k * DT, **moving)
            ctrl.wait_command(k * DT)
        ctrl.spin_until(lambda: len(ctrl.estimates) >= 4, 10.0, 'the estimates')
        limited = ctrl.wait_status(lambda s: s.values['actuator_limited_axes'] == 'X',
                                   'X limited')
        assert 'X' in limited.values['saturated_axes']
        e = [np.array(m.data) for m in ctrl.estimates.messages]
        # the estimate integrates the previous update's rate: the limit shows one later
        assert np.any(e[1][:4] != e[0][:4])               # x, y rows moved before
        assert np.all(e[3][:4] == e[2][:4])               # ... not with X limited
        assert np.any(e[3][4:] != e[2][4:])               # z, yaw rows go on
        ctrl.achievable(3 * DT, ctrl.law_commands(3 * DT)[0])  # given in full: released
        n = len(ctrl.statuses())
        ctrl.wait_status(lambda s: s.values['actuator_limited_axes'] == '', 'X released',
                         since=n)
    finally:
        ctrl.close()


def test_diagnostics_report_state_reason_and_every_key(ctrl):
    status = ctrl.wait_state('WAITING')
    assert status.message.startswith('WAITING: ') and status.level == DiagnosticStatus.ERROR
    assert status.values['lifecycle'] == 'active' and status.values['gains'] == 'given'
    for key in ('reason', 'estop', 'output_age_s', 'saturated_axes', 'estimates_in_bounds',
                'adaptation_frozen', 'odom_publishers', 'reference_publishers',
                'source_conflicts', 'qos_incompatible', 'messages_lost',
                'rejected_odom_future', 'rejected_reference_bounds', 'odom_rate_hz',
                'odom_delay_s', 'rate_warning', 'k_d', 'lambda'):
        assert key in status.values, key


def feed(ctrl, period_ns: int, n: int, delay_ns: int = 0) -> None:
    for k in range(n):
        t = k * period_ns
        ctrl.set_clock(t + delay_ns)
        ctrl.reference(t, n=3 + period_ns // DT)
        ctrl.odom(t, eta=(0.001 * k, 9.0, 9.0, 1.0), nu=(0.1, 0.0, 0.0, 0.0))
        ctrl.wait_command(t)


@pytest.mark.parametrize('period_ns, delay_ns, warned', [(DT, 0, False),
                                                        (20 * DT, 10 * DT, True)])
def test_diagnostics_warn_when_the_odometry_is_too_slow_for_the_gains(ctrl, period_ns,
                                                                      delay_ns, warned):
    feed(ctrl, period_ns, 12, delay_ns)
    status = ctrl.wait_status(lambda s: s.values['odom_rate_hz'] != '' and s.state == 'ACTIVE',
                              'a measured rate', since=len(ctrl.statuses()))
    assert float(status.values['odom_rate_hz']) == pytest.approx(1e9 / period_ns)
    assert float(status.values['odom_delay_s']) == pytest.approx(delay_ns / 1e9)
    assert (status.level == DiagnosticStatus.WARN) == warned, status.message
    assert bool(status.values['rate_warning']) == warned
    if warned:
        assert 'odometry at 5 Hz, 0.1 s late' in status.values['rate_warning']
        assert status.values['rate_warning'] in status.message


def test_diagnostics_warn_when_the_odometry_is_slower_than_the_supervisor_timeouts(
        ros_context):
    """Odometry every 0.6 s with output_timeout 1 s and watchdog_timeout 0.5 s: the
    watchdog trips between samples, and the warning says to raise it."""
    ctrl = ControllerUnderTest(ros_context, {**PAPER, 'output_timeout': 1.0,
                                             'stale_timeout': 2.0})
    try:
        feed(ctrl, 60 * DT, 8)
        status = ctrl.wait_status(lambda s: 'watchdog_timeout' in s.values['rate_warning'],
                                  'the warning')
        assert 'not faster than watchdog_timeout 0.5 s' in status.values['rate_warning']
        assert 'output_timeout' not in status.values['rate_warning']
        assert status.level != DiagnosticStatus.OK
    finally:
        ctrl.close()


def test_commands_are_volatile_a_transient_local_subscriber_gets_none_and_is_reported(ctrl):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    ctrl.set_clock(0)
    ctrl.reference(0, n=300)
    for k in range(3):
        ctrl.odom(k * DT)
        ctrl.wait_command(k * DT)
    latched = ctrl.capture(WrenchStamped, 'cmd_wrench', QoSProfile(
        depth=100, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    late = ctrl.capture(WrenchStamped, 'cmd_wrench', QoSProfile(depth=100))
    reported = ctrl.wait_status(lambda s: s.values['qos_incompatible'] != '0',
                                'the incompatible QoS')
    ctrl.spin_until(lambda: ctrl.node.count_subscribers('cmd_wrench') >= 3, 10.0, 'matched')
    for k in range(3, 6):
        ctrl.set_clock(k * DT)
        ctrl.odom(k * DT)
        ctrl.wait_command(k * DT)
    ctrl.spin_until(lambda: any(m.header.stamp.nanosec == 5 * DT for m in late.messages),
                    10.0, 'the late subscriber to get the newest command')
    assert len(latched) == 0                       # transient local: nothing, ever
    stamps = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in late.messages}
    assert not stamps & {0, DT, 2 * DT}            # nothing from before it matched
    assert int(reported.values['qos_incompatible']) >= 1
