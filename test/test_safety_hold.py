"""``watchdog_action: hold`` over DDS: when the vehicle stalls, the last command is
repeated as it was (its own stamp: never restamped as new, so a driver's own stale
check still sees its age) and ends within a second of the stall; zero after, tracking
again when the vehicle resumes.

The real controller and trajectory processes on the wall clock beside the vehicle
emulator; the run is checked by safety_harness.check_run (held repeats allowed in STALE
for hold_s only). One ROS domain for the module (auv_common.testing.next_domain).
"""
from __future__ import annotations

import time

import pytest
from safety_harness import lasting, loop_on, safe_run, wait_tracking

from auv_common.testing import next_domain

pytestmark = pytest.mark.dds

HOLD_S = 1.0          # a held command must end within this long of the stall
OUTAGE_S = 3.0        # how long the navigation stays dead after STALE


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    with loop_on(tmp_path_factory.mktemp('safety-hold'), next_domain(),
                 controller={'watchdog_action': 'hold', 'hold_timeout': 0.5}) as loop:
        yield loop


def test_a_held_command_is_never_restamped_and_ends_within_a_second_of_the_stall(loop):
    obs, vehicle = loop.observer, loop.vehicle
    wait_tracking(obs, vehicle, loop.procs)
    with safe_run(obs, loop.limits, loop.procs, vehicle, hold_s=HOLD_S) as result:
        wait_tracking(obs, vehicle, loop.procs)  # commands of the run before the stall
        vehicle.paused = True                    # navigation dead: nothing sent
        t_stall = time.time()
        stale = obs.wait_state('STALE', loop.procs)
        lasting(OUTAGE_S)           # the outage: held within HOLD_S, then zero (below)
        vehicle.paused = False
        wait_tracking(obs, vehicle, loop.procs)
    run = result()
    law = [c for c in run.nonzero() if c.sent <= stale.sent]      # before STALE
    after = [c for c in run.nonzero() if t_stall < c.sent < stale.sent + OUTAGE_S]
    answered = {(c.stamp_ns, c.values) for c in law}
    held = [c for c in after if c.sent > stale.sent]
    assert held, 'nothing was held'
    # every held command is one sent before STALE, as it was: never restamped
    assert all((c.stamp_ns, c.values) in answered for c in held), held[:3]
    assert max(c.stamp_ns for c in held) <= max(c.stamp_ns for c in law)
    # and the hold ends within a second of the stall, zero after it
    assert max(c.sent for c in after) <= t_stall + HOLD_S, max(c.sent for c in after) - t_stall
    zeros = [c for c in run.commands if t_stall + HOLD_S < c.sent < stale.sent + OUTAGE_S]
    assert zeros and all(c.is_zero for c in zeros)
