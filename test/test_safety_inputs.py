"""Fault injection on the controller's odometry: the real controller and trajectory
processes on the wall clock beside the vehicle emulator, faults injected by the vehicle.

Absurd finite values in every field of odometry (each separately, sustained and as one
glitch), the first sample absurd, clock skew ahead and behind, a second odometry source,
a stalled vehicle, a best-effort publisher. Each test asserts, over its whole run, the
rules of safety_harness.check_run (every wrench finite and within the controller's
limits, no gap in cmd_wrench longer than 0.6 s, state and reason on /diagnostics, no
wrench answering a bad sample), plus what the fault must do. One ROS domain for the
module's controller (auv_common.testing.next_domain), the test's own (domain_id) for a
fresh controller per first-sample case.
"""
from __future__ import annotations

import time
from typing import Callable

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from process_waits import wait_until
from safety_harness import (
    WAIT_S,
    Observer,
    RecordingVehicle,
    Status,
    assert_safe_output,
    lasting,
    limits_of,
    loop_on,
    running,
    safe_run,
    wait_tracking,
)
from vehicle_emulator import VehicleState

from auv_adaptive_control.supervisor import WARN_WINDOW_S
from auv_common.testing import next_domain

pytestmark = pytest.mark.dds

BOUNDS = ('max_speed', 'max_yaw_rate', 'max_distance', 'max_position_jump')


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    with loop_on(tmp_path_factory.mktemp('safety-inputs'), next_domain(), vehicle=False,
                 bounds=BOUNDS) as loop:
        yield loop


@pytest.fixture
def vehicles(loop):
    """Vehicles on the loop's domain, made by the test, closed after it."""
    made: list[RecordingVehicle] = []

    def make(**kwargs) -> RecordingVehicle:
        made.append(RecordingVehicle(loop.domain, **kwargs))
        return made[-1]
    try:
        yield make
    finally:
        for v in made:
            v.close()


@pytest.fixture
def vehicle(loop, vehicles):
    """A reliable vehicle the controller tracks (ACTIVE) when the test starts."""
    v = vehicles()
    wait_tracking(loop.observer, v, loop.procs)
    return v


def setter(path: str, value: float) -> Callable[[Odometry], None]:
    """A fault that sets the field ``path`` of each odometry message to ``value``."""
    *parents, leaf = path.split('.')

    def edit(msg: Odometry) -> None:
        obj = msg
        for name in parents:
            obj = getattr(obj, name)
        setattr(obj, leaf, value)
    return edit


def rejections(status: Status, reasons: tuple[str, ...]) -> int:
    return sum(status.count(f'rejected_{r}') for r in reasons)


def latest(observer: Observer) -> Status:
    statuses = observer.statuses()
    assert statuses, 'no /diagnostics status yet'
    return statuses[-1]


POSITION, ORIENTATION = 'pose.pose.position', 'pose.pose.orientation'
LINEAR, ANGULAR = 'twist.twist.linear', 'twist.twist.angular'
POSE_REASONS = ('odom_bounds', 'odom_jump', 'odom_invalid')
# (field, its absurd value from the controller's bounds, reasons it may be counted under,
# the state it gives: STALE when the samples are refused, NAVIGATION when the odometry
# is held as one that jumped; test_safety_navigation.py has the navigation faults)
ODOM_FAULTS = [
    pytest.param(f'{POSITION}.x', lambda b: 10.0 * b['max_distance'], POSE_REASONS, 'STALE',
                 id='position.x'),
    pytest.param(f'{POSITION}.y', lambda b: -1e300, POSE_REASONS, 'STALE', id='position.y'),
    pytest.param(f'{POSITION}.z', lambda b: 10.0 * b['max_distance'], POSE_REASONS, 'STALE',
                 id='position.z'),
    # a jump that stays: held as NAVIGATION however long it lasts
    pytest.param(f'{POSITION}.x', lambda b: 1000.0 * b['max_position_jump'], POSE_REASONS,
                 'NAVIGATION', id='position.x-jump'),
    pytest.param(f'{ORIENTATION}.z', lambda b: 1e6, POSE_REASONS, 'STALE', id='orientation.z'),
    pytest.param(f'{ORIENTATION}.w', lambda b: -1e300, POSE_REASONS, 'STALE', id='orientation.w'),
    pytest.param(f'{LINEAR}.x', lambda b: 10.0 * b['max_speed'], ('odom_bounds',), 'STALE',
                 id='linear.x'),
    pytest.param(f'{LINEAR}.y', lambda b: -1e300, ('odom_bounds',), 'STALE', id='linear.y'),
    pytest.param(f'{LINEAR}.z', lambda b: 10.0 * b['max_speed'], ('odom_bounds',), 'STALE',
                 id='linear.z'),
    pytest.param(f'{ANGULAR}.z', lambda b: 10.0 * b['max_yaw_rate'], ('odom_bounds',), 'STALE',
                 id='angular.z'),
    pytest.param(f'{ANGULAR}.x', lambda b: 10.0 * b['max_yaw_rate'], ('odom_bounds',), 'STALE',
                 id='angular.x'),
]


@pytest.mark.parametrize('path, value, reasons, state', ODOM_FAULTS)
def test_absurd_odometry_field_is_rejected_and_the_output_stays_safe(loop, vehicle, path,
                                                                     value, reasons, state):
    obs, absurd = loop.observer, value(loop.bounds)
    with safe_run(obs, loop.limits, loop.procs, vehicle):
        before = latest(obs)
        vehicle.set_fault(setter(path, absurd))
        t_fault = time.time()
        refused = obs.wait_state(state, loop.procs, since=t_fault)     # sustained
        vehicle.set_fault(None)
        wait_tracking(obs, vehicle, loop.procs)
    assert rejections(refused, reasons) > rejections(before, reasons), refused.values
    assert 'odom' in refused.reason, refused.reason


def test_one_absurd_sample_is_rejected_and_the_next_is_answered(loop, vehicle):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, vehicle) as result:
        before = latest(obs)
        vehicle.set_fault(setter(f'{LINEAR}.x', 1e6), count=1)
        wait_tracking(obs, vehicle, loop.procs)
        wait_until(lambda: vehicle.bad_stamps, WAIT_S, 'the absurd sample sent', loop.procs)
        t_glitch = min(vehicle.bad_stamps) / 1e9
        # the statuses until well after the warning's window
        obs.wait_status(lambda s: True, 'a status after the warning window', loop.procs,
                        since=t_glitch + WARN_WINDOW_S + 0.5)
    run = result()
    rejected = [sum(s.rejected('odom').values()) for s in run.statuses]
    first = sum(before.rejected('odom').values())
    assert rejected[-1] == first + 1, (before.values, run.statuses[-1].values)
    assert all(s.values.get('estimates_in_bounds') == 'true' for s in run.statuses)
    # every ACTIVE status that counts it while it is recent says WARN (at 1 Hz one may
    # fall in the window or not: test_controller_inputs checks the rule on sim time)
    recent = [s for s, n in zip(run.statuses, rejected) if n > first and s.state == 'ACTIVE'
              and s.sent - t_glitch <= WARN_WINDOW_S - 0.1]
    assert all(s.level == DiagnosticStatus.WARN for s in recent), [s.message for s in recent]


@pytest.mark.parametrize('offset_s, states, reasons', [
    (2.0, ('STALE',), ('odom_future',)),
    (-2.0, ('STALE', 'CONFLICT'), ('odom_stale', 'odom_out_of_order')),
], ids=['ahead', 'behind'])
def test_clock_skew_is_rejected_and_tracking_resumes(loop, vehicle, offset_s, states, reasons):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs):
        before = latest(obs)
        vehicle.stamp_offset_s = offset_s
        bad = obs.wait_status(lambda s: s.state in states, f'{states} on skew {offset_s} s',
                              loop.procs)
        vehicle.stamp_offset_s = 0.0
        wait_tracking(obs, vehicle, loop.procs)
    assert (rejections(bad, reasons) > rejections(before, reasons)
            or bad.count('source_conflicts') > before.count('source_conflicts')), bad.values
    # every wrench of the skewed time was zero or answered a sample on the right clock
    skewed = [c for c in obs.commands(bad.sent) if not c.is_zero
              and abs(c.stamp_ns / 1e9 - c.sent) > abs(offset_s) / 2]
    assert not skewed, skewed[:3]


def test_second_odometry_source_is_a_conflict_until_it_goes(loop, vehicle, vehicles):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, vehicle) as result:
        before = latest(obs)
        other = vehicles(node_name='vehicle_two',
                         initial=VehicleState(eta=[5.0, 15.0, 12.0, 0.0]))
        conflict = obs.wait_state('CONFLICT', loop.procs)
        lasting(1.0)                # both publish: no command answers the other (below)
        other.close()
        t_gone = time.time()
        wait_tracking(obs, vehicle, loop.procs, since=t_gone)
    run = result()
    assert conflict.values.get('odom_publishers') == '2', conflict.values
    assert conflict.count('source_conflicts') > before.count('source_conflicts')
    assert 'odom' in conflict.reason or 'source' in conflict.reason, conflict.reason
    answered_other = [c for c in run.nonzero() if c.stamp_ns in other.sent_stamps]
    assert not answered_other, answered_other[:3]
    assert run.statuses[-1].values.get('odom_publishers') == '1'


def test_a_source_that_joins_while_the_first_is_stalled_is_never_blended(loop, vehicle,
                                                                         vehicles):
    """The vehicle stalls (its publisher stays in the graph), a second one starts half a
    metre away; when the first resumes, two live sources: a conflict, never commands
    answering both."""
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs) as result:
        vehicle.paused = True
        obs.wait_state('STALE', loop.procs)
        other = vehicles(node_name='vehicle_two',
                         initial=VehicleState(eta=[0.5, 10.0, 10.0, 1.0]))
        obs.wait_status(lambda s: s.values.get('odom_publishers') == '2',
                        'the second publisher in the graph', loop.procs)
        t_both = time.time()
        vehicle.paused = False
        conflict = obs.wait_state('CONFLICT', loop.procs, since=t_both)
        lasting(1.0)                # both live: never commands answering both (below)
        other.close()
        t_gone = time.time()
        wait_tracking(obs, vehicle, loop.procs, since=t_gone)
    both = [c for c in result().nonzero() if t_both < c.sent < t_gone]
    first = [c for c in both if c.stamp_ns in vehicle.sent_stamps]
    second = [c for c in both if c.stamp_ns in other.sent_stamps]
    assert not (first and second), (f'{len(first)} wrenches answered the first vehicle and '
                                    f'{len(second)} the second while both published')
    assert conflict.values.get('odom_publishers') == '2', conflict.values


def test_stamps_jumping_back_are_a_conflict_and_never_answered(loop, vehicle):
    """Every other message 0.3 s in the past (fresh, but behind the one before): two
    clocks in one stream, as a second source on the same publisher would give."""
    obs = loop.observer
    flip: list[bool] = []

    def lagging(msg: Odometry) -> bool:
        flip.append(not flip[-1] if flip else True)
        if flip[-1]:
            t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec - 300_000_000
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
        return flip[-1]
    with safe_run(obs, loop.limits, loop.procs, vehicle):
        before = latest(obs)
        vehicle.set_fault(lagging)
        conflict = obs.wait_state('CONFLICT', loop.procs)
        lasting(1.0)                # two clocks in one stream: check_run's rules hold
        vehicle.set_fault(None)
        wait_tracking(obs, vehicle, loop.procs)
    assert conflict.count('source_conflicts') > before.count('source_conflicts')
    assert 'odom' in conflict.reason, conflict.reason


def test_stalled_vehicle_gives_the_safe_output_then_tracking_resumes(loop, vehicle):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, vehicle) as result:
        vehicle.paused = True
        stale = obs.wait_state('STALE', loop.procs)
        lasting(1.5)                # stalled: the safe output throughout (below)
        t_resume = time.time()
        vehicle.paused = False
        wait_tracking(obs, vehicle, loop.procs)
    assert_safe_output(result(), stale.sent, t_resume)
    assert 'odom' in stale.reason, stale.reason


def test_best_effort_odometry_is_tracked(loop, vehicles):
    obs = loop.observer
    vehicle = vehicles(reliability='best_effort', depth=5)     # the sensor-data profile
    wait_tracking(obs, vehicle, loop.procs)
    with safe_run(obs, loop.limits, loop.procs, vehicle) as result:
        lasting(2.0)                # best effort: most samples answered over the run
    run = result()
    assert 'ACTIVE' in run.states(), run.states()
    sent = {s for s in vehicle.sent_stamps if run.since * 1e9 <= s <= run.until * 1e9}
    answered = {c.stamp_ns for c in run.nonzero()} & sent
    assert len(answered) >= 0.5 * len(sent), (len(answered), len(sent))


# --- the first sample absurd: a fresh controller for each case ---------------------------
@pytest.mark.parametrize('path, value', [(f'{POSITION}.x', 1e12), (f'{LINEAR}.x', 1e12),
                                         (f'{ANGULAR}.z', -1e12)],
                         ids=['position', 'linear', 'angular'])
def test_first_odometry_sample_absurd_is_rejected_then_tracking_starts(tmp_path, domain_id,
                                                                       path, value):
    with running(tmp_path, domain_id) as (nodes, obs):
        vehicle = RecordingVehicle(domain_id, fault=setter(path, value))
        try:
            nodes.start('controller')
            nodes.start('trajectory')
            limits = limits_of(obs)
            start = obs.wait_first_command(nodes.procs).sent
            with safe_run(obs, limits, nodes.procs, vehicle, since=start) as result:
                rejected = obs.wait_status(lambda s: sum(s.rejected('odom').values()) >= 3,
                                           'the first samples rejected', nodes.procs)
                vehicle.set_fault(None)
                wait_tracking(obs, vehicle, nodes.procs)
            run = result()
        finally:
            vehicle.close()
    assert rejected.state in ('WAITING', 'STALE'), rejected.message
    first = run.nonzero()[0]
    assert first.stamp_ns in vehicle.good_stamps()
