"""The e-stop over DDS: latched from a default-QoS publisher and from a best-effort one
(zero wrench at >= 10 Hz while latched), a ``false`` after it (still latched),
``~/release_estop`` refusing while a source says true and succeeding after, and a
controller restarted while a transient-local e-stop is latched: it does not drive and
refuses activation until released.

The real controller and trajectory processes on the wall clock beside the vehicle
emulator; each test asserts, over its whole run, the rules of safety_harness.check_run.
ROS_DOMAIN_ID 12.
"""
from __future__ import annotations

import threading
import time

import pytest
from process_waits import wait_until
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from safety_harness import (
    ACTIVATE,
    CONFIGURE,
    WAIT_S,
    Observer,
    assert_safe_output,
    loop_on,
    safe_run,
    wait_tracking,
)
from std_msgs.msg import Bool

pytestmark = pytest.mark.dds

DOMAIN = 12
ESTOP_QOS = {
    'default': 10,                                  # create_publisher(Bool, 'estop', 10)
    'best_effort': QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                              reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE),
    'transient_local': QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL),
}


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    with loop_on(tmp_path_factory.mktemp('safety-estop'), DOMAIN) as loop:
        yield loop


class EStopButton:
    """An e-stop publisher of the test's: ``press`` sends true at 5 Hz (as a held
    button's driver does) until ``stop``; ``send`` sends one value."""

    def __init__(self, observer: Observer, qos) -> None:
        self.node = observer.node
        self.pub = self.node.create_publisher(Bool, 'estop', qos)
        self._pressing = threading.Event()
        self._timer = self.node.create_timer(0.2, self._tick)

    def matched(self, procs) -> None:
        wait_until(lambda: self.pub.get_subscription_count() >= 1, WAIT_S,
                   'the controller to match the e-stop publisher', procs)

    def _tick(self) -> None:
        if self._pressing.is_set():
            self.pub.publish(Bool(data=True))

    def press(self) -> None:
        self._pressing.set()
        self.pub.publish(Bool(data=True))

    def stop(self) -> None:
        self._pressing.clear()

    def send(self, value: bool) -> None:
        self.pub.publish(Bool(data=value))

    def close(self) -> None:
        self.node.destroy_timer(self._timer)
        self.node.destroy_publisher(self.pub)


@pytest.fixture
def button(loop, request):
    b = EStopButton(loop.observer, ESTOP_QOS[request.param])
    try:
        b.matched(loop.procs)
        wait_tracking(loop.observer, loop.vehicle, loop.procs)
        yield b
    finally:
        b.close()


def released_after(obs: Observer, procs, what: str) -> None:
    """Call ``~/release_estop`` every 0.5 s (as an operator would retry) until it
    succeeds; bounded."""
    def release() -> bool:
        if obs.release_estop().success:
            return True
        time.sleep(0.5)
        return False
    wait_until(release, WAIT_S, f'release_estop to succeed {what}', procs)


@pytest.mark.parametrize('button', ['default', 'best_effort'], indirect=True)
def test_estop_latches_false_does_not_release_release_refused_while_true(loop, button):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        button.press()
        estop = obs.wait_state('ESTOP', loop.procs)
        refused = obs.release_estop()            # the button still says true
        time.sleep(1.0)
        button.stop()
        for _ in range(3):
            button.send(False)
            time.sleep(0.2)
        time.sleep(1.0)
        still = obs.statuses()[-1]
        t_release = time.time()
        released = obs.release_estop()
        wait_tracking(obs, loop.vehicle, loop.procs)
    run = result()
    assert estop.values.get('estop') == 'latched' and estop.reason, estop.values
    assert not refused.success and refused.message, refused
    assert still.state == 'ESTOP' and still.values.get('estop') == 'latched', still.values
    assert released.success, released.message
    assert_safe_output(run, estop.sent, t_release)


@pytest.mark.parametrize('button', ['default'], indirect=True)
def test_release_refused_within_two_seconds_of_a_true(loop, button):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle):
        button.send(True)                         # once: the source says nothing more
        estop = obs.wait_state('ESTOP', loop.procs)
        refused = obs.release_estop()
        released_after(obs, loop.procs, 'once the true is older than 2 s')
        t_release = time.time()
        wait_tracking(obs, loop.vehicle, loop.procs)
    assert not refused.success and refused.message, refused
    assert t_release - estop.sent >= 1.5          # the 2 s from the true, not from the status


def test_controller_restarted_while_latched_does_not_drive_and_refuses_activation(loop):
    obs = loop.observer
    button = EStopButton(obs, ESTOP_QOS['transient_local'])
    try:
        button.matched(loop.procs)
        wait_tracking(obs, loop.vehicle, loop.procs)
        with safe_run(obs, loop.limits, loop.procs, loop.vehicle):
            button.send(True)
            obs.wait_state('ESTOP', loop.procs)
        loop.nodes.stop('controller')
        t_restart = time.time()
        restarted = loop.nodes.start('controller', autostart=False)
        wait_until(lambda: obs.commands(t_restart), WAIT_S,
                   'the restarted controller\'s first wrench', loop.procs)
        start = obs.commands(t_restart)[0].sent
        with safe_run(obs, loop.limits, loop.procs, loop.vehicle, since=start) as result:
            latched = obs.wait_status(lambda s: s.values.get('estop') == 'latched',
                                      'the restarted controller to latch the e-stop',
                                      loop.procs)
            configured = obs.transition(CONFIGURE)
            activated = obs.transition(ACTIVATE)
            # more than 2 s after the true arrived: a transient-local true still holds
            time.sleep(max(0.0, latched.sent + 2.5 - time.time()))
            refused = obs.release_estop()
            button.send(False)
            released_after(obs, loop.procs, 'after the source said false')
            after_release = obs.wait_status(lambda s: s.values.get('estop') == 'released',
                                            'the release on /diagnostics', loop.procs)
            t_active = time.time()
            reactivated = obs.transition(ACTIVATE)
            wait_tracking(obs, loop.vehicle, loop.procs)
        run = result()
    finally:
        button.close()
    assert restarted.poll() is None
    assert latched.state == 'ESTOP', latched.message
    assert configured and not activated
    assert not refused.success and refused.message, refused
    assert after_release.state == 'INACTIVE', after_release.message
    assert reactivated
    assert all(c.is_zero for c in run.commands if c.sent < t_active), 'drove while latched'
