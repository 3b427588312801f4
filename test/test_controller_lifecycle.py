"""The controller node process over DDS, on the wall clock, through its public interface
only: lifecycle services, the e-stop topic from publishers of any QoS, ``release_estop``,
refused run-time parameters, and the safe output (never silent, zero at once on
deactivate, a last zero on SIGINT). ROS_DOMAIN_ID 1-9, localhost discovery, every
process ended by its pid."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from process_waits import wait_until
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from test_fault_injection import Observer

from auv_bringup.processes import parameters_yaml, ros_environment, start_node
from auv_common.ros import qos

pytestmark = pytest.mark.dds

REPO = Path(__file__).resolve().parents[1]
SOURCES = [REPO / 'auv_common', REPO / 'auv_adaptive_control', REPO / 'auv_sim_plant',
           REPO / 'auv_trajectory']
MAX_GAP_S = 0.6            # the longest silence allowed on cmd_wrench
CALL_TIMEOUT_S = 20.0


class Client(Observer):
    """The fault-injection suite's observer (cmd_wrench, /diagnostics), plus service
    calls and e-stop publishers."""

    def call(self, srv_type, name: str, request):
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=CALL_TIMEOUT_S), name
        future = client.call_async(request)
        deadline = time.monotonic() + CALL_TIMEOUT_S
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert future.done(), f'{name}: no answer'
        self.node.destroy_client(client)
        return future.result()

    def transition(self, transition_id: int) -> bool:
        req = ChangeState.Request()
        req.transition.id = transition_id
        return self.call(ChangeState, '/auv/controller/change_state', req).success

    def lifecycle_state(self) -> str:
        return self.call(GetState, '/auv/controller/get_state', GetState.Request()
                         ).current_state.label

    def state_after(self, t: float) -> str | None:
        """The state on the last /diagnostics received after ``t`` (monotonic)."""
        diags = [s for w, s in self.snapshot()[2] if w > t]
        return values(diags[-1])['state'] if diags else None

    def zeros_and_times(self) -> list[tuple[float, np.ndarray]]:
        return [(w, tau) for w, _, tau in self.snapshot()[0]]


def values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def node_environment(domain: int) -> dict[str, str]:
    env = ros_environment(domain, 'LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join(
        [*map(str, SOURCES), *filter(None, [os.environ.get('PYTHONPATH')])])
    return env


@pytest.fixture
def controller(tmp_path: Path):
    """start(domain, **parameters) -> (process, client); both ended afterwards."""
    made = []

    def start(domain: int, **parameters):
        assert 1 <= domain <= 9
        params = tmp_path / f'params{domain}.yaml'
        params.write_text(parameters_yaml({'controller': parameters}))
        client = Client(domain)
        proc = start_node('controller', params, node_environment(domain),
                          tmp_path / f'logs{domain}')
        made.append((proc, client))
        return proc, client
    try:
        yield start
    finally:
        for proc, client in made:
            try:
                proc.stop(grace=10.0)
            finally:
                client.close()


def assert_never_silent_and_zero(cmds, t_from: float, t_to: float) -> None:
    """Every wrench zero, and no gap longer than MAX_GAP_S in [t_from, t_to]."""
    times = [t for t, _ in cmds if t_from <= t <= t_to]
    assert times, 'nothing published'
    gaps = np.diff([t_from, *times, t_to])
    assert gaps.max() <= MAX_GAP_S, f'a gap of {gaps.max():.2f} s on cmd_wrench'
    assert all(not np.any(tau) for t, tau in cmds if t_from <= t <= t_to)


def test_lifecycle_over_its_services_safe_output_throughout(controller):
    proc, client = controller(1)
    wait_until(lambda: len(client.zeros_and_times()) >= 10, 30, 'the safe output', {'c': proc})
    t0 = time.monotonic()
    assert client.lifecycle_state() == 'unconfigured'
    wait_until(lambda: client.state_after(t0) == 'INACTIVE', 10, 'INACTIVE on /diagnostics',
               {'c': proc})
    diag = [s for w, s in client.snapshot()[2] if w > t0][-1]
    assert diag.level == DiagnosticStatus.ERROR and diag.message.startswith('INACTIVE: ')
    assert client.transition(Transition.TRANSITION_CONFIGURE)
    assert client.transition(Transition.TRANSITION_ACTIVATE)
    assert client.lifecycle_state() == 'active'
    t1 = time.monotonic()
    wait_until(lambda: client.state_after(t1) == 'WAITING', 10, 'WAITING (no inputs)',
               {'c': proc})
    assert client.transition(Transition.TRANSITION_DEACTIVATE)
    assert client.lifecycle_state() == 'inactive'
    time.sleep(1.0)
    assert_never_silent_and_zero(client.zeros_and_times(), t0, time.monotonic() - 0.1)
    assert proc.poll() is None


def test_estop_from_default_and_best_effort_publishers_latches_and_release_refuses(
        controller):
    proc, client = controller(2, autostart=True)
    wait_until(lambda: client.state_after(0.0) == 'WAITING', 30, 'WAITING', {'c': proc})
    default_qos = client.node.create_publisher(Bool, 'estop', 10)       # reliable, volatile
    best_effort = client.node.create_publisher(Bool, 'estop', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE))
    for pub in (default_qos, best_effort):
        wait_until(lambda: pub.get_subscription_count() >= 1, 20, 'the e-stop to match',
                   {'c': proc})
    release = '/auv/controller/release_estop'
    for pub in (default_qos, best_effort):
        t = time.monotonic()
        pub.publish(Bool(data=True))
        wait_until(lambda: client.state_after(t) == 'ESTOP', 10, 'ESTOP', {'c': proc})
        res = client.call(Trigger, release, Trigger.Request())  # its source says true
        assert not res.success and 'ago' in res.message, res.message
        pub.publish(Bool(data=False))                           # never releases
        time.sleep(1.0)
        assert client.state_after(time.monotonic() - 0.5) in (None, 'ESTOP')
        # the e-stop deactivated it; activation is refused while latched, and so is a
        # deactivation now (answered, the node goes on)
        assert client.lifecycle_state() == 'inactive'
        assert not client.transition(Transition.TRANSITION_ACTIVATE)
        assert not client.transition(Transition.TRANSITION_DEACTIVATE)
        time.sleep(1.2)                                         # 2 s since the true
        res = client.call(Trigger, release, Trigger.Request())
        assert res.success and 'lifecycle activation' in res.message, res.message
        assert client.lifecycle_state() == 'inactive'           # released: not started
        assert client.transition(Transition.TRANSITION_ACTIVATE)
    cmds = client.zeros_and_times()
    assert_never_silent_and_zero(cmds, cmds[0][0], cmds[-1][0])
    assert any(values(s)['estop'] == 'latched' for _, s in client.snapshot()[2])


def test_a_latched_transient_local_estop_stops_a_restarted_controller(controller, tmp_path):
    proc, client = controller(3, autostart=True)
    latched = client.node.create_publisher(Bool, 'estop', qos.ESTOP_LATCHED)
    latched.publish(Bool(data=True))
    wait_until(lambda: client.state_after(0.0) == 'ESTOP', 30, 'ESTOP', {'c': proc})
    proc.popen.send_signal(signal.SIGINT)
    assert proc.popen.wait(timeout=30) == 0
    # the same controller again (autostart): the publisher's last message latches it
    params = tmp_path / 'again.yaml'
    params.write_text(parameters_yaml({'controller': {'autostart': True}}))
    again = start_node('controller', params, node_environment(3), tmp_path / 'again')
    try:
        t = time.monotonic()
        wait_until(lambda: client.state_after(t) == 'ESTOP', 30, 'ESTOP after the restart',
                   {'c': again})
        res = client.call(Trigger, '/auv/controller/release_estop', Trigger.Request())
        assert not res.success and 'transient-local' in res.message, res.message
        assert all(not np.any(tau) for w, tau in client.zeros_and_times() if w > t)
    finally:
        again.stop(grace=10.0)


def test_start_only_and_absurd_parameters_are_refused_with_the_reason(controller):
    proc, client = controller(4, autostart=True)
    wait_until(lambda: client.state_after(0.0) == 'WAITING', 30, 'WAITING', {'c': proc})
    for name, value, words in (('use_sim_time', True, 'start-only'),
                               ('k_d', [1e300, 20.0, 50.0, 10.0], 'k_d[0] must be <='),
                               ('lambda', [5e3, 10.0, 20.0, 10.0], 'lambda[0] must be <='),
                               ('saturation', [0.0, 1.0, 1.0, 1.0], 'saturation[0] must be'),
                               ('autostart', False, 'read-only')):
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        result = client.call(SetParameters, '/auv/controller/set_parameters', req).results[0]
        assert not result.successful and words in result.reason, (name, result.reason)
    assert proc.poll() is None


def test_sigint_sends_a_last_zero_and_exits_cleanly(controller):
    proc, client = controller(5, autostart=True)
    wait_until(lambda: len(client.zeros_and_times()) >= 5, 30, 'the safe output', {'c': proc})
    # a vehicle that keeps the last command must get a zero last: the safe output is zero
    # here anyway, so count what arrives after the signal
    t = time.monotonic()
    proc.popen.send_signal(signal.SIGINT)
    assert proc.popen.wait(timeout=30) == 0, proc.log_tail()
    time.sleep(0.5)
    after = [tau for w, tau in client.zeros_and_times() if w > t]
    assert after and not np.any(after[-1])
