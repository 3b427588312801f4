"""Commands over DDS are volatile, as ROS command topics are: a subscriber that asks for
transient local is handed none (the controller reports the incompatible QoS on
/diagnostics), one that joins late gets only commands sent after it matched, none older
than a second; ``require_recorder`` holds the first command until a recorder has matched
``cmd_wrench``, so the recorder gets every one.

The real controller and trajectory processes on the wall clock beside the vehicle
emulator; each run is checked by safety_harness.check_run. One ROS domain for the module
(auv_common.testing.next_domain).
"""
from __future__ import annotations

import time

import pytest
from geometry_msgs.msg import WrenchStamped
from process_waits import wait_until
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from safety_harness import (
    RECORD_QOS,
    WAIT_S,
    lasting,
    loop_on,
    safe_run,
    stamp_ns,
    wait_tracking,
)

from auv_common.testing import SpunNode, next_domain

pytestmark = pytest.mark.dds

MAX_AGE_S = 1.0
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    with loop_on(tmp_path_factory.mktemp('safety-commands'), next_domain()) as loop:
        yield loop


def test_no_subscriber_is_handed_an_old_command_whatever_qos_it_asks_for(loop):
    obs, vehicle = loop.observer, loop.vehicle
    wait_tracking(obs, vehicle, loop.procs)
    # commands older than a late subscriber may be given, sent before it joins
    wait_until(lambda: obs.commands(until=time.time() - 2 * MAX_AGE_S), WAIT_S,
               'commands sent well before the late subscribers', loop.procs)
    with safe_run(obs, loop.limits, loop.procs, vehicle) as result:
        t_join = time.time()
        with SpunNode('late_driver', loop.domain) as driver:
            latched = driver.capture(WrenchStamped, 'cmd_wrench', LATCHED)
            late = driver.capture(WrenchStamped, 'cmd_wrench', RECORD_QOS)
            driver.start()
            wait_until(lambda: len(late) >= 50, WAIT_S, 'commands at the late subscriber',
                       loop.procs)
            reported = obs.wait_status(lambda s: s.count('qos_incompatible') >= 1,
                                       'the incompatible QoS reported', loop.procs,
                                       since=t_join)
            timed = late.timed
            assert len(latched) == 0
    run = result()
    assert run.nonzero()
    assert all(stamp_ns(m.header.stamp) / 1e9 >= t_join - 0.05 for m, _, _ in timed)
    ages = [received - stamp_ns(m.header.stamp) / 1e9 for m, _, received in timed]
    assert max(ages) <= MAX_AGE_S, max(ages)
    assert reported.state == 'ACTIVE'


def test_require_recorder_holds_the_first_command_until_a_recorder_has_matched(loop):
    obs, vehicle = loop.observer, loop.vehicle
    loop.nodes.stop('controller')
    t_start = time.time()
    loop.nodes.start('controller', {'require_recorder': True})
    held = obs.wait_status(lambda s: 'require_recorder' in s.reason, 'held for a recorder',
                           loop.procs, since=t_start)
    with safe_run(obs, loop.limits, loop.procs, vehicle, since=held.sent) as result:
        lasting(1.0)            # held without a recorder: no law command (below)
        t_recorder = time.time()
        with SpunNode('recorder', loop.domain) as recorder:
            recorded = recorder.capture(WrenchStamped, 'cmd_wrench', RECORD_QOS)
            recorder.start()
            wait_tracking(obs, vehicle, loop.procs)
            wait_until(lambda: len(recorded) >= 50, WAIT_S, 'commands at the recorder',
                       loop.procs)
            got = {(stamp_ns(m.header.stamp), m.wrench.force.x) for m in recorded.messages}
    run = result()
    assert held.state == 'WAITING'
    assert not [c for c in run.nonzero() if c.sent < t_recorder]
    first_law = min((c for c in run.nonzero()), key=lambda c: c.sent)
    assert (first_law.stamp_ns, first_law.values[0]) in got      # the recorder has it
