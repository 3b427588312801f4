"""The controller node process over DDS, on the wall clock, through its public interface
only: lifecycle services, the e-stop topic from publishers of any QoS, ``release_estop``,
refused run-time parameters, and the safe output (never silent, zero at once on
deactivate, a last zero on SIGINT). Observed by safety_harness's observer; each test on
its own ROS domain (the domain_id fixture), localhost discovery, every process ended by
its pid."""
from __future__ import annotations

import signal
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.msg import Transition
from process_waits import wait_until
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from safety_harness import WAIT_S, Observer, longest_gap, released_when_clear, repeat_until
from std_msgs.msg import Bool

from auv_bringup.processes import parameters_yaml, ros_environment, start_node
from auv_common import testing
from auv_common.ros import qos

pytestmark = pytest.mark.dds

MAX_GAP_S = 0.6            # the longest silence allowed on cmd_wrench


@pytest.fixture
def controller(tmp_path: Path, domain_id: int):
    """start(**parameters) -> (process, observer) on the test's domain; both ended
    afterwards."""
    made = []

    def start(**parameters):
        params = tmp_path / f'params{len(made)}.yaml'
        params.write_text(parameters_yaml({'controller': parameters}))
        observer = Observer(domain_id)
        proc = start_node('controller', params, ros_environment(domain_id, 'LOCALHOST'),
                          tmp_path / f'logs{len(made)}')
        made.append((proc, observer))
        return proc, observer
    try:
        yield start
    finally:
        for proc, observer in made:
            try:
                proc.stop(grace=10.0)
            finally:
                observer.close()


def assert_never_silent_and_zero(obs: Observer, t_from: float, t_to: float) -> None:
    """Every wrench sent from ``t_from`` to ``t_to`` zero, and no gap longer than
    MAX_GAP_S (once a command and a status sent after ``t_to`` have come, every one
    before has)."""
    cmds = obs.commands(t_from, t_to)
    assert cmds, 'nothing published'
    gap, start = longest_gap([c.sent for c in cmds], t_from, t_to)
    assert gap <= MAX_GAP_S, f'a gap of {gap:.2f} s on cmd_wrench {start - t_from:.2f} s in'
    assert all(c.is_zero for c in cmds), [c for c in cmds if not c.is_zero][:3]


def test_lifecycle_over_its_services_safe_output_throughout(controller):
    proc, obs = controller()
    procs = {'controller': proc}
    wait_until(lambda: len(obs.commands()) >= 10, WAIT_S, 'the safe output', procs)
    t0 = time.time()
    assert obs.lifecycle_state() == 'unconfigured'
    diag = obs.wait_state('INACTIVE', procs, since=t0)
    assert diag.level == DiagnosticStatus.ERROR and diag.message.startswith('INACTIVE: ')
    assert obs.transition(Transition.TRANSITION_CONFIGURE)
    assert obs.transition(Transition.TRANSITION_ACTIVATE)
    assert obs.lifecycle_state() == 'active'
    obs.wait_state('WAITING', procs)                    # no inputs
    assert obs.transition(Transition.TRANSITION_DEACTIVATE)
    assert obs.lifecycle_state() == 'inactive'
    # the safe output goes on, zero and never silent, for a second after it
    obs.wait_status(lambda s: s.state == 'INACTIVE', 'a status a second later', procs,
                    since=time.time() + 1.0)
    t_end = time.time()
    obs.wait_commands_after(t_end, procs)
    assert_never_silent_and_zero(obs, t0, t_end)
    assert proc.poll() is None


ESTOP_QOS = {
    'default': 10,                                      # reliable, volatile
    'best_effort': QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE),
}


@pytest.mark.parametrize('button', ESTOP_QOS)
def test_estop_latches_a_false_does_not_release_and_release_waits_for_quiet(controller,
                                                                           button):
    proc, obs = controller(autostart=True)
    procs = {'controller': proc}
    obs.wait_state('WAITING', procs, since=0.0)
    pub = obs.node.create_publisher(Bool, 'estop', ESTOP_QOS[button])
    wait_until(lambda: pub.get_subscription_count() >= 1, WAIT_S, 'the e-stop to match',
               procs)
    t_start = time.time()
    # a best-effort true sent once can be lost: the button repeats it, as a held one does
    repeat_until(pub, Bool(data=True),
                 lambda: any(s.state == 'ESTOP' for s in obs.statuses(t_start)),
                 'state ESTOP', procs)
    latched = obs.wait_state('ESTOP', procs, since=t_start)
    refused = obs.release_estop()                       # its source says true
    assert not refused.success and 'ago' in refused.message, refused.message
    t_false = time.time()
    # a false, sent for a second, never releases: every status from it on says ESTOP
    repeat_until(pub, Bool(data=False), lambda: bool(obs.statuses(t_false + 1.0)),
                 'a status a second after the false', procs)
    until = obs.statuses(t_false + 1.0)[0].sent
    after_false = obs.statuses(t_false, until)
    assert after_false and all(s.state == 'ESTOP' for s in after_false), after_false[-1]
    # the e-stop deactivated it; activation is refused while latched, and so is a
    # deactivation now (answered, the node goes on)
    assert obs.lifecycle_state() == 'inactive'
    assert not obs.transition(Transition.TRANSITION_ACTIVATE)
    assert not obs.transition(Transition.TRANSITION_DEACTIVATE)
    released = released_when_clear(obs, procs, 'once no true for 2 s')
    assert 'lifecycle activation' in released, released
    assert obs.lifecycle_state() == 'inactive'          # released: not started
    assert obs.transition(Transition.TRANSITION_ACTIVATE)
    t_end = time.time()
    obs.wait_commands_after(t_end, procs)
    assert_never_silent_and_zero(obs, t_start, t_end)
    assert latched.values['estop'] == 'latched'


def test_a_latched_transient_local_estop_stops_a_restarted_controller(controller, tmp_path,
                                                                      domain_id):
    proc, obs = controller(autostart=True)
    latched = obs.node.create_publisher(Bool, 'estop', qos.ESTOP_LATCHED)
    latched.publish(Bool(data=True))
    obs.wait_state('ESTOP', {'controller': proc}, since=0.0)
    proc.popen.send_signal(signal.SIGINT)
    assert proc.popen.wait(timeout=30) == 0
    # the same controller again (autostart): the publisher's last message latches it
    params = tmp_path / 'again.yaml'
    params.write_text(parameters_yaml({'controller': {'autostart': True}}))
    again = start_node('controller', params, ros_environment(domain_id, 'LOCALHOST'),
                       tmp_path / 'again')
    try:
        t = time.time()
        obs.wait_state('ESTOP', {'controller': again}, since=t)
        res = obs.release_estop()
        assert not res.success and 'transient-local' in res.message, res.message
        assert obs.commands(t) and all(c.is_zero for c in obs.commands(t))
    finally:
        again.stop(grace=10.0)


def test_start_only_and_absurd_parameters_are_refused_with_the_reason(controller):
    proc, obs = controller(autostart=True)
    obs.wait_state('WAITING', {'controller': proc}, since=0.0)
    for name, value, words in (('use_sim_time', True, 'start-only'),
                               ('k_d', [1e300, 20.0, 50.0, 10.0], 'k_d[0] must be <='),
                               ('lambda', [5e3, 10.0, 20.0, 10.0], 'lambda[0] must be <='),
                               ('saturation', [0.0, 1.0, 1.0, 1.0], 'saturation[0] must be'),
                               ('autostart', False, 'read-only')):
        result = obs.set_parameter(name, value)
        assert not result.successful and words in result.reason, (name, result.reason)
    assert proc.poll() is None


def test_sigint_sends_a_last_zero_and_exits_cleanly(controller):
    proc, obs = controller(autostart=True)
    wait_until(lambda: len(obs.commands()) >= 5, WAIT_S, 'the safe output',
               {'controller': proc})
    # a vehicle that keeps the last command must get a zero last: the safe output is zero
    # here anyway, so what counts is that one comes after the signal
    t = time.time()
    proc.popen.send_signal(signal.SIGINT)
    assert proc.popen.wait(timeout=30) == 0, proc.log_tail()
    # acknowledged before the process exits: here, or on its way to the callback
    testing.wait_until(lambda: obs.commands(t), WAIT_S, 'a command after the signal')
    assert obs.commands(t)[-1].is_zero
