"""The safety supervisor (pure): every state with its reason, the precedence, the output
watchdog, hold, and source tracking (the e-stop latch: test_estop.py)."""
import itertools

import pytest

from auv_adaptive_control.supervisor import (
    ACTIVE,
    CONFLICT,
    ESTOP,
    FAULT,
    INACTIVE,
    NAVIGATION,
    PRECEDENCE,
    STALE,
    WAITING,
    Supervisor,
)


def running(now: float = 0.0) -> Supervisor:
    sup = Supervisor(output_timeout=0.3, input_timeout=0.5, lifecycle='active')
    sup.accepted('odometry', now)
    sup.accepted('reference', now)
    sup.commanded(now)
    return sup


def test_lifecycle_not_active_is_inactive_with_the_lifecycle_state():
    sup = Supervisor(output_timeout=0.3, input_timeout=0.5)
    assert sup.decide(0.0) == (INACTIVE, 'lifecycle unconfigured')
    sup.lifecycle = 'inactive'
    assert sup.decide(0.0) == (INACTIVE, 'lifecycle inactive')


def test_waiting_says_what_is_missing_then_active_with_the_first_command():
    sup = Supervisor(output_timeout=0.3, input_timeout=0.5, lifecycle='active')
    state, reason = sup.decide(0.0)
    assert state == WAITING and 'no odometry' in reason and 'no reference' in reason
    sup.accepted('odometry', 0.0)
    sup.reject('odom_future', 0.0)
    state, reason = sup.decide(0.1)
    assert state == WAITING and 'no reference' in reason and 'odom_future' in reason
    sup.commanded(0.1)
    assert sup.decide(0.2) == (ACTIVE, 'commanding')


def test_output_watchdog_names_the_rejections_since_the_last_command():
    sup = running()
    for _ in range(14):
        sup.reject('odom_future', 0.1)
    assert sup.decide(0.3)[0] == ACTIVE                    # not yet: 0.3 s is the limit
    state, reason = sup.decide(0.31)
    assert state == STALE
    assert reason.startswith('no command for 0.31 s') and '14 samples rejected (odom_future)' \
        in reason
    sup.commanded(0.32)                                    # a command: ACTIVE again
    assert sup.decide(0.33)[0] == ACTIVE


def test_stale_names_the_input_that_stopped():
    sup = running()
    sup.accepted('odometry', 0.5)
    state, reason = sup.decide(0.6)
    assert state == STALE and 'no reference accepted for 0.60 s' in reason
    assert 'odometry' not in reason


def test_fault_holds_until_restart():
    sup = running()
    sup.set_fault('the estimate overflowed')
    sup.set_fault('a later one')                            # the first reason is kept
    assert sup.decide(0.1) == (FAULT, 'the estimate overflowed')
    sup.commanded(0.2)
    assert sup.decide(0.2)[0] == FAULT
    sup.restart()
    assert sup.decide(0.3)[0] == WAITING


def test_second_publisher_is_a_conflict_until_one_remains():
    sup = running()
    assert sup.set_publishers('odometry', 1) is False
    assert sup.set_publishers('odometry', 2) is True
    assert sup.set_publishers('odometry', 2) is False       # counted once
    state, reason = sup.decide(0.1)
    assert state == CONFLICT and reason.startswith('2 odometry publishers')
    sup.set_publishers('odometry', 1)
    assert sup.decide(0.1)[0] == ACTIVE
    assert sup.source_conflicts == 1


def test_two_publishers_from_the_start_are_a_conflict():
    sup = Supervisor(output_timeout=0.3, input_timeout=0.5, lifecycle='active')
    sup.set_publishers('odometry', 2)
    sup.accepted('odometry', 0.0)                           # the first sample: no baseline
    sup.accepted('reference', 0.0)
    sup.commanded(0.0)
    state, reason = sup.decide(0.1)
    assert state == CONFLICT and reason.startswith('2 odometry publishers')


def test_two_publishers_are_a_conflict_even_after_an_outage():
    """A second vehicle that joined while the first was stalled, or a killed driver still
    listed beside its restarted one: the controller cannot tell them apart, so it drives
    neither until one publisher remains."""
    sup = running()
    sup.set_publishers('odometry', 1)
    assert sup.set_publishers('odometry', 2) is True
    assert sup.decide(0.1)[0] == CONFLICT
    sup.accepted('odometry', 5.0)                           # the input resumes after an outage
    sup.accepted('reference', 5.0)
    sup.commanded(5.0)
    state, reason = sup.decide(5.1)
    assert state == CONFLICT and 'lease' in reason
    sup.set_publishers('odometry', 1)                       # one left (a lease expired)
    assert sup.decide(5.1)[0] == ACTIVE
    assert sup.source_conflicts == 1


def test_stamp_regression_is_a_conflict_for_input_timeout():
    sup = running()
    sup.stamp_regression('odometry', '10.000 s', 0.1)
    state, reason = sup.decide(0.2)
    assert state == CONFLICT and 'odometry stamps went back (10.000 s)' in reason
    sup.commanded(0.55)
    assert sup.decide(0.61)[0] == ACTIVE and sup.source_conflicts == 1


def test_navigation_holds_with_its_reason_until_cleared():
    sup = running()
    sup.navigation = 'odometry not followed: roll 3.14 rad beyond max_roll_pitch 0.5'
    assert sup.decide(0.1) == (NAVIGATION, sup.navigation)
    sup.commanded(0.2)                      # nothing the node commands ends it: only admission
    assert sup.decide(0.2)[0] == NAVIGATION
    sup.navigation = None
    assert sup.decide(0.2) == (ACTIVE, 'commanding')


def _apply(sup: Supervisor, condition: str) -> None:
    if condition == ESTOP:
        sup.estop.message('estop', True, 0.0)
    elif condition == FAULT:
        sup.set_fault('overflow')
    elif condition == INACTIVE:
        sup.lifecycle = 'inactive'
    elif condition == CONFLICT:
        sup.set_publishers('reference', 2)
    elif condition == NAVIGATION:
        sup.navigation = 'odometry not followed: position 20 m from where its velocity puts it'
    elif condition == STALE:
        sup.last_command = -1.0
    elif condition == WAITING:
        sup.last_command = None


@pytest.mark.parametrize('conditions', [c for n in range(1, 4) for c in
                                        itertools.combinations(PRECEDENCE[:-1], n)])
def test_precedence_when_several_apply(conditions):
    sup = running()
    for c in conditions:
        _apply(sup, c)
    expected = next(s for s in PRECEDENCE if s in conditions)
    if expected == STALE and WAITING in conditions:
        expected = WAITING                   # no command yet: nothing to be stale
    assert sup.decide(0.0)[0] == expected


def test_estop_has_the_highest_precedence_and_release_goes_to_what_inputs_say():
    sup = running()
    sup.lifecycle = 'inactive'
    sup.estop.message('estop', True, 0.0)
    assert sup.decide(0.1)[0] == ESTOP
    sup.estop.message('estop', False, 0.1)
    assert sup.estop.release(2.5)[0]
    assert sup.decide(2.5)[0] == INACTIVE


def test_inactive_says_why_the_node_deactivated_itself():
    sup = running()
    sup.lifecycle, sup.lifecycle_note = 'inactive', 'deactivated by the e-stop'
    assert sup.decide(0.0) == (INACTIVE, 'lifecycle inactive: deactivated by the e-stop')


def test_hold_lasts_hold_timeout_after_the_last_command_only():
    sup = running(now=10.0)
    assert sup.holds(10.4, hold_timeout=0.5) and not sup.holds(10.51, hold_timeout=0.5)
    assert not Supervisor(0.3, 0.5).holds(0.0, hold_timeout=0.5)       # nothing to hold
