"""Fault injection on the controller's reference: absurd finite values in every field of
a reference window (pose, rotation, rates, accelerations; each separately) and a wrong
frame id, published by the test as the only reference source (the trajectory node not
running: two sources would be a conflict); the real trajectory node with absurd path
parameters; the first window absurd.

Each test asserts, over its whole run, the rules of safety_harness.check_run, plus
what the fault must do. One ROS domain for the module's controller and vehicle
(auv_common.testing.next_domain), the test's own (domain_id) for a fresh controller for
the first window.
"""
from __future__ import annotations

import time

import pytest
from safety_harness import (
    RecordingVehicle,
    ReferenceSource,
    Status,
    lasting,
    limits_of,
    loop_on,
    running,
    safe_run,
    wait_tracking,
)

from auv_common.testing import next_domain

pytestmark = pytest.mark.dds

BOUNDS = ('max_speed', 'max_yaw_rate', 'max_acceleration', 'max_distance',
          'max_yaw_acceleration')


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    with loop_on(tmp_path_factory.mktemp('safety-reference'), next_domain(), trajectory=False,
                 bounds=BOUNDS) as loop:
        yield loop


@pytest.fixture
def reference(loop):
    """The test's reference source, tracked (ACTIVE) when the test starts."""
    source = ReferenceSource(loop.observer)
    try:
        wait_tracking(loop.observer, loop.vehicle, loop.procs)
        yield source
    finally:
        source.close()


def field_edit(name: str, index: int, value: float):
    def edit(point: dict[str, tuple[float, ...]]) -> None:
        values = list(point[name])
        values[index] = value
        point[name] = tuple(values)
    return edit


def reference_rejections(status: Status, reasons: tuple[str, ...]) -> int:
    return sum(status.count(f'rejected_{r}') for r in reasons)


VALUE_REASONS = ('reference_bounds', 'reference_invalid')
# (point field, component, its absurd value from the controller's bounds, reasons it may
# be counted under)
REFERENCE_FAULTS = [
    ('translation', 0, lambda b: 10.0 * b['max_distance'], VALUE_REASONS),
    ('translation', 2, lambda b: -1e300, VALUE_REASONS),
    ('rotation', 2, lambda b: 1e6, VALUE_REASONS),
    ('linear_velocity', 0, lambda b: 10.0 * b['max_speed'], VALUE_REASONS),
    ('linear_velocity', 1, lambda b: 1e300, VALUE_REASONS),
    ('angular_velocity', 2, lambda b: 10.0 * b['max_yaw_rate'], VALUE_REASONS),
    ('linear_acceleration', 0, lambda b: 10.0 * b['max_acceleration'], VALUE_REASONS),
    ('linear_acceleration', 2, lambda b: -1e300, VALUE_REASONS),
    ('angular_acceleration', 2, lambda b: 10.0 * b['max_yaw_acceleration'], VALUE_REASONS),
    ('angular_velocity', 0, lambda b: 10.0 * b['max_yaw_rate'], VALUE_REASONS),
]


@pytest.mark.parametrize('name, index, value, reasons', REFERENCE_FAULTS,
                         ids=[f'{n}.{"xyzw"[i]}' for n, i, _, _ in REFERENCE_FAULTS])
def test_absurd_reference_field_is_rejected_and_the_output_stays_safe(loop, reference, name,
                                                                      index, value, reasons):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle):
        before = obs.statuses()[-1]
        reference.edit = field_edit(name, index, value(loop.bounds))
        t_fault = time.time()
        stale = obs.wait_state('STALE', loop.procs, since=t_fault)
        reference.edit = None
        wait_tracking(obs, loop.vehicle, loop.procs)
    assert reference_rejections(stale, reasons) > reference_rejections(before, reasons), \
        stale.values
    assert 'reference' in stale.reason, stale.reason


def test_reference_in_a_frame_not_accepted_is_rejected(loop, reference):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle):
        before = obs.statuses()[-1]
        reference.frame_id = 'map'
        stale = obs.wait_state('STALE', loop.procs)
        reference.frame_id = 'odom_ned'
        wait_tracking(obs, loop.vehicle, loop.procs)
    assert stale.count('rejected_reference_frame') > before.count('rejected_reference_frame')
    assert 'reference' in stale.reason, stale.reason


def test_second_reference_source_is_a_conflict_until_it_goes(loop, reference):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        before = obs.statuses()[-1]
        other = ReferenceSource(obs)
        try:
            conflict = obs.wait_state('CONFLICT', loop.procs)
            lasting(1.0)            # two sources: check_run's rules hold over it
        finally:
            other.close()
        gone = time.time()
        wait_tracking(obs, loop.vehicle, loop.procs, since=gone)
    run = result()
    assert conflict.values.get('reference_publishers') == '2', conflict.values
    assert conflict.count('source_conflicts') > before.count('source_conflicts')
    assert 'reference' in conflict.reason, conflict.reason
    assert run.statuses[-1].values.get('reference_publishers') == '1'


@pytest.mark.parametrize('path', [
    {'radius': 1e4, 'angular_rate': 10.0},                        # 1e5 m/s, 1e6 m/s^2
    {'scenario': 'paper-spiral', 'descent_rate': 100.0},           # 100 m/s down
], ids=['circle', 'spiral'])
def test_trajectory_node_with_absurd_path_gives_the_safe_output(loop, path):
    obs = loop.observer
    speed = max(abs(path.get('radius', 10.0) * path.get('angular_rate', 0.01)),
                abs(path.get('descent_rate', 0.0)))
    assert speed > loop.bounds['max_speed'], 'the path is not absurd for this controller'
    with safe_run(obs, loop.limits, loop.procs) as result:
        before = obs.statuses()[-1]
        loop.nodes.start('trajectory', path)
        t_start = time.time()
        rejected = obs.wait_status(
            lambda s: s.count('rejected_reference_bounds') > before.count(
                'rejected_reference_bounds'), 'the absurd reference rejected', loop.procs)
        stale = obs.wait_state('STALE', loop.procs, since=rejected.sent)
        lasting(1.0)                # the absurd path goes on: no law command (below)
        loop.nodes.stop('trajectory')
        t_stop = time.time()
        source = ReferenceSource(obs)
        try:
            wait_tracking(obs, loop.vehicle, loop.procs)
        finally:
            source.close()
    run = result()
    moving = [c for c in run.nonzero() if stale.sent <= c.sent <= t_stop]
    assert not moving, moving[:3]
    assert all(s.state != 'ACTIVE' for s in run.statuses if t_start + 1.0 < s.sent <= t_stop)
    assert 'reference' in stale.reason, stale.reason


def test_first_reference_window_absurd_is_rejected_then_tracking_starts(tmp_path, domain_id):
    edit = field_edit('linear_velocity', 0, 1e12)
    with running(tmp_path, domain_id) as (nodes, obs):
        vehicle = RecordingVehicle(domain_id)
        source = ReferenceSource(obs, edit=edit)
        try:
            nodes.start('controller')
            limits = limits_of(obs)
            start = obs.wait_first_command(nodes.procs).sent
            with safe_run(obs, limits, nodes.procs, vehicle, since=start) as result:
                obs.wait_status(lambda s: sum(s.rejected('reference').values()) >= 2,
                                'the first windows rejected', nodes.procs)
                source.edit = None
                t_clean = time.time()
                wait_tracking(obs, vehicle, nodes.procs)
            run = result()
        finally:
            source.close()
            vehicle.close()
    assert run.nonzero() and run.nonzero()[0].sent > t_clean
