"""Which odometry samples and reference windows the controller acts on (pure).

``admit_odometry(state, odometry, config, now_ns, arrival)`` and ``admit_reference``
take a message's numbers (or the ValueError its parsing raised), the node's config, the
node clock's now and the arrival time on the timeout clock (s), update the explicit
``AdmissionState`` and return a ``Verdict``: the rejection with its reason, or the
sample to answer with its reference, and what the supervisor must hear. The node only
converts messages, calls these and acts on the verdict.

An odometry sample is accepted if, in this order: its frame id is accepted; it is
finite with a unit quaternion; within the plausibility bounds (speed, turn rate,
distance); stamped no more than ``max_future`` ahead of the node clock and no older
than ``stale_timeout``; its roll and pitch within ``max_roll_pitch``; newer than the
last one (a repeat is answered again, a live source going back by more than
``max_stamp_regression`` is a second source, one going back after ``watchdog_timeout``
of silence a restarted source: a new time history and a new track); its velocity change
within ``max_acceleration``; and it agrees with its own track (navigation.py). An
attitude beyond the bound or a jump is also the state's ``navigation`` reason until a
sample is accepted, ``accept_navigation`` is called, the node restarts or an odometry
publisher leaves (``source_left``: the next source starts a new track).

A reference window is accepted if its frame id is accepted; its values are within the
bounds (speed, acceleration, distance, turn rate, yaw acceleration), its roll and pitch
within ``max_roll_pitch``, its points move as their velocities say; it starts no more
than ``max_future`` ahead and ends no more than ``stale_timeout`` ago; it does not go
back by more than ``max_stamp_regression`` from the last one while that source is
live (a second source); and it agrees with the window in use where their times overlap.
An accepted sample is answered with the newest window received within ``stale_timeout``
that covers its stamp, or waits for one (only the newest waits).

After an activation with odometry flowing (``restart``), a sample no window covers is
answered with a hold on the pose of the first such sample, at rest, until a window is
accepted, for ``activation_hold`` at most: the vehicle holds where it was activated while
the reference's source catches up (a trajectory node that has not heard the vehicle yet),
instead of drifting under a zero wrench.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from auv_common.core import frames
from auv_common.core.frames import OdometryFields
from auv_common.core.input_checks import (
    attitude_problem,
    headings,
    odometry_bounds_problem,
    odometry_problem,
    reference_attitude_problem,
    reference_bounds_problem,
    reference_jump_problem,
    reference_step_problem,
)
from auv_common.core.reference import ReferenceWindow

from .navigation import NavigationTrack

REJECTIONS = ('odom_invalid', 'odom_frame', 'odom_bounds', 'odom_attitude', 'odom_jump',
              'odom_stale', 'odom_future', 'odom_out_of_order',
              'reference_invalid', 'reference_frame', 'reference_bounds',
              'reference_attitude', 'reference_jump', 'reference_stale', 'reference_future',
              'reference_out_of_order')
NAVIGATION_HOLD = {
    'odom_attitude': 'zero until it is within the bound again',
    'odom_jump': 'zero until it agrees with itself again or ~/accept_navigation'}


class Answer(NamedTuple):
    """An accepted odometry sample (NED world) and its reference at its stamp."""

    t_ns: int
    eta: list[float]
    eta_dot: tuple[float, ...]
    reference: tuple[list[float], list[float], list[float]]     # eta_d, eta_d', eta_d''


class Verdict(NamedTuple):
    """What admission says of one message (a tuple: made for every message)."""

    rejected: str | None = None      # the rejection (one of REJECTIONS); None: accepted
    detail: str = ''                 # why, for the log
    answer: Answer | None = None     # a sample to answer now
    repeat: bool = False             # the last sample again (its command again)
    conflict: str | None = None      # how far a live source's stamps went back
    restarted: bool = False          # a new time history: the source restarted
    interval: tuple[float, float] | None = None   # (period, delay) s of an accepted sample
    wrench_frame: str | None = None  # the body frame of accepted odometry
    navigation_changed: bool = False  # state.navigation changed

    @property
    def accepted(self) -> bool:
        return self.rejected is None and not self.repeat


@dataclass
class ActivationHold:
    """The hold an activation commands until the first reference window."""

    until_ns: int                          # node clock: no hold after this
    eta: list[float] | None = None         # the pose held (the first sample it answered)
    # (None again once until_ns has passed; a window accepted removes the hold)

    def values(self) -> tuple[list[float], list[float], list[float]]:
        """eta_d, eta_d', eta_d'': the pose, at rest."""
        eta = list(self.eta or ())
        return eta, [0.0] * len(eta), [0.0] * len(eta)


@dataclass
class AdmissionState:
    """What admission remembers between messages."""

    # accepted windows, newest first: (receive ns, window, its times and headings)
    windows: list[tuple[int, ReferenceWindow, np.ndarray, np.ndarray]] = field(
        default_factory=list)
    pending: tuple[int, list[float], tuple[float, ...]] | None = None
    odom_stamp_ns: int | None = None      # the last sample in order (accepted or not)
    odom_arrival: float | None = None     # its arrival, timeout clock (s)
    accepted_ns: int | None = None        # the last accepted sample
    reference_arrival: float | None = None    # the last accepted window's arrival
    track: NavigationTrack = field(default_factory=NavigationTrack)
    navigation: str | None = None         # why odometry is not followed now
    navigation_kind: str | None = None    # its rejection
    received: Counter = field(default_factory=Counter)       # messages by input
    activation_hold: ActivationHold | None = None   # armed by restart, ended by a window


def _reject(rejected: str, detail: str, **kwargs: Any) -> Verdict:
    return Verdict(rejected=rejected, detail=detail, **kwargs)


def _live(last: float | None, arrival: float, timeout: float) -> bool:
    # (a timeout clock that went back is sim time restarting with its source)
    return last is not None and 0.0 <= arrival - last <= timeout


def _set_navigation(state: AdmissionState, kind: str | None, detail: str = '') -> bool:
    """The navigation problem now (None: none); True if it changed kind."""
    if kind == state.navigation_kind:
        return False
    state.navigation_kind = kind
    state.navigation = (None if kind is None else
                        f'odometry not followed: {detail}; {NAVIGATION_HOLD[kind]}')
    return True


def _navigation_rejected(state: AdmissionState, kind: str, detail: str,
                         **kwargs: Any) -> Verdict:
    """A sample not followed: its rejection, and the state's navigation reason."""
    return _reject(kind, detail, navigation_changed=_set_navigation(state, kind, detail),
                   **kwargs)


# --- odometry -----------------------------------------------------------------------
def admit_odometry(state: AdmissionState, odom: OdometryFields | ValueError, config: Any,
                   now_ns: int, arrival: float) -> Verdict:
    """The verdict on one odometry message (``config``: a ControllerNodeConfig)."""
    state.received['odometry'] += 1
    if isinstance(odom, ValueError):
        return _reject('odom_invalid', str(odom))
    if odom.frame_id not in config.odom_frame_ids:
        return _reject('odom_frame', f'frame_id {odom.frame_id!r} not in '
                       f'{list(config.odom_frame_ids)}')
    problem = odometry_problem(odom.position, odom.orientation, odom.linear, odom.angular)
    if problem:                     # checked as sent, before any frame conversion
        return _reject('odom_invalid', problem)
    position, orientation, linear, angular = frames.odometry_to_ned_frd(
        odom.frame_id, odom.child_frame_id, odom.position, odom.orientation, odom.linear,
        odom.angular)
    limits = config.limits
    problem = odometry_bounds_problem(position, linear, angular, limits)
    if problem:
        return _reject('odom_bounds', problem)
    t_ns = odom.stamp_ns
    if t_ns - now_ns > config.max_future_ns:
        return _reject('odom_future', f'stamp {(t_ns - now_ns) / 1e9:.3f} s ahead of the '
                       'node clock')
    if now_ns - t_ns > config.stale_timeout_ns:
        return _reject('odom_stale', f'stamp {(now_ns - t_ns) / 1e9:.3f} s old')
    problem = attitude_problem(orientation, limits)
    if problem:
        return _navigation_rejected(state, 'odom_attitude', problem)
    eta, eta_dot = frames.state_values_from_odometry(position, orientation, linear, angular)
    restarted = False
    last = state.odom_stamp_ns
    if last is not None and t_ns <= last:
        back = last - t_ns
        if back == 0:               # resent: answered again if it was accepted
            return Verdict(repeat=True, answer=(_answer_or_wait(state, t_ns, eta, eta_dot,
                                                               now_ns, config)
                                                if t_ns == state.accepted_ns else None))
        if _live(state.odom_arrival, arrival, config.watchdog_timeout):
            if back > config.max_stamp_regression_ns:
                return _reject('odom_out_of_order', f'stamp {back / 1e9:.3f} s before the '
                               'last one: a second source?', conflict=f'{back / 1e9:.3f} s')
            return _reject('odom_out_of_order', f'stamp {t_ns} ns after {last} ns')
        restarted = True            # after an outage: the source restarted
        _forget_track(state)
        state.accepted_ns = None
    state.odom_stamp_ns, state.odom_arrival = t_ns, arrival
    inconsistent = state.track.check(t_ns, position, eta[3], linear, angular[2], limits)
    if inconsistent:
        kind, problem = inconsistent
        if kind in NAVIGATION_HOLD:
            return _navigation_rejected(state, kind, problem, restarted=restarted)
        return _reject(kind, problem, restarted=restarted)
    interval = (None if state.accepted_ns is None else
                ((t_ns - state.accepted_ns) / 1e9, (now_ns - t_ns) / 1e9))
    state.accepted_ns = t_ns
    state.pending = None
    return Verdict(answer=_answer_or_wait(state, t_ns, eta, eta_dot, now_ns, config),
                   restarted=restarted, interval=interval,
                   wrench_frame=odom.child_frame_id or frames.BODY_FRAME,
                   navigation_changed=_set_navigation(state, None))


def accept_navigation(state: AdmissionState) -> str:
    """The operator accepts the navigation as it is: the next sample starts a new track.
    Returns what was accepted, for the service's answer."""
    was = state.navigation
    _forget_track(state)
    _set_navigation(state, None)
    return (f'accepted: the next odometry sample starts a new track (was: {was})' if was
            else 'the navigation was followed: the next odometry sample starts a new track')


def source_left(state: AdmissionState) -> bool:
    """An odometry publisher left the graph: whichever source comes next (the one that
    stays, or a driver started again) is followed from where it is, on a new track.
    True if there was a track to forget."""
    had = state.track.t_ns is not None
    _forget_track(state)
    _set_navigation(state, None)
    return had


def _forget_track(state: AdmissionState) -> None:
    """A new track: the activation hold ends with the old one (its pose came from a
    track that is no longer trusted, or from a time history that has restarted)."""
    state.track.forget()
    state.activation_hold = None


def restart(state: AdmissionState, now_ns: int, config: Any) -> None:
    """A new start (an activation): no sample waits, the navigation is taken as it is;
    with odometry accepted within stale_timeout, the activation hold is armed for
    ``config.activation_hold_ns``."""
    state.pending = None
    accept_navigation(state)
    flowing = (state.accepted_ns is not None
               and now_ns - state.accepted_ns <= config.stale_timeout_ns)
    state.activation_hold = (ActivationHold(now_ns + config.activation_hold_ns)
                             if flowing and config.activation_hold_ns > 0 else None)


def holding(state: AdmissionState) -> bool:
    """Whether commands come from the activation hold (it has answered a sample)."""
    return state.activation_hold is not None and state.activation_hold.eta is not None


def _held(state: AdmissionState, eta: list[float] | None,
          now_ns: int) -> tuple[list[float], list[float], list[float]] | None:
    """The activation hold's reference (armed, not expired; ``eta`` starts it), or None."""
    hold = state.activation_hold
    if hold is None:
        return None
    if now_ns > hold.until_ns:
        hold.eta = None                     # over (kept: the node tells why it ended)
        return None
    if hold.eta is None:
        if eta is None:
            return None
        hold.eta = list(eta)
    return hold.values()


# --- reference ----------------------------------------------------------------------
CONTINUITY_TIMEOUTS = 2     # how long (in stale_timeouts) a window's path binds the next


def admit_reference(state: AdmissionState, window: ReferenceWindow | ValueError,
                    config: Any, now_ns: int, arrival: float) -> Verdict:
    """The verdict on one reference window (NED, as messages.reference_window gives it)."""
    state.received['reference'] += 1
    if isinstance(window, ValueError):
        return _reject('reference_invalid', str(window))
    if window.frame_id not in config.reference_frame_ids:
        return _reject('reference_frame', f'frame_id {window.frame_id!r} not in '
                       f'{list(config.reference_frame_ids)}')
    fields, limits = window.arrays(), config.limits
    problem = reference_bounds_problem(fields, limits)
    if problem:
        return _reject('reference_bounds', f'reference {problem}')
    problem = reference_attitude_problem(fields, limits)
    if problem:
        return _reject('reference_attitude', f'reference {problem}')
    times, heading = np.array(window.t_ns, dtype=np.int64), headings(fields)
    problem = reference_jump_problem(times, fields, heading, limits)
    if problem:
        return _reject('reference_jump', f'reference {problem}')
    if window.start_ns - now_ns > config.max_future_ns:
        return _reject('reference_future', f'window starts '
                       f'{(window.start_ns - now_ns) / 1e9:.3f} s ahead of the node clock')
    if now_ns - window.end_ns > config.stale_timeout_ns:
        return _reject('reference_stale', f'window ends {(now_ns - window.end_ns) / 1e9:.3f}'
                       ' s ago')
    if state.windows:
        received, newest, newest_times, newest_heading = state.windows[0]
        back = newest.start_ns - window.start_ns
        if (_live(state.reference_arrival, arrival, config.watchdog_timeout)
                and back > config.max_stamp_regression_ns):
            return _reject('reference_out_of_order', f'stamp {back / 1e9:.3f} s before the '
                           'last one: a second source?', conflict=f'{back / 1e9:.3f} s')
        # against the last window taken where their times overlap, while it came within
        # CONTINUITY_TIMEOUTS stale_timeouts: a source that stalls past stale_timeout
        # must not have its next window taken unchecked, and a replan (however long or
        # old its windows) is taken once the last window is that old
        if now_ns - received <= CONTINUITY_TIMEOUTS * config.stale_timeout_ns:
            problem = reference_step_problem(newest_times, newest.arrays(), newest_heading,
                                             times, fields, heading, limits)
            if problem:
                return _reject('reference_jump', f'reference {problem}')
    state.reference_arrival = arrival
    state.windows = [(now_ns, window, times, heading)] + state.windows[:1]
    state.activation_hold = None            # the reference's source has taken over
    answer = None
    if state.pending is not None and window.covers(state.pending[0]):
        (t_ns, eta, eta_dot), state.pending = state.pending, None
        if now_ns - t_ns <= config.stale_timeout_ns:
            answer = Answer(t_ns, eta, eta_dot, window.values_at(t_ns))
    return Verdict(answer=answer)


def reference_at(state: AdmissionState, t_ns: int, now_ns: int,
                 config: Any) -> tuple[list[float], list[float], list[float]] | None:
    """The reference at ``t_ns`` from the newest window received within stale_timeout
    that covers it, or None."""
    window = _covering(state, t_ns, now_ns, config.stale_timeout_ns)
    return _held(state, None, now_ns) if window is None else window.values_at(t_ns)


def _covering(state: AdmissionState, t_ns: int, now_ns: int,
              timeout_ns: int) -> ReferenceWindow | None:
    return next((w for rx, w, *_ in state.windows
                 if now_ns - rx <= timeout_ns and w.covers(t_ns)), None)


def _answer_or_wait(state: AdmissionState, t_ns: int, eta: list[float],
                    eta_dot: tuple[float, ...], now_ns: int, config: Any) -> Answer | None:
    window = _covering(state, t_ns, now_ns, config.stale_timeout_ns)
    if window is None:
        held = _held(state, eta, now_ns)
        if held is not None:
            return Answer(t_ns, eta, eta_dot, held)
        state.pending = (t_ns, eta, eta_dot)      # answered when its reference comes
        return None
    return Answer(t_ns, eta, eta_dot, window.values_at(t_ns))
