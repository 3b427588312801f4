"""The controller's lifecycle and its run-time parameters over DDS, as a vehicle
operator drives them: started without autostart it publishes zeros and reports ERROR
inactive; configure, activate: it tracks; deactivate: zero at once. Every invalid
lifecycle request (activate while active, configure while active, cleanup while
unconfigured, deactivate while inactive, an activation refused during an e-stop and a
deactivate after it, unknown ids and labels) is answered, and the controller lives on.
Absurd gains and limits (1e300) and ``use_sim_time`` set at run time are refused with the
reason; so is raising the saturation or a gain above its value at activation while
active (lowering is not); the controller goes on tracking.

The real controller and trajectory processes on the wall clock beside the vehicle
emulator; each test asserts, over its whole run, the rules of safety_harness.check_run.
One ROS domain for the module (auv_common.testing.next_domain). The tests run in file
order on one controller: each checks the lifecycle state it starts from.
"""
from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.msg import Transition
from safety_harness import (
    ACTIVATE,
    CONFIGURE,
    DEACTIVATE,
    Loop,
    assert_safe_output,
    lasting,
    limits_of,
    loop_on,
    released_when_clear,
    safe_run,
    wait_tracking,
)
from std_msgs.msg import Bool

from auv_common.testing import next_domain

pytestmark = pytest.mark.dds


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    with loop_on(tmp_path_factory.mktemp('safety-lifecycle'), next_domain(),
                 autostart=False) as loop:
        yield loop


def activated(loop: Loop) -> None:
    """Bring the controller to active (from wherever it is) and wait until it tracks."""
    obs = loop.observer
    if obs.lifecycle_state() == 'unconfigured':
        assert obs.transition(CONFIGURE)
    if obs.lifecycle_state() == 'inactive':
        assert obs.transition(ACTIVATE)
    assert obs.lifecycle_state() == 'active'
    wait_tracking(obs, loop.vehicle, loop.procs)


def test_without_autostart_it_publishes_zeros_and_reports_inactive(loop):
    obs = loop.observer
    start = obs.wait_first_command(loop.procs).sent
    assert obs.lifecycle_state() == 'unconfigured'
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle, since=start) as result:
        lasting(max(0.0, start + 2.0 - time.time()))     # 2 s of it: the safe output
    run = result()
    assert_safe_output(run, run.since, run.until)
    for s in run.statuses:
        assert s.state == 'INACTIVE' and s.level == DiagnosticStatus.ERROR, s.message
        assert s.values.get('lifecycle') == 'unconfigured', s.values
        assert 'inactive' in s.message.lower(), s.message


def test_activate_tracks_deactivate_gives_zero_at_once(loop):
    obs = loop.observer
    assert obs.lifecycle_state() == 'unconfigured'
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        assert obs.transition(CONFIGURE)
        inactive = obs.wait_status(lambda s: s.values.get('lifecycle') == 'inactive',
                                   'lifecycle inactive on /diagnostics', loop.procs)
        t_activate = time.time()
        assert obs.transition(ACTIVATE)
        wait_tracking(obs, loop.vehicle, loop.procs)
        t_request = time.time()
        assert obs.transition(DEACTIVATE)
        t_response = time.time()
        after = obs.wait_status(lambda s: s.values.get('lifecycle') == 'inactive',
                                'lifecycle inactive again', loop.procs, since=t_request)
        lasting(1.0)                # inactive: no law command meanwhile (moving, below)
        t_again = time.time()                   # before: its first command may come
        assert obs.transition(ACTIVATE)         # before the answer; and it tracks again
        wait_tracking(obs, loop.vehicle, loop.procs)
    run = result()
    assert inactive.state == 'INACTIVE', inactive.message
    assert all(c.is_zero for c in run.commands if c.sent < t_activate)
    zero_at_once = [c for c in run.commands if t_request <= c.sent <= t_response and c.is_zero]
    assert zero_at_once, 'no zero wrench during the deactivation'
    moving = [c for c in run.nonzero() if t_response < c.sent < t_again]
    assert not moving, moving[:3]
    assert after.state == 'INACTIVE', after.message


def gains_of_size(loop: Loop, name: str, value: float) -> list[float]:
    return [value] * len(loop.observer.get_parameters([name])[name])


# name, absurd value: every tunable has an upper bound (and a limit of 0 is no limit)
ABSURD = [('k_d', 1e300), ('lambda', 1e300), ('gamma', 1e300), ('saturation', 1e300),
          ('saturation', 0.0), ('output_timeout', 1e300), ('max_speed', 1e300)]


def test_absurd_gains_and_limits_are_refused_with_the_reason(loop):
    obs = loop.observer
    activated(loop)
    names = sorted({n for n, _ in ABSURD})
    old = obs.get_parameters(names)
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle):
        results = []
        for name, value in ABSURD:
            bad = gains_of_size(loop, name, value) if isinstance(old[name], list) else value
            results.append((name, obs.set_parameter(name, bad)))
        wait_tracking(obs, loop.vehicle, loop.procs)        # it goes on tracking
    for name, r in results:
        assert not r.successful and name in r.reason, (name, r)
    assert obs.get_parameters(names) == old
    assert limits_of(obs) == loop.limits


def test_use_sim_time_at_run_time_is_refused_and_the_wall_clock_kept(loop):
    obs = loop.observer
    activated(loop)
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle):
        refused = obs.set_parameter('use_sim_time', True)
        lasting(2.0)                # on sim time (no /clock) it would go silent now
        wait_tracking(obs, loop.vehicle, loop.procs)
    assert not refused.successful and refused.reason, refused
    assert obs.get_parameters(['use_sim_time'])['use_sim_time'] is False


CLEANUP = Transition.TRANSITION_CLEANUP
# from active: (id, label), answered success?, lifecycle after
ABUSE = [((ACTIVATE, ''), False, 'active'), ((CONFIGURE, ''), False, 'active'),
         ((CLEANUP, ''), False, 'active'), ((99, ''), False, 'active'),
         ((0, 'transition_success'), False, 'active'), ((0, 'launch'), False, 'active'),
         ((DEACTIVATE, ''), True, 'inactive'), ((DEACTIVATE, ''), False, 'inactive'),
         ((CLEANUP, ''), True, 'unconfigured'), ((CLEANUP, ''), False, 'unconfigured'),
         ((ACTIVATE, ''), False, 'unconfigured'), ((DEACTIVATE, ''), False, 'unconfigured'),
         ((0, 'configure'), True, 'inactive'), ((0, 'activate'), True, 'active')]


def test_every_invalid_lifecycle_request_is_answered_and_the_controller_lives_on(loop):
    obs = loop.observer
    activated(loop)
    estop = obs.node.create_publisher(Bool, 'estop', 10)
    try:
        with safe_run(obs, loop.limits, loop.procs, loop.vehicle):
            answers = []
            for (transition_id, label), _, _ in ABUSE:
                answers.append((obs.transition(transition_id, label), obs.lifecycle_state()))
            wait_tracking(obs, loop.vehicle, loop.procs)
            # an activation refused during an e-stop, then a deactivate: both answered
            estop.publish(Bool(data=True))
            obs.wait_state('ESTOP', loop.procs)
            during = (obs.transition(ACTIVATE), obs.transition(DEACTIVATE),
                      obs.lifecycle_state())
            estop.publish(Bool(data=False))
            released = released_when_clear(obs, loop.procs, 'once no true for 2 s')
            assert obs.transition(ACTIVATE)
            wait_tracking(obs, loop.vehicle, loop.procs)
    finally:
        obs.node.destroy_publisher(estop)
    assert answers == [(ok, state) for _, ok, state in ABUSE]
    assert during == (False, False, 'inactive')
    assert 'lifecycle activation' in released, released
    assert all(p.poll() is None for p in loop.procs.values())


def test_raising_the_envelope_while_active_is_refused_lowering_is_not(loop):
    obs = loop.observer
    activated(loop)
    limits = limits_of(obs)
    lowered = [x / 2 for x in obs.get_parameters(['saturation'])['saturation']]
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        refused = [(name, obs.set_parameter(name, value)) for name, value in (
            ('saturation', [1e6, 1e6, 1e6, 1e5]), ('saturation_preset', 'paper'),
            ('k_d', [1e5, 1e5, 1e5, 1e5]), ('lambda', [1e3, 1e3, 1e3, 1e3]))]
        wait_tracking(obs, loop.vehicle, loop.procs)             # it goes on tracking
        t_lowered = time.time()
        lower = obs.set_parameter('saturation', lowered)
        wait_tracking(obs, loop.vehicle, loop.procs)
        t_restored = time.time()
        restored = obs.set_parameter('saturation', list(limits_of_saturation(limits)))
        wait_tracking(obs, loop.vehicle, loop.procs)
    run = result()
    for name, r in refused:
        assert not r.successful and 'while active is refused' in r.reason, (name, r.reason)
    assert lower.successful and restored.successful, (lower.reason, restored.reason)
    low = (*lowered[:3], 0.0, 0.0, lowered[3])
    within_lowered = [c for c in run.commands if t_lowered + 0.5 < c.sent < t_restored]
    assert within_lowered and all(abs(v) <= lim * (1 + 1e-12) for c in within_lowered
                                  for v, lim in zip(c.values, low))
    assert limits_of(obs) == loop.limits


def limits_of_saturation(limits: tuple[float, ...]) -> tuple[float, ...]:
    """The saturation parameter of wrench-field limits (x, y, z, 0, 0, n)."""
    x, y, z, _, _, n = limits
    return x, y, z, n
