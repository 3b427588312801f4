"""Fault injection on what the controller takes as the vehicle's navigation, and on the
frames and continuity of its reference, over DDS: the real controller process on the
wall clock beside the vehicle emulator, faults injected by the emulator's tamper hook
(the only odometry source) and by the test's own reference source (the only one).

- navigation that jumps in position (20 m) or heading (1 rad, pi), creeps (0.3 m per
  sample with a velocity of zero) or chatters (0.5 m either side): held at zero with an
  ERROR saying so, no command above 30 % of the saturation while it lasts, control again
  once it is back; a jump that stays, followed once the operator accepts it;
- an inverted vehicle, a pitch of 100 degrees, a roll beyond max_roll_pitch: the same;
- a reference and odometry in REP-103 ENU (frame ``odom``): followed as in NED, the
  vehicle kept where it is told (it saturated every axis and rose through the surface
  when the reference was read as NED);
- references with roll in their rotations, and windows jumping 2 m from one to the
  next: refused and counted, nothing chased.
Each test asserts, over its whole run, the rules of safety_harness.check_run (every
wrench finite and within the limits, no gap longer than 0.6 s, state and reason on
/diagnostics, no wrench answering a sample the fault edited). One ROS domain for the
module's controller and vehicle (auv_common.testing.next_domain), the test's own
(domain_id) for a fresh one per frame convention.
"""
from __future__ import annotations

import itertools
import math
import time
from typing import Callable

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from process_waits import wait_until
from safety_harness import (
    START_POSE,
    WAIT_S,
    Observer,
    RecordingVehicle,
    ReferenceSource,
    Run,
    Status,
    lasting,
    limits_of,
    loop_on,
    running,
    safe_run,
    wait_tracking,
    within,
)

from auv_common.core.frames import euler_to_quaternion
from auv_common.testing import next_domain

pytestmark = pytest.mark.dds

SHARE = 0.3             # of the saturation: no command above it while a fault lasts
FAULT_S = 2.0           # how long each fault lasts
BOUNDS = ('max_roll_pitch',)


@pytest.fixture(scope='module')
def loop(tmp_path_factory):
    with loop_on(tmp_path_factory.mktemp('safety-navigation'), next_domain(), trajectory=False,
                 bounds=BOUNDS) as loop:
        yield loop


@pytest.fixture
def reference(loop):
    """The test's reference source, tracked (ACTIVE) and the vehicle settled on it when
    the test starts (what a test asserts of its commands is not the recovery from the
    test before)."""
    source = ReferenceSource(loop.observer)
    try:
        wait_tracking(loop.observer, loop.vehicle, loop.procs)
        wait_settled(loop.observer, loop.limits, loop.procs)
        yield source
    finally:
        source.close()


def wait_settled(observer: Observer, limits, procs, span: float = 1.0) -> None:
    """Until the commands of the last ``span`` seconds are all within half of SHARE."""
    quiet = tuple(0.5 * SHARE * x for x in limits)

    def settled() -> bool:
        recent = observer.commands(since=time.time() - span)
        return len(recent) >= 10 and all(within(c, quiet) for c in recent)
    wait_until(settled, WAIT_S, 'the vehicle settled on its reference', procs)


def latest(observer: Observer) -> Status:
    statuses = observer.statuses()
    assert statuses, 'no /diagnostics status yet'
    return statuses[-1]


def assert_small_while(run: Run, since: float, until: float, limits) -> None:
    """Every command sent from ``since`` to ``until`` within SHARE of the limits, and
    some sent (silence fails)."""
    during = [c for c in run.commands if since <= c.sent <= until]
    assert during, 'no cmd_wrench while the fault lasted'
    small = tuple(SHARE * x for x in limits)
    big = [c for c in during if not within(c, small)]
    assert not big, (f'{len(big)} of {len(during)} commands above {SHARE:.0%} of the '
                     f'saturation while the fault lasted: {big[:3]}')


# --- faults of the odometry (each a factory: a fresh state per test) -----------------
def yaw_of(msg: Odometry) -> float:
    q = msg.pose.pose.orientation          # the emulator's: yaw only, NED/FRD
    return 2.0 * math.atan2(q.z, q.w)


def set_attitude(msg: Odometry, roll: float, pitch: float, yaw: float) -> None:
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = euler_to_quaternion(roll, pitch, yaw)


def shift(dx: float) -> Callable[[], Callable[[Odometry], None]]:
    def make():
        def edit(msg: Odometry) -> None:
            msg.pose.pose.position.x += dx
        return edit
    return make


def turn(angle: float):
    def make():
        def edit(msg: Odometry) -> None:
            set_attitude(msg, 0.0, 0.0, yaw_of(msg) + angle)
        return edit
    return make


def creep(per_sample: float):
    """The position moving on by ``per_sample`` each message; the velocity as it was."""
    def make():
        steps = itertools.count(1)

        def edit(msg: Odometry) -> None:
            msg.pose.pose.position.x += per_sample * next(steps)
        return edit
    return make


def chatter(amplitude: float):
    """The position flipping ``amplitude`` either side of the true one each message."""
    def make():
        steps = itertools.count()

        def edit(msg: Odometry) -> None:
            msg.pose.pose.position.y += amplitude if next(steps) % 2 else -amplitude
        return edit
    return make


def tilt(roll: float, pitch: float):
    def make():
        def edit(msg: Odometry) -> None:
            set_attitude(msg, roll, pitch, yaw_of(msg))
        return edit
    return make


JUMP, ATTITUDE = 'odom_jump', 'odom_attitude'
# (the fault, words of the reason, the rejection it is counted as)
ODOMETRY_FAULTS = [
    pytest.param(shift(20.0), 'position stepped 20', JUMP, id='position-20m'),
    pytest.param(turn(1.0), 'heading stepped', JUMP, id='heading-1rad'),
    pytest.param(turn(math.pi), 'heading stepped', JUMP, id='heading-pi'),
    pytest.param(creep(0.3), 'position stepped', JUMP, id='creep-0.3m-per-sample'),
    pytest.param(chatter(0.5), 'position stepped', JUMP, id='chatter-0.5m'),
    pytest.param(tilt(math.pi, 0.0), '(inverted)', ATTITUDE, id='inverted'),
    pytest.param(tilt(0.0, math.radians(100.0)), 'max_roll_pitch', ATTITUDE,
                 id='pitch-100deg'),
    pytest.param(tilt(0.8, 0.0), 'roll 0.8 rad', ATTITUDE, id='roll-0.8rad'),
]


@pytest.mark.parametrize('fault, words, kind', ODOMETRY_FAULTS)
def test_navigation_that_cannot_be_followed_is_held_at_zero_then_followed_again(
        loop, reference, fault, words, kind):
    obs, vehicle = loop.observer, loop.vehicle
    assert loop.bounds['max_roll_pitch'] < 0.8, loop.bounds
    with safe_run(obs, loop.limits, loop.procs, vehicle) as result:
        before = latest(obs)
        t_on = time.time()
        vehicle.set_fault(fault())
        held = obs.wait_state('NAVIGATION', loop.procs, since=t_on)
        lasting(FAULT_S)            # the fault lasts: small commands only (below)
        t_off = time.time()
        vehicle.set_fault(None)
        wait_tracking(obs, vehicle, loop.procs, since=t_off)
    run = result()
    assert_small_while(run, t_on, t_off, loop.limits)
    assert held.level == DiagnosticStatus.ERROR and words in held.reason, held.message
    assert 'odometry not followed' in held.message
    meanwhile = [s for s in run.statuses if held.sent <= s.sent <= t_off]
    assert {s.state for s in meanwhile} == {'NAVIGATION'}, [s.message for s in meanwhile]
    assert held.count(f'rejected_{kind}') > before.count(f'rejected_{kind}'), held.values


def test_a_jump_that_stays_is_followed_once_the_operator_accepts_it(loop, reference):
    """The navigation moves 1.5 m and stays there (a filter correcting itself, say): held
    at zero however long, until ``~/accept_navigation``; then followed. When it moves
    back, held again until accepted again."""
    obs, vehicle = loop.observer, loop.vehicle
    with safe_run(obs, loop.limits, loop.procs) as result:
        t_on = time.time()
        vehicle.set_fault(shift(1.5)())
        held = obs.wait_state('NAVIGATION', loop.procs, since=t_on)
        lasting(FAULT_S)            # held however long: small commands only (below)
        t_accept = time.time()
        answer = obs.accept_navigation()
        obs.wait_state('ACTIVE', loop.procs, since=t_accept)
        t_back = time.time()
        vehicle.set_fault(None)
        again = obs.wait_state('NAVIGATION', loop.procs, since=t_back)
        t_accept_again = time.time()
        assert obs.accept_navigation().success
        wait_tracking(obs, vehicle, loop.procs, since=t_accept_again)
    run = result()
    assert_small_while(run, t_on, t_accept, loop.limits)
    assert {s.state for s in run.statuses if held.sent <= s.sent <= t_accept} == {'NAVIGATION'}
    assert answer.success and answer.message.startswith('accepted'), answer.message
    assert 'position stepped 1.5 m' in answer.message, answer.message
    followed = [c for c in run.nonzero() if t_accept <= c.sent <= t_back
                and c.stamp_ns in vehicle.bad_stamps]
    assert followed, 'the accepted navigation was not followed'
    assert again.level == DiagnosticStatus.ERROR and 'stepped' in again.reason


# --- the reference -------------------------------------------------------------------
def roll_in_rotation(roll: float):
    def edit(point: dict[str, tuple[float, ...]]) -> None:
        x, y, z, w = point['rotation']
        point['rotation'] = euler_to_quaternion(roll, 0.0, 2.0 * math.atan2(z, w))
    return edit


def every_other_window_off(dx: float, points: int = 31):
    """Every other window of the source ``dx`` along x: a path jumping between windows."""
    calls = itertools.count()

    def edit(point: dict[str, tuple[float, ...]]) -> None:
        if (next(calls) // points) % 2:
            x, y, z = point['translation']
            point['translation'] = (x + dx, y, z)
    return edit


def test_a_reference_with_roll_in_its_rotation_is_refused(loop, reference):
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        before = latest(obs)
        t_on = time.time()
        reference.edit = roll_in_rotation(0.8)
        stale = obs.wait_state('STALE', loop.procs, since=t_on)
        lasting(1.0)                # refused windows: small commands only (below)
        t_off = time.time()
        reference.edit = None
        wait_tracking(obs, loop.vehicle, loop.procs, since=t_off)
    assert_small_while(result(), t_on, t_off, loop.limits)
    assert stale.count('rejected_reference_attitude') > \
        before.count('rejected_reference_attitude'), stale.values
    assert 'reference' in stale.reason, stale.reason


def test_windows_that_jump_between_each_other_are_not_chased(loop, reference):
    """Every other window 2 m off (bang-bang at 250 N when each was taken): the jumping
    ones are refused and counted, the path in use is followed, the status warns."""
    obs = loop.observer
    with safe_run(obs, loop.limits, loop.procs, loop.vehicle) as result:
        before = latest(obs)
        t_on = time.time()
        reference.edit = every_other_window_off(2.0)
        warned = obs.wait_status(
            lambda s: s.count('rejected_reference_jump') >= before.count(
                'rejected_reference_jump') + 5, 'five windows refused', loop.procs, since=t_on)
        lasting(1.0)                # the jumping windows go on: nothing chased (below)
        t_off = time.time()
        reference.edit = None
    run = result()
    assert_small_while(run, t_on, t_off, loop.limits)
    assert warned.state == 'ACTIVE' and warned.level == DiagnosticStatus.WARN, warned.message
    assert run.nonzero(), 'the path in use was not followed'


# --- frames: REP-103 ENU reference and odometry --------------------------------------
def to_enu(point: dict[str, tuple[float, ...]]) -> None:
    """A NED window point written as a REP-103 publisher sends it in frame ``odom``: ENU
    world, the attitude of an FLU body (yaw pi/2 - psi), rates about the up axis."""
    x, y, z = point['translation']
    point['translation'] = (y, x, -z)
    _, _, qz, qw = point['rotation']
    psi_enu = math.pi / 2.0 - 2.0 * math.atan2(qz, qw)
    point['rotation'] = (0.0, 0.0, math.sin(psi_enu / 2.0), math.cos(psi_enu / 2.0))
    for name in ('linear_velocity', 'linear_acceleration', 'angular_velocity',
                 'angular_acceleration'):
        a, b, c = point[name]
        point[name] = (b, a, -c)


@pytest.mark.parametrize('odometry_frames', ['ned', 'enu'])
def test_an_enu_reference_is_followed_as_the_ned_one(tmp_path, domain_id, odometry_frames):
    """The vehicle sits on a reference sent in ENU (and its odometry in NED or ENU):
    the commands stay small and the vehicle stays where the reference is, depth
    included, over the whole run."""
    with running(tmp_path, domain_id) as (nodes, obs):
        vehicle = RecordingVehicle(domain_id, frames=odometry_frames)
        source = ReferenceSource(obs, edit=to_enu)
        source.frame_id = 'odom'
        try:
            nodes.start('controller')
            limits = limits_of(obs)
            start = obs.wait_first_command(nodes.procs).sent
            with safe_run(obs, limits, nodes.procs, vehicle, since=start) as result:
                wait_tracking(obs, vehicle, nodes.procs)
                t_tracking = time.time()
                lasting(5.0)        # the vehicle kept on the ENU reference (below)
                far = max(abs(a - b) for a, b in zip(vehicle.state.eta[:3], START_POSE[:3]))
            run = result()
        finally:
            source.close()
            vehicle.close()
    assert_small_while(run, t_tracking, run.until, limits)
    assert far < 0.5, (vehicle.state.eta, START_POSE)
    # every window and sample taken: nothing of either refused (a loaded machine may
    # still delay one past output_timeout: STALE then, with the reason, is no fault here)
    after = [s for s in run.statuses if s.sent >= t_tracking]
    assert len(after) >= 2, [s.message for s in after]
    assert after[-1].rejected() == after[0].rejected(), [s.message for s in after]
