"""The e-stop over DDS: latched from a default-QoS publisher and from a best-effort one
(zero wrench at >= 10 Hz while latched), a ``false`` after it (still latched),
``~/release_estop`` refused while any publisher may still say true (a transient-local one
whose kept sample says so, whatever another says; any that said true in the last 2 s),
a release that leaves the controller inactive (ERROR saying why, no law command) until a
lifecycle activation, a controller restarted while a transient-local e-stop is latched
(it does not drive and refuses activation until released), and an autostart controller
restarted without the project's DDS profile while a latched e-stop is out: no law
command, ever.

The real controller and trajectory processes on the wall clock beside the vehicle
emulator; each test asserts, over its whole run, the rules of safety_harness.check_run.
One ROS domain for the module (auv_common.testing.next_domain).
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
    Loop,
    Observer,
    assert_safe_output,
    lasting,
    loop_on,
    released_when_clear,
    safe_run,
    wait_tracking,
)
from std_msgs.msg import Bool

from auv_common.testing import next_domain

pytestmark = pytest.mark.dds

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
    with loop_on(tmp_path_factory.mktemp('safety-estop'), next_domain()) as loop:
        yield loop


class EStopButton:
    """An e-stop publisher of the test's: ``press`` sends true at 5 Hz (as a held
    button's driver does) until ``stop``; ``send`` sends one value."""

    def __init__(self, observer: Observer, qos) -> None:
        self.observer, self.node = observer, observer.node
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
        self.observer.destroy_timer(self._timer)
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


def restarted_after_release(loop: Loop, t_release: float) -> tuple[float, object]:
    """After a release: the controller is inactive, says why, commands nothing; a
    lifecycle activation starts it again. (activation time, the status after the
    release)."""
    obs = loop.observer
    after = obs.wait_status(lambda s: s.values.get('estop') == 'released',
                            'the release on /diagnostics', loop.procs, since=t_release)
    lasting(1.0)        # released, not activated: no law command meanwhile (the callers')
    t_activate = time.time()
    assert obs.transition(ACTIVATE)
    wait_tracking(obs, loop.vehicle, loop.procs)
    return t_activate, after


def assert_not_commanding_between(run, t0: float, t1: float) -> None:
    moving = [c for c in run.nonzero() if t0 <= c.sent <= t1]
    assert not moving, f'{len(moving)} law commands after the release: {moving[:3]}'


@pytest.mark.parametrize('button', ['default', 'best_effort'], indirect=True)
def test_estop_latches_false_does_not_release_release_refused_while_true(loop, button):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        button.press()
        estop = obs.wait_state('ESTOP', loop.procs)
        refused = obs.release_estop()            # the button still says true
        lasting(1.0)                # held a second: zero at 10 Hz (assert_safe_output)
        button.stop()
        t_false = time.time()
        for _ in range(3):
            button.send(False)
        # a false never releases: every status for a second after them says ESTOP
        still = obs.wait_status(lambda s: True, 'a status a second after the falses',
                                loop.procs, since=t_false + 1.0)
        after_false = obs.statuses(t_false, still.sent)
        t_release = time.time()
        released = released_when_clear(obs, loop.procs, 'once no true for 2 s')
        t_activate, after = restarted_after_release(loop, t_release)
    run = result()
    assert estop.values.get('estop') == 'latched' and estop.reason, estop.values
    assert estop.values.get('lifecycle') in ('active', 'inactive'), estop.values
    assert not refused.success and refused.message, refused
    assert all(s.state == 'ESTOP' and s.values.get('estop') == 'latched'
               for s in after_false), [s.message for s in after_false]
    assert 'lifecycle activation' in released, released
    assert after.state == 'INACTIVE' and 'e-stop released' in after.reason, after.message
    assert_safe_output(run, estop.sent, t_release)
    assert_not_commanding_between(run, estop.sent, t_activate)


@pytest.mark.parametrize('button', ['default'], indirect=True)
def test_release_refused_within_two_seconds_of_a_true(loop, button):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        button.send(True)                         # once: the source says nothing more
        estop = obs.wait_state('ESTOP', loop.procs)
        refused = obs.release_estop()
        released_when_clear(obs, loop.procs, 'once the true is older than 2 s')
        t_release = time.time()
        t_activate, _ = restarted_after_release(loop, t_release)
    assert not refused.success and refused.message, refused
    assert t_release - estop.sent >= 1.5          # the 2 s from the true, not from the status
    assert_not_commanding_between(result(), estop.sent, t_activate)


def test_release_is_refused_while_any_publisher_may_still_say_true(loop):
    """A transient-local button latched true and another saying false after it: refused
    while the first one's kept sample says true, released once it says false; then two
    default-QoS buttons, one true, one false after it: refused while the true is recent,
    released once it is not."""
    obs = loop.observer
    latched_a = EStopButton(obs, ESTOP_QOS['transient_local'])
    latched_b = EStopButton(obs, ESTOP_QOS['transient_local'])
    volatile_c = EStopButton(obs, ESTOP_QOS['default'])
    volatile_d = EStopButton(obs, ESTOP_QOS['default'])
    buttons = (latched_a, latched_b, volatile_c, volatile_d)
    latched, released, after = [], [], []
    try:
        for b in buttons:
            b.matched(loop.procs)
        wait_tracking(obs, loop.vehicle, loop.procs)
        with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
            latched_a.send(True)
            latched.append(obs.wait_state('ESTOP', loop.procs))
            # past the 2 s a true stays recent: only A's kept sample says true now
            lasting(2.5)
            latched_b.send(False)           # kept by B at once: what a release reads
            refused_latched = obs.release_estop()
            latched_a.send(False)
            released.append((time.time(), released_when_clear(obs, loop.procs,
                                                              'once A says false')))
            after.append(restarted_after_release(loop, released[-1][0]))
            volatile_c.send(True)
            latched.append(obs.wait_state('ESTOP', loop.procs))     # C's true is in
            volatile_d.send(False)
            refused_recent = obs.release_estop()
            released.append((time.time(), released_when_clear(
                obs, loop.procs, 'once C\'s true is 2 s old')))
            after.append(restarted_after_release(loop, released[-1][0]))
        run = result()
    finally:
        for b in buttons:
            b.close()
    assert not refused_latched.success, refused_latched.message
    assert 'transient-local e-stop publisher still says true' in refused_latched.message
    assert not refused_recent.success and 'said true' in refused_recent.message
    for estop, (t_release, message), (t_activate, status) in zip(latched, released, after):
        assert 'lifecycle activation' in message, message
        assert status.state == 'INACTIVE', status.message
        assert_safe_output(run, estop.sent, t_release)
        assert_not_commanding_between(run, estop.sent, t_activate)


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
            # past the 2 s a true stays recent: only the kept sample can refuse now
            lasting(max(0.0, latched.sent + 2.5 - time.time()))
            refused = obs.release_estop()
            button.send(False)
            released_when_clear(obs, loop.procs, 'after the source said false')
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
    assert not refused.success and 'still says true' in refused.message, refused
    assert after_release.state == 'INACTIVE', after_release.message
    assert reactivated
    assert all(c.is_zero for c in run.commands if c.sent < t_active), 'drove while latched'


RESTARTS = 3


def test_autostart_controller_restarted_without_the_profile_never_drives_while_latched(loop):
    """As ``ros2 run`` starts it (no project DDS profile: announcements every 3 s, so a
    missed first one delays discovery that long), with autostart, while a latched e-stop
    is out and the vehicle and reference would have it drive: restarted again and again,
    no law command ever goes out, each restart ends up ESTOP."""
    obs = loop.observer
    button = EStopButton(obs, ESTOP_QOS['transient_local'])
    try:
        button.matched(loop.procs)
        button.send(True)
        obs.wait_state('ESTOP', loop.procs)
        t0 = time.time()
        latched_again = []
        for _ in range(RESTARTS):
            loop.nodes.stop('controller')
            t_start = time.time()
            loop.nodes.start('controller', autostart=True, profile=False)
            latched_again.append(obs.wait_status(
                lambda s: s.values.get('estop') == 'latched', 'the restart to latch',
                loop.procs, since=t_start))
            lasting(1.0)            # latched again: no law command meanwhile (law, below)
        t_end = time.time()
        with safe_run(obs, loop.limits, loop.procs, loop.vehicle, since=t_end):
            button.send(False)
            released_when_clear(obs, loop.procs, 'after the button said false')
            assert obs.transition(ACTIVATE)
            wait_tracking(obs, loop.vehicle, loop.procs)
    finally:
        button.close()
    law = [c for c in obs.commands(t0, t_end) if not c.is_zero]
    assert not law, f'{len(law)} law commands from a controller restarted while latched'
    assert all(s.state == 'ESTOP' for s in latched_again)
    assert len(obs.commands(t0, t_end)) > 10 * RESTARTS       # the safe output went on
