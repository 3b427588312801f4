"""Input admission (pure, no node): every rejection with its reason, the navigation
consistency of odometry (jumps, creep, chatter, attitude), the reference's checks, and
what a verdict tells the node."""
import math

import numpy as np
import pytest

from auv_adaptive_control import admission
from auv_adaptive_control.admission import (
    REJECTIONS,
    AdmissionState,
    admit_odometry,
    admit_reference,
)
from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_common.core import frames
from auv_common.core.frames import OdometryFields
from auv_common.core.reference import ReferenceSample, ReferenceWindow

DT = 20_000_000                 # odometry at 50 Hz
T0 = 100 * 10**9
HOME = (0.0, 10.0, 10.0, 1.0)
LEVEL = None


def path(t_ns: int, offset: float = 0.0, speed: float = 0.5) -> ReferenceSample:
    """A straight run north at ``speed``, defined by absolute time (windows agree)."""
    x = speed * (t_ns - T0) / 1e9 + offset
    return ReferenceSample(np.array([x, 10.0, 10.0, 1.0]), np.array([speed, 0.0, 0.0, 0.0]),
                           np.zeros(4))


def window(start_ns: int, n: int = 31, offset: float = 0.0, frame: str = 'odom_ned',
           edit=None) -> ReferenceWindow:
    times = tuple(start_ns + i * DT for i in range(n))
    samples = [path(t, offset) for t in times]
    if edit is not None:
        samples = [edit(s) for s in samples]
    return ReferenceWindow(times, tuple(samples), frame)


class Inputs:
    """One admission state fed as a node would feed it: the clock at each message's
    stamp unless told, the timeout clock the same (sim time)."""

    def __init__(self, **params) -> None:
        self.config = CONTROLLER_PARAMETERS.build_from(params)
        self.state = AdmissionState()

    def odom(self, t_ns, eta=HOME, nu=(0.0, 0.0, 0.0, 0.0), now=None, orientation=None,
             frame='odom_ned', child='base_link_frd'):
        pos, quat, lin, ang = frames.odometry_fields(np.array(eta, float), np.array(nu, float))
        fields = OdometryFields(t_ns, frame, child, pos, orientation or quat, lin, ang)
        now = t_ns if now is None else now
        return admit_odometry(self.state, fields, self.config, now, now / 1e9)

    def ref(self, win, now=None):
        now = win.start_ns + 5 * DT if now is None else now
        return admit_reference(self.state, win, self.config, now, now / 1e9)

    def run(self, eta_at, steps: int, start_k: int = 0, nu_at=None):
        """Samples k = start_k .. start_k + steps - 1 at T0 + k DT with a window every
        ten; the verdicts."""
        out = []
        for k in range(start_k, start_k + steps):
            t = T0 + k * DT
            if k % 10 == 0:
                assert self.ref(window(t - 5 * DT), now=t).accepted
            nu = (0.0, 0.0, 0.0, 0.0) if nu_at is None else nu_at(k)
            out.append(self.odom(t, eta_at(k), nu))
        return out


def kinds(verdicts) -> list[str]:
    return [v.rejected or 'accepted' for v in verdicts]


def runs(verdicts) -> list[tuple[str, int]]:
    """Consecutive verdicts of one kind, as (kind, count)."""
    out: list[list] = []
    for kind in kinds(verdicts):
        if out and out[-1][0] == kind:
            out[-1][1] += 1
        else:
            out.append([kind, 1])
    return [tuple(r) for r in out]


def test_a_sample_is_answered_with_its_reference_or_waits_for_it():
    inputs = Inputs()
    waiting = inputs.odom(T0)
    assert waiting.accepted and waiting.answer is None
    verdict = inputs.ref(window(T0 - 5 * DT))
    assert verdict.accepted and verdict.answer.t_ns == T0          # the waiting sample
    assert verdict.answer.reference == window(T0 - 5 * DT).values_at(T0)
    verdict = inputs.odom(T0 + DT)
    assert verdict.answer.t_ns == T0 + DT and verdict.interval == (0.02, 0.0)
    assert verdict.wrench_frame == 'base_link_frd' and not verdict.navigation_changed


def test_a_resent_sample_is_answered_again_a_rejected_one_is_not():
    inputs = Inputs()
    inputs.ref(window(T0 - 5 * DT))
    inputs.odom(T0)
    again = inputs.odom(T0)
    assert again.repeat and not again.accepted and again.answer.t_ns == T0
    assert inputs.odom(T0 + DT, eta=(30.0, 10.0, 10.0, 1.0)).rejected == 'odom_jump'
    again = inputs.odom(T0 + DT, eta=(30.0, 10.0, 10.0, 1.0))
    assert again.repeat and again.answer is None


@pytest.mark.parametrize('change, rejected, words', [
    (dict(frame='map'), 'odom_frame', "frame_id 'map' not in"),
    (dict(orientation=(0.0, 0.0, 0.0, 2.0)), 'odom_invalid', 'quaternion norm 2'),
    (dict(eta=(math.nan, 10.0, 10.0, 1.0)), 'odom_invalid', 'non-finite'),
    (dict(nu=(11.0, 0.0, 0.0, 0.0)), 'odom_bounds', 'speed 11 m/s > max_speed 10'),
    (dict(nu=(0.0, 0.0, 0.0, 6.0)), 'odom_bounds', 'turn rate 6 rad/s > max_yaw_rate 5'),
    (dict(eta=(2e4, 10.0, 10.0, 1.0)), 'odom_bounds', 'max_distance'),
    (dict(now=T0 - 10**9), 'odom_future', '1.000 s ahead'),
    (dict(now=T0 + 10**9), 'odom_stale', '1.000 s old'),
    (dict(orientation=frames.euler_to_quaternion(math.pi, 0.0, 1.0)), 'odom_attitude',
     '(inverted)'),
    (dict(orientation=frames.euler_to_quaternion(0.0, math.radians(100.0), 1.0)),
     'odom_attitude', 'beyond max_roll_pitch 0.5'),
    (dict(orientation=frames.euler_to_quaternion(0.0, 0.6, 1.0)), 'odom_attitude',
     'pitch 0.6 rad'),
])
def test_each_rejection_of_odometry_says_why(change, rejected, words):
    inputs = Inputs()
    verdict = inputs.odom(T0, **change)
    assert verdict.rejected == rejected and words in verdict.detail, verdict.detail
    assert verdict.answer is None and rejected in REJECTIONS
    assert inputs.state.received['odometry'] == 1


def test_a_level_vehicle_within_the_bound_is_followed_and_enu_attitude_is_converted():
    inputs = Inputs()
    assert inputs.odom(T0, orientation=frames.euler_to_quaternion(0.3, -0.3, 1.0)).accepted
    # an inverted vehicle in REP-103 ENU / FLU: refused too
    q_enu = frames.ned_frd_to_enu_flu_quaternion(frames.euler_to_quaternion(math.pi, 0, 1.0))
    verdict = inputs.odom(T0 + DT, orientation=q_enu, frame='odom', child='base_link')
    assert verdict.rejected == 'odom_attitude' and '(inverted)' in verdict.detail


def test_an_unparseable_message_is_invalid():
    verdict = admit_odometry(AdmissionState(), ValueError('not an Odometry'),
                             Inputs().config, T0, 0.0)
    assert verdict.rejected == 'odom_invalid' and verdict.detail == 'not an Odometry'


def test_order_second_source_and_restarted_source():
    inputs = Inputs()
    inputs.odom(T0)
    inputs.odom(T0 + 2 * DT)
    late = inputs.odom(T0 + DT, now=T0 + 2 * DT)
    assert late.rejected == 'odom_out_of_order' and late.conflict is None
    second = inputs.odom(T0 + 2 * DT - 200_000_000, now=T0 + 3 * DT)     # live, 0.2 s back
    assert second.rejected == 'odom_out_of_order' and second.conflict == '0.200 s'
    # a simulation restarted: its clock and stamps start again, far back: a new time
    # history and a new track (the restarted vehicle starts where it starts)
    restarted = inputs.odom(DT, eta=(50.0, 0.0, 0.0, 0.0))
    assert restarted.restarted and restarted.accepted and restarted.interval is None


def test_a_velocity_change_beyond_max_acceleration_is_rejected():
    inputs = Inputs()
    inputs.odom(T0)
    verdict = inputs.odom(T0 + DT, nu=(5.0, 0.0, 0.0, 0.0))       # 5 m/s in 20 ms
    assert verdict.rejected == 'odom_bounds' and 'acceleration 250' in verdict.detail


def shifted(k0: int, k1: int, change):
    def eta_at(k: int):
        return change(k - k0, list(HOME)) if k0 <= k < k1 else list(HOME)
    return eta_at


@pytest.mark.parametrize('name, change', [
    ('position 20 m', lambda i, e: [e[0] + 20.0, *e[1:]]),
    ('position 3 m down', lambda i, e: [*e[:2], e[2] + 3.0, e[3]]),
    ('heading 1 rad', lambda i, e: [*e[:3], e[3] + 1.0]),
    ('heading pi', lambda i, e: [*e[:3], e[3] + math.pi]),
])
def test_a_navigation_jump_is_never_followed_however_long_it_lasts(name, change):
    """Five seconds of a jumped solution: every sample refused (the old check adopted
    it after 0.59 s), the state holds the reason, and control resumes by itself once
    the solution is back where the vehicle is."""
    inputs = Inputs()
    verdicts = inputs.run(shifted(50, 300, change), 400)
    assert runs(verdicts) == [('accepted', 50), ('odom_jump', 250), ('accepted', 100)]
    assert verdicts[50].navigation_changed and verdicts[300].navigation_changed
    assert sum(v.navigation_changed for v in verdicts) == 2
    assert inputs.state.navigation is None


def test_a_heading_jump_of_a_moving_vehicle_does_not_turn_its_track():
    """Moving at 1 m/s, the heading reported turned by pi for 2 s: the track keeps the
    vehicle's path (the body velocity is turned by the track's heading, not the jumped
    one), so the samples after it are on the track and a creep right after is refused
    at its first step."""
    speed, psi = 1.0, 1.0

    def eta_at(k):
        s = k * DT / 1e9
        return [speed * math.cos(psi) * s, 10.0 + speed * math.sin(psi) * s, 10.0, psi]

    def faulty(k):
        eta = eta_at(k)
        if 50 <= k < 150:
            eta[3] += math.pi
        elif 175 <= k:
            eta[0] += 0.3 * (k - 174)
        return eta
    inputs = Inputs()
    verdicts = inputs.run(faulty, 200, nu_at=lambda k: (speed, 0.0, 0.0, 0.0))
    assert runs(verdicts) == [('accepted', 50), ('odom_jump', 100), ('accepted', 25),
                              ('odom_jump', 25)]


def test_the_navigation_reason_is_kept_while_it_lasts():
    inputs = Inputs()
    inputs.run(shifted(50, 100, lambda i, e: [e[0] + 20.0, *e[1:]]), 60)
    reason = inputs.state.navigation            # as it began: the step
    assert reason.startswith('odometry not followed: position stepped 20 m beyond what its '
                             'velocity says (max_position_step 0.25 m)')
    assert reason.endswith('zero until it agrees with itself again or ~/accept_navigation')
    assert inputs.state.received['odometry'] == 60


def test_a_position_creeping_away_from_its_velocity_is_never_followed():
    """0.3 m per sample with a reported velocity of zero (15 m/s at 50 Hz; at 10 Hz 3 m/s,
    no absurd speed: only the velocity says it is wrong): refused from its first step."""
    for period in (DT, 5 * DT):
        inputs = Inputs()
        verdicts = []
        for k in range(80):
            t = T0 + k * period
            inputs.ref(window(t - 5 * DT), now=t)
            creep = 0.3 * (k - 19) if 20 <= k < 60 else 0.0
            verdicts.append(inputs.odom(t, eta=(creep, 10.0, 10.0, 1.0)))
        assert runs(verdicts) == [('accepted', 20), ('odom_jump', 40), ('accepted', 20)]


def test_a_slow_creep_is_caught_by_the_track():
    """Steps of 0.05 m (2.5 m/s at 50 Hz) with a reported velocity of zero: each too
    small to see alone, caught once the position is max_position_jump off its track."""
    inputs = Inputs()
    verdicts = inputs.run(shifted(20, 120, lambda i, e: [e[0] + 0.05 * (i + 1), *e[1:]]), 120)
    got = runs(verdicts)
    assert got[0][0] == 'accepted' and 20 + 20 <= got[0][1] <= 20 + 30, got
    assert got[1:] == [('odom_jump', 120 - got[0][1])], got
    assert 'from where its velocity puts it' in verdicts[-1].detail


def test_a_vehicle_moving_as_its_velocity_says_is_followed_at_any_rate():
    for period in (DT // 20, DT, 10 * DT):
        inputs = Inputs()
        verdicts = []
        for k in range(200):
            t = T0 + k * period
            s = t / 1e9 - T0 / 1e9
            # a circle at 2 m/s and a turn at 1 rad/s: velocity and yaw rate as sent
            psi = 1.0 + s
            eta = (10.0 * math.sin(0.2 * s), 10.0 * math.cos(0.2 * s), 10.0, psi)
            world = (2.0 * math.cos(0.2 * s), -2.0 * math.sin(0.2 * s))
            c, sn = math.cos(psi), math.sin(psi)
            nu = (c * world[0] + sn * world[1], -sn * world[0] + c * world[1], 0.0, 1.0)
            verdicts.append(inputs.odom(t, eta=eta, nu=nu))
        assert kinds(verdicts) == ['accepted'] * 200, runs(verdicts)


@pytest.mark.parametrize('period', [DT // 2, DT, 5 * DT])
def test_navigation_noise_of_a_real_filter_is_followed(period):
    """5 cm and 5 mrad of white noise on a vehicle at rest, at 100, 50 and 10 Hz."""
    rng = np.random.default_rng(5)
    inputs = Inputs()
    verdicts = []
    for k in range(3000):
        t = T0 + k * period
        if k % 10 == 0:
            inputs.ref(window(t - 5 * DT), now=t)
        noise = rng.normal(0.0, 0.05, 4) * (1.0, 1.0, 1.0, 0.1)
        verdicts.append(inputs.odom(t, eta=tuple(np.array(HOME) + noise)))
    assert kinds(verdicts) == ['accepted'] * 3000, runs(verdicts)


@pytest.mark.parametrize('name, change', [
    ('position', lambda i, e: [e[0] + (0.5 if i % 2 else -0.5), *e[1:]]),
    ('heading', lambda i, e: [*e[:3], e[3] + (0.2 if i % 2 else -0.2)]),
])
def test_chatter_is_never_followed(name, change):
    """A solution flipping between two values (0.5 m either side, or 0.2 rad): every step
    refused, from the first; the first sample back on the track is followed."""
    inputs = Inputs()
    verdicts = inputs.run(shifted(50, 150, change), 200)
    assert runs(verdicts) == [('accepted', 50), ('odom_jump', 100), ('accepted', 50)]
    assert 'stepped' in verdicts[60].detail


def test_one_glitch_costs_one_sample_and_so_does_a_correction():
    inputs = Inputs()
    verdicts = inputs.run(shifted(50, 51, lambda i, e: [e[0] + 20.0, *e[1:]]), 100)
    assert runs(verdicts) == [('accepted', 50), ('odom_jump', 1), ('accepted', 49)]
    # a correction of the filter (0.6 m, and it stays): the step is refused, then the
    # solution is followed, and the track comes to it
    inputs = Inputs()
    verdicts = inputs.run(shifted(50, 1000, lambda i, e: [e[0] + 0.6, *e[1:]]), 200)
    assert runs(verdicts) == [('accepted', 50), ('odom_jump', 1), ('accepted', 149)]
    assert abs(inputs.state.track.position[0] - 0.6) < 0.05      # 3 s: 3 tau


def test_after_a_gap_the_bounds_grow_with_what_the_vehicle_may_have_drifted():
    """2 s without odometry (tau = 1 s): the step bound 0.25 m grows to 0.75 m."""
    t = T0 + 20 * DT + 2 * 10**9
    for x, verdict in ((0.6, None), (2.5, 'odom_jump')):
        inputs = Inputs()
        inputs.run(lambda k: HOME, 20)
        inputs.ref(window(t - 5 * DT), now=t)
        assert inputs.odom(t, eta=(x, 10.0, 10.0, 1.0)).rejected == verdict, x


def test_accept_navigation_and_a_restart_take_the_navigation_as_it_is():
    inputs = Inputs()
    verdicts = inputs.run(shifted(50, 1000, lambda i, e: [e[0] + 20.0, *e[1:]]), 60)
    assert verdicts[-1].rejected == 'odom_jump' and inputs.state.navigation
    message = admission.accept_navigation(inputs.state)
    assert message.startswith('accepted: the next odometry sample starts a new track (was: '
                              'odometry not followed: position stepped 20 m')
    assert inputs.state.navigation is None
    assert kinds(inputs.run(shifted(0, 1000, lambda i, e: [e[0] + 20.0, *e[1:]]), 10, 60)) \
        == ['accepted'] * 10
    inputs.run(shifted(0, 1000, lambda i, e: [e[0] + 40.0, *e[1:]]), 10, 70)
    assert inputs.state.navigation
    admission.restart(inputs.state, T0 + 80 * DT, inputs.config)    # an activation
    assert inputs.state.navigation is None and inputs.state.pending is None
    assert inputs.run(shifted(0, 1000, lambda i, e: [e[0] + 40.0, *e[1:]]), 1, 80)[0].accepted


def test_an_activation_without_a_reference_holds_the_first_pose_until_a_window():
    """Activated while odometry flows and no window covers the time: each sample is
    answered with a hold, at rest, on the pose of the first one; the first accepted
    window ends it for good."""
    inputs = Inputs()
    drifting = [(0.0 + 0.01 * k, 10.0, 10.0, 1.0) for k in range(30)]
    assert inputs.odom(T0, drifting[0]).answer is None          # no reference: waits
    admission.restart(inputs.state, T0 + DT // 2, inputs.config)
    answers = [inputs.odom(T0 + k * DT, drifting[k]).answer for k in range(1, 20)]
    assert all(a is not None for a in answers) and admission.holding(inputs.state)
    for a in answers:
        eta_d, eta_d_dot, eta_d_ddot = a.reference
        assert eta_d == list(drifting[1]) and not any(eta_d_dot) and not any(eta_d_ddot)
    assert admission.reference_at(inputs.state, T0 + 19 * DT, T0 + 19 * DT,
                                  inputs.config)[0] == list(drifting[1])
    assert inputs.ref(window(T0 + 15 * DT), now=T0 + 20 * DT).accepted
    assert inputs.state.activation_hold is None and not admission.holding(inputs.state)
    answer = inputs.odom(T0 + 20 * DT, drifting[20]).answer
    assert answer.reference[0] == path(T0 + 20 * DT).eta.tolist()
    inputs.state.windows.clear()                    # the window gone: no hold comes back
    assert inputs.odom(T0 + 60 * DT, drifting[21]).answer is None


def test_the_activation_hold_ends_after_activation_hold_seconds():
    inputs = Inputs(activation_hold=0.5)
    inputs.odom(T0)
    admission.restart(inputs.state, T0, inputs.config)
    assert inputs.odom(T0 + DT).answer is not None
    late = T0 + 500_000_000 + DT
    assert inputs.odom(late).answer is None and not admission.holding(inputs.state)
    assert inputs.state.activation_hold is not None         # over, not replaced
    assert admission.reference_at(inputs.state, late, late, inputs.config) is None


@pytest.mark.parametrize('new_track', ['accept_navigation', 'source_left', 'time back'])
def test_the_activation_hold_ends_with_the_track_its_pose_came_from(new_track):
    """A glitch taken as the hold's pose must not be held after the operator accepts the
    navigation, a source leaves, or the time history restarts: no hold, samples wait."""
    inputs = Inputs()
    inputs.odom(T0)
    admission.restart(inputs.state, T0, inputs.config)
    assert inputs.odom(T0 + DT, (20.0, 10.0, 10.0, 1.0)).answer is not None     # a glitch
    assert admission.holding(inputs.state)
    if new_track == 'accept_navigation':
        admission.accept_navigation(inputs.state)
        t = T0 + 2 * DT
    elif new_track == 'source_left':
        assert admission.source_left(inputs.state)
        t = T0 + 2 * DT
    else:
        t = T0 - 10**9                  # sim time restarted with its source
    verdict = inputs.odom(t)
    assert inputs.state.activation_hold is None and not admission.holding(inputs.state)
    assert verdict.answer is None


@pytest.mark.parametrize('case', ['no odometry', 'stale odometry', 'activation_hold 0'])
def test_no_activation_hold_without_odometry_flowing_or_when_turned_off(case):
    """A controller activated before any odometry (autostart in simulation), or long
    after the last, waits for its reference as before; so does activation_hold 0."""
    inputs = Inputs(activation_hold=0.0 if case == 'activation_hold 0' else 5.0)
    if case != 'no odometry':
        inputs.odom(T0)
    at = T0 + (2 * 10**9 if case == 'stale odometry' else DT // 2)
    admission.restart(inputs.state, at, inputs.config)
    assert inputs.state.activation_hold is None
    assert inputs.odom(at + DT).answer is None and inputs.state.pending is not None


def test_a_source_that_left_is_followed_anew_by_the_next():
    """A driver stopped and started again, 1.2 m from where its last sample was (a
    vehicle swapped, a filter started anew): its publisher left the graph, so its
    samples start a new track."""
    inputs = Inputs()
    inputs.run(lambda k: HOME, 20)
    moved = shifted(0, 1000, lambda i, e: [e[0] + 1.2, *e[1:]])
    assert inputs.run(moved, 1, 20)[0].rejected == 'odom_jump'
    assert admission.source_left(inputs.state) and inputs.state.navigation is None
    assert kinds(inputs.run(moved, 10, 21)) == ['accepted'] * 10
    assert not admission.source_left(AdmissionState())          # nothing to forget


def test_attitude_holds_until_level_and_accept_does_not_override_it():
    inputs = Inputs()
    inverted = frames.euler_to_quaternion(math.pi, 0.0, 1.0)
    inputs.run(lambda k: HOME, 10)
    first = inputs.odom(T0 + 10 * DT, orientation=inverted)
    assert first.rejected == 'odom_attitude' and first.navigation_changed
    assert inputs.state.navigation.endswith('zero until it is within the bound again')
    admission.accept_navigation(inputs.state)
    assert inputs.odom(T0 + 11 * DT, orientation=inverted).rejected == 'odom_attitude'
    level = inputs.odom(T0 + 12 * DT)
    assert level.accepted and level.navigation_changed and inputs.state.navigation is None


# --- reference ----------------------------------------------------------------------
def yaw_acceleration(value):
    return lambda s: ReferenceSample(s.eta, s.eta_dot, np.array([0.0, 0.0, 0.0, value]))


@pytest.mark.parametrize('win, rejected, words', [
    (window(T0, frame='map'), 'reference_frame', "frame_id 'map'"),
    (window(T0, edit=yaw_acceleration(1e4)), 'reference_bounds',
     'yaw acceleration 1e+04 rad/s^2 > max_yaw_acceleration 10'),
    (window(T0, edit=lambda s: ReferenceSample(s.eta, s.eta_dot,
                                               s.eta_ddot + np.array([0, 0, 200.0, 0]))),
     'reference_bounds', 'acceleration 200'),
    (window(T0, edit=lambda s: ReferenceSample(s.eta, np.array([0.5, 0, 0, 9.0]),
                                               s.eta_ddot)), 'reference_bounds',
     'turn rate 9'),
])
def test_each_rejection_of_a_reference_says_why(win, rejected, words):
    verdict = Inputs().ref(win)
    assert verdict.rejected == rejected and words in verdict.detail, verdict.detail


def tilted(phi: float, theta: float) -> ReferenceWindow:
    """A window whose rotations carry roll and pitch (built as a message would carry
    them: the quaternion given, not a yaw)."""
    win = window(T0)
    fields = dict(win.arrays())
    fields['rotation'] = np.tile(frames.euler_to_quaternion(phi, theta, 1.0),
                                 (len(win.t_ns), 1))
    return ReferenceWindow(win.t_ns, win.samples, win.frame_id, fields)


def test_a_reference_with_roll_or_pitch_beyond_the_bound_is_refused():
    for phi, theta in ((0.6, 0.0), (0.0, -0.6), (math.pi, 0.0)):
        verdict = Inputs().ref(tilted(phi, theta))
        assert verdict.rejected == 'reference_attitude', (phi, theta)
        assert 'max_roll_pitch 0.5' in verdict.detail
    assert Inputs().ref(tilted(0.2, 0.2)).accepted


def test_a_window_whose_points_jump_is_refused():
    def jump(s):
        return ReferenceSample(s.eta + (np.array([2.0, 0, 0, 0]) if s.eta[0] > 0.1 else 0),
                               s.eta_dot, s.eta_ddot)
    verdict = Inputs().ref(window(T0, edit=jump))
    assert verdict.rejected == 'reference_jump' and '2 m apart' in verdict.detail
    verdict = Inputs().ref(window(T0, edit=lambda s: ReferenceSample(
        s.eta + np.array([0, 0, 0, 1.0 if s.eta[0] > 0.1 else 0.0]), s.eta_dot, s.eta_ddot)))
    assert verdict.rejected == 'reference_jump' and 'in heading' in verdict.detail


def test_windows_that_jump_between_each_other_are_refused_the_path_in_use_kept():
    inputs = Inputs()
    verdicts = []
    for k in range(8):                          # every 0.1 s, the odd ones 2 m off
        start = T0 + k * 5 * DT - 5 * DT
        verdicts.append(inputs.ref(window(start, offset=2.0 if k % 2 else 0.0)))
    assert kinds(verdicts) == ['accepted', 'reference_jump'] * 4
    assert '2 m from the previous window' in verdicts[1].detail
    heading = Inputs()
    heading.ref(window(T0))
    turned = heading.ref(window(T0 + 5 * DT, edit=lambda s: ReferenceSample(
        s.eta + np.array([0, 0, 0, 0.5]), s.eta_dot, s.eta_ddot)))
    assert turned.rejected == 'reference_jump' and 'rad in heading' in turned.detail


def test_windows_on_another_time_grid_are_compared_between_their_points():
    """The next window's points half a step after the ones of the window in use: the
    path in use is interpolated there."""
    for offset, rejected in ((0.0, None), (2.0, 'reference_jump')):
        inputs = Inputs()
        assert inputs.ref(window(T0)).accepted
        verdict = inputs.ref(window(T0 + 5 * DT + DT // 2, offset=offset), now=T0 + 6 * DT)
        assert verdict.rejected == rejected, verdict.detail


def test_a_new_path_is_taken_once_the_window_in_use_has_expired():
    inputs = Inputs()
    assert inputs.ref(window(T0)).accepted
    late = T0 + 10**9                           # stale_timeout 0.5 s later
    assert inputs.ref(window(late, offset=5.0), now=late + 5 * DT).accepted


def test_a_window_that_jumps_after_a_stall_of_its_source_is_refused_while_times_overlap():
    """The source stalls past stale_timeout (0.5 s), then sends a window 2 m off that
    still overlaps the last one taken: refused; one on the path is taken."""
    for offset, rejected in ((2.0, 'reference_jump'), (0.0, None)):
        inputs = Inputs()
        assert inputs.ref(window(T0)).accepted      # received at T0 + 5 DT
        after_stall = T0 + 25 * DT                  # the last window covers 30 steps
        verdict = inputs.ref(window(after_stall, offset=offset), now=T0 + 5 * DT + 8 * 10**8)
        assert verdict.rejected == rejected, verdict.detail


def test_a_replan_is_taken_two_stale_timeouts_after_the_last_window_however_long():
    """Windows of 6 s every 0.1 s; the source replans 1 m off: refused while the last
    window taken is younger than 2 stale_timeouts (1 s), taken right after."""
    inputs = Inputs()
    assert inputs.ref(window(T0, n=300), now=T0).accepted
    verdicts = {k: inputs.ref(window(T0 + k * 10**8, n=300, offset=1.0), now=T0 + k * 10**8)
                for k in range(1, 13)}
    assert {k for k, v in verdicts.items() if v.accepted} == {11, 12}, \
        {k: v.rejected for k, v in verdicts.items()}


def test_reference_clock_and_second_source():
    inputs = Inputs()
    assert inputs.ref(window(T0), now=T0 - 10**9).rejected == 'reference_future'
    assert inputs.ref(window(T0), now=T0 + 2 * 10**9).rejected == 'reference_stale'
    assert inputs.ref(window(T0)).accepted
    back = inputs.ref(window(T0 - 10 * DT), now=T0 + 6 * DT)          # live, 0.2 s back
    assert back.rejected == 'reference_out_of_order' and back.conflict == '0.200 s'


def test_the_reference_at_a_time_comes_from_a_fresh_covering_window():
    inputs = Inputs()
    inputs.ref(window(T0))
    assert admission.reference_at(inputs.state, T0 + DT, T0 + 5 * DT, inputs.config) == \
        window(T0).values_at(T0 + DT)
    assert admission.reference_at(inputs.state, T0 + 40 * DT, T0 + 5 * DT,
                                  inputs.config) is None             # not covered
    assert admission.reference_at(inputs.state, T0 + DT, T0 + 10**9, inputs.config) is None
