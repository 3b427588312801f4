"""A path placed at the vehicle and started from rest, and a hold (pure).

On a vehicle the scenario's path is not flown where its numbers say (the paper's circle
10 m from the origin at 10 m depth) but from where the vehicle is: :class:`Placed` moves
and turns the path so that its start lies on the vehicle's pose and its start heading on
the vehicle's heading. :class:`Timed` then runs the path on a clock of its own whose rate
ramps from 0 to 1 (a start) or from its rate down to 0 (a stop) with the quintic
smoothstep: the reference stays on the path's geometry, starts at rest and comes to rest,
continuous in pose, rate and acceleration. The ramp is long enough for the motion limits
(:func:`ramp_time`); a path that moves faster than they allow is refused with the reason.

Samplers map trajectory time t (s) to a ReferenceSample (world frame NED), like the
trajectory node's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import finite_scalar, finite_vector

from .profiles import smoothstep5, smoothstep5_integral

Sampler = Callable[[float], ReferenceSample]
# the largest slope of smoothstep5 (at u = 1/2): the peak clock acceleration of a ramp
# of T seconds is SMOOTHSTEP_PEAK_SLOPE / T
SMOOTHSTEP_PEAK_SLOPE = 1.875
MIN_RAMP_S = 1.0
# how far ahead, and how finely, a path without an end is checked against the limits
CHECK_HORIZON_S = 600.0
CHECK_STEP_S = 0.05
LIMIT_KEYS = ('max_speed', 'max_acceleration', 'max_yaw_rate', 'max_yaw_acceleration')


@dataclass(frozen=True)
class MotionLimits:
    """What a started or stopped path may ask of the vehicle: speed (m/s), acceleration
    (m/s^2), yaw rate (rad/s) and yaw acceleration (rad/s^2)."""

    max_speed: float = 0.5
    max_acceleration: float = 0.2
    max_yaw_rate: float = 0.5
    max_yaw_acceleration: float = 0.5

    def __post_init__(self) -> None:
        for key in LIMIT_KEYS:
            object.__setattr__(self, key, finite_scalar(key, getattr(self, key), low=0.0,
                                                        low_open=True, high=100.0))


@dataclass(frozen=True)
class Hold:
    """The reference at rest on ``eta`` = [x, y, z, psi]."""

    eta: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, 'eta', finite_vector('hold pose', self.eta, 4))

    def __call__(self, t: float) -> ReferenceSample:
        return ReferenceSample(eta=np.array(self.eta), eta_dot=np.zeros(4),
                               eta_ddot=np.zeros(4))


@dataclass(frozen=True)
class Placed:
    """``path`` (a function of path time) moved and turned about the vertical so that its
    pose at path time 0 lies on ``at`` = [x, y, z, psi]: positions relative to the start,
    rotated by the heading difference; rates and accelerations rotated alike."""

    path: Sampler
    at: tuple[float, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, 'at', finite_vector('vehicle pose', self.at, 4))
        start = self.path(0.0).eta
        object.__setattr__(self, '_start', np.array(start, dtype=float))
        turn = self.at[3] - float(start[3])
        object.__setattr__(self, '_turn', (math.cos(turn), math.sin(turn), turn))

    def __call__(self, s: float) -> ReferenceSample:
        p = self.path(s)
        c, sn, turn = self._turn          # type: ignore[attr-defined]
        d = p.eta - self._start          # type: ignore[attr-defined]
        eta = np.array([self.at[0] + c * d[0] - sn * d[1], self.at[1] + sn * d[0] + c * d[1],
                        self.at[2] + d[2], p.eta[3] + turn])
        return ReferenceSample(eta=eta, eta_dot=_turned(p.eta_dot, c, sn),
                               eta_ddot=_turned(p.eta_ddot, c, sn))


def _turned(vec: np.ndarray, c: float, s: float) -> np.ndarray:
    return np.array([c * vec[0] - s * vec[1], s * vec[0] + c * vec[1], vec[2], vec[3]])


@dataclass(frozen=True)
class PathClock:
    """Path time s(t): s0 at trajectory time t0, its rate going from r0 to r1 over
    ``ramp`` seconds as the quintic smoothstep (r0 before t0, r1 after the ramp)."""

    t0: float
    s0: float
    r0: float
    r1: float
    ramp: float

    def at(self, t: float) -> tuple[float, float, float]:
        """(s, ds/dt, d2s/dt2) at trajectory time ``t``."""
        tau = t - self.t0
        dr = self.r1 - self.r0
        if tau <= 0.0:
            return self.s0 + self.r0 * tau, self.r0, 0.0
        if tau >= self.ramp:
            return (self.s0 + self.r0 * self.ramp + 0.5 * dr * self.ramp
                    + self.r1 * (tau - self.ramp), self.r1, 0.0)
        u = tau / self.ramp
        b, db, _ = smoothstep5(u)
        return (self.s0 + self.r0 * tau + dr * self.ramp * smoothstep5_integral(u),
                self.r0 + dr * b, dr * db / self.ramp)


@dataclass(frozen=True)
class Timed:
    """``base`` (a function of path time) run on ``clock``: eta(t) = base(s(t)),
    eta' = base' s', eta'' = base'' s'^2 + base' s''."""

    base: Sampler
    clock: PathClock
    end_time: float | None = None      # path time at which the base rests for good

    def __call__(self, t: float) -> ReferenceSample:
        s, rate, accel = self.clock.at(t)
        b = self.base(s)
        return ReferenceSample(eta=b.eta, eta_dot=b.eta_dot * rate,
                               eta_ddot=b.eta_ddot * rate * rate + b.eta_dot * accel)

    def at_rest(self, t: float) -> bool:
        """True once the reference no longer moves: stopped, or at the end of its path."""
        if self.clock.r1 == 0.0 and t >= self.clock.t0 + self.clock.ramp:
            return True
        return self.end_time is not None and self.clock.at(t)[0] >= self.end_time


@dataclass(frozen=True)
class Extremes:
    """The largest speed, acceleration, yaw rate and yaw acceleration of a path."""

    speed: float
    acceleration: float
    yaw_rate: float
    yaw_acceleration: float


def path_extremes(path: Sampler, end_time: float | None = None,
                  horizon: float = CHECK_HORIZON_S, step: float = CHECK_STEP_S,
                  values: Callable | None = None) -> Extremes:
    """The extremes of ``path`` sampled every ``step`` s up to its ``end_time`` (or
    ``horizon`` s for a path without an end). ``values``: the path's float form over
    numpy arrays (a FloatPath's ``values``), which samples every time at once."""
    span = horizon if end_time is None else min(end_time, horizon)
    times = np.arange(int(math.ceil(span / step)) + 1) * step
    if values is not None:
        _, rate, accel = (np.stack(np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                         for v in row)), axis=1)
                          for row in values(times, np))
    else:
        rows = [path(t) for t in times]
        rate = np.array([r.eta_dot for r in rows])
        accel = np.array([r.eta_ddot for r in rows])
    return Extremes(speed=float(np.linalg.norm(rate[:, :3], axis=1).max()),
                    acceleration=float(np.linalg.norm(accel[:, :3], axis=1).max()),
                    yaw_rate=float(np.abs(rate[:, 3]).max()),
                    yaw_acceleration=float(np.abs(accel[:, 3]).max()))


def ramp_time(extremes: Extremes, limits: MotionLimits) -> float:
    """The shortest ramp (s, at least MIN_RAMP_S) with which a path of these extremes,
    started from rest or stopped, stays within ``limits``; ValueError with the reason
    when the path itself does not.

    On a ramp of T s the clock's acceleration peaks at SMOOTHSTEP_PEAK_SLOPE / T, so the
    acceleration is at most a_path + v_path SMOOTHSTEP_PEAK_SLOPE / T (and likewise for
    yaw); the speed is at most the path's."""
    ramp = MIN_RAMP_S
    for rate, accel, rate_key, accel_key, unit in (
            (extremes.speed, extremes.acceleration, 'max_speed', 'max_acceleration', 'm/s'),
            (extremes.yaw_rate, extremes.yaw_acceleration, 'max_yaw_rate',
             'max_yaw_acceleration', 'rad/s')):
        max_rate, max_accel = getattr(limits, rate_key), getattr(limits, accel_key)
        if rate > max_rate:
            raise ValueError(f'the path moves at up to {rate:.3g} {unit}, above {rate_key} '
                             f'{max_rate:g} {unit}: slow the path down or raise the limit')
        if accel >= max_accel:
            raise ValueError(f'the path accelerates at up to {accel:.3g} {unit}/s, not below '
                             f'{accel_key} {max_accel:g} {unit}/s: slow the path down or '
                             'raise the limit')
        if rate > 0.0:
            ramp = max(ramp, SMOOTHSTEP_PEAK_SLOPE * rate / (max_accel - accel))
    return ramp


def started(path: Sampler, vehicle: tuple[float, ...], t0: float, ramp: float,
            end_time: float | None = None) -> Timed:
    """``path`` placed at the pose ``vehicle`` and started from rest at trajectory time
    ``t0``, its clock ramping to full rate over ``ramp`` s."""
    return Timed(base=Placed(path, tuple(vehicle)), clock=PathClock(t0, 0.0, 0.0, 1.0, ramp),
                 end_time=end_time)


def stopped(running: Timed, t0: float) -> Timed:
    """``running`` brought to rest along its path from trajectory time ``t0``, over the
    ramp it was started with (scaled by its rate at t0: never harder than the start)."""
    s, rate, _ = running.clock.at(t0)
    ramp = max(running.clock.ramp * rate, 1e-3)
    return Timed(base=running.base, clock=PathClock(t0, s, rate, 0.0, ramp),
                 end_time=running.end_time)
