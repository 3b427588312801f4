"""Geometric trajectories beyond the paper (pure numpy): timed waypoints, a helix and a
lawnmower survey, each with the yaw along the path. Every one is C2: pose, rate and
acceleration (yaw included) are continuous, and all three are analytic.

A path is a frozen dataclass, validated on construction, whose ``sample(t)`` gives the
ReferenceSample (world frame NED, psi continuous, not wrapped) at time t (s).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from auv_common.core.frames import wrap_angle
from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import finite_scalar, finite_vector

from .profiles import (
    TURN_ACROSS,
    TURN_ALONG,
    heading_of,
    poly_derivatives,
    smoothstep5,
    smoothstep5_integral,
)

# A horizontal move shorter than this has no direction: the heading is held.
MIN_HORIZONTAL_MOVE = 1e-6      # m


def _at_rest(pos, psi: float) -> ReferenceSample:
    return ReferenceSample(eta=np.array([*pos, psi], dtype=float), eta_dot=np.zeros(4),
                           eta_ddot=np.zeros(4))


@dataclass(frozen=True)
class WaypointPath:
    """Timed waypoints joined by rest-to-rest quintic segments, yaw along the path.

    ``waypoints`` = [t0, x0, y0, z0, t1, x1, y1, z1, ...] (s, m), t strictly increasing,
    at least two points. Segment i runs from point i at t_i (at rest) to point i+1 at
    t_i+1 (at rest): p = p_i + b((t - t_i) / T_i) (p_i+1 - p_i), b the quintic smoothstep,
    so every waypoint is reached at its time with zero rate and acceleration. Before t0
    the reference rests at point 0, after the last time at the last point.

    Yaw: along a straight rest-to-rest segment the direction of motion atan2(y', x') is
    the chord's heading, constant; at a waypoint the speed is zero and the direction is
    undefined. So the yaw is the chord heading of each segment (shortest turn from the
    previous one), held at the last valid heading for a segment without horizontal motion
    (a pure depth change or a dwell; the first valid heading before any horizontal motion,
    ``heading`` if there is none), and it turns from one heading to the next with a quintic
    over +-turn_fraction x the shorter adjacent segment's duration around the waypoint,
    while the vehicle is slow. psi is C2.
    """

    waypoints: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 40.0, 10.0, 0.0, 2.0)
    turn_fraction: float = 0.25
    heading: float = 0.0
    _times: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _points: np.ndarray = field(init=False, repr=False, compare=False)
    _headings: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _half_turn: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        flat = self.waypoints
        n = len(flat) // 4 if len(flat) % 4 == 0 else 0
        if n < 2:
            raise ValueError('waypoints must be a flat list [t0, x0, y0, z0, t1, x1, y1, z1, '
                             f'...] of at least 2 points, got {len(flat)} numbers')
        flat = finite_vector('waypoints', flat, 4 * n)
        object.__setattr__(self, 'waypoints', flat)
        finite_scalar('waypoint_turn_fraction', self.turn_fraction, low=0.0, high=0.5,
                      low_open=True)
        finite_scalar('heading', self.heading)
        times = flat[0::4]
        for i in range(1, n):
            if times[i] <= times[i - 1]:
                raise ValueError(f'waypoints times must increase strictly: t{i} = {times[i]} '
                                 f'after t{i - 1} = {times[i - 1]}')
        points = np.array([flat[4 * i + 1:4 * i + 4] for i in range(n)])
        chord = np.diff(points, axis=0)
        raw = [math.atan2(c[1], c[0]) if math.hypot(c[0], c[1]) > MIN_HORIZONTAL_MOVE
               else None for c in chord]
        valid = [h for h in raw if h is not None]
        headings, last = [], (valid[0] if valid else self.heading)
        for h in raw:
            if h is not None:
                last = last + wrap_angle(h - last)       # shortest turn, continuous value
            headings.append(last)
        durations = np.diff(times)
        half = [0.0] + [self.turn_fraction * min(durations[j - 1], durations[j])
                        for j in range(1, n - 1)] + [0.0]
        object.__setattr__(self, '_times', tuple(times))
        object.__setattr__(self, '_points', points)
        object.__setattr__(self, '_headings', tuple(headings))
        object.__setattr__(self, '_half_turn', tuple(half))

    @property
    def end_time(self) -> float:
        return self._times[-1]

    def _yaw(self, i: int, t: float) -> tuple[float, float, float]:
        """Yaw on segment i: its heading, or the turn around its first or last waypoint."""
        h = self._headings
        for j, a, b in ((i, h[i - 1] if i > 0 else h[i], h[i]),
                        (i + 1, h[i], h[i + 1] if i + 1 < len(h) else h[i])):
            half = self._half_turn[j]
            if half > 0.0 and abs(t - self._times[j]) < half and a != b:
                s, ds, dds = smoothstep5((t - self._times[j] + half) / (2.0 * half))
                return (a + s * (b - a), ds * (b - a) / (2.0 * half),
                        dds * (b - a) / (2.0 * half) ** 2)
        return h[i], 0.0, 0.0

    def sample(self, t: float) -> ReferenceSample:
        times = self._times
        if t <= times[0]:
            return _at_rest(self._points[0], self._headings[0])
        if t >= times[-1]:
            return _at_rest(self._points[-1], self._headings[-1])
        i = bisect.bisect_right(times, t) - 1
        big_t = times[i + 1] - times[i]
        b, db, ddb = smoothstep5((t - times[i]) / big_t)
        gap = self._points[i + 1] - self._points[i]
        psi, psi_dot, psi_ddot = self._yaw(i, t)
        return ReferenceSample(eta=np.array([*(self._points[i] + b * gap), psi]),
                               eta_dot=np.array([*(db / big_t * gap), psi_dot]),
                               eta_ddot=np.array([*(ddb / big_t ** 2 * gap), psi_ddot]))


@dataclass(frozen=True)
class Helix:
    """x = R sin(w t), y = R cos(w t) (the paper's circle), z = z0 + rate t, yaw along the
    horizontal tangent: psi = -w t (w > 0) or pi - w t (w < 0), psi' = -w. With R w = 0
    there is no horizontal motion and psi = ``heading``."""

    radius: float = 10.0
    angular_rate: float = 0.01
    start_depth: float = 0.0
    descent_rate: float = 1.0
    heading: float = 0.0

    def __post_init__(self) -> None:
        finite_scalar('radius', self.radius, low=0.0)
        finite_scalar('angular_rate', self.angular_rate)
        finite_scalar('spiral_start_depth', self.start_depth)
        finite_scalar('descent_rate', self.descent_rate)
        finite_scalar('heading', self.heading)

    def sample(self, t: float) -> ReferenceSample:
        r, w = self.radius, self.angular_rate
        sn, cs = math.sin(w * t), math.cos(w * t)
        if r * w == 0.0:
            psi, psi_dot = self.heading, 0.0
        else:
            psi, psi_dot = (0.0 if w > 0.0 else math.pi) - w * t, -w
        return ReferenceSample(
            eta=np.array([r * sn, r * cs, self.start_depth + self.descent_rate * t, psi]),
            eta_dot=np.array([r * w * cs, -r * w * sn, self.descent_rate, psi_dot]),
            eta_ddot=np.array([-r * w * w * sn, -r * w * w * cs, 0.0, 0.0]))


@dataclass(frozen=True)
class Lawnmower:
    """A survey: ``legs`` straight legs of ``leg_length`` at ``speed``, the first from
    ``start`` along ``heading``, each next one ``spacing`` to starboard (negative: to
    port) in the opposite direction, at constant depth, yaw along the path.

    The run starts at rest: the speed ramps up along the first leg (s' = V b(t/T_r),
    T_r = ``ramp_time``, covering V T_r / 2), and down to rest at the end of the last one,
    where the reference then stays. The legs are joined by septic Hermite U-turns (zero
    acceleration and jerk at both ends, so pose and yaw are C2; the speed stays within
    0.89..1 V over the turn, which takes 35 |spacing| / (16 V) s and reaches 0.34 V T
    beyond the leg's end). The yaw is the direction of motion, atan2(y', x'), throughout.
    """

    start: tuple[float, ...] = (0.0, 0.0, 0.0)
    heading: float = 0.0
    leg_length: float = 40.0
    spacing: float = 10.0
    legs: int = 4
    speed: float = 0.5
    ramp_time: float = 20.0
    _pieces: tuple = field(init=False, repr=False, compare=False)
    _starts: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'start', finite_vector('lawnmower_start', self.start, 3))
        finite_scalar('lawnmower_heading', self.heading)
        finite_scalar('lawnmower_leg_length', self.leg_length, low=0.0, low_open=True)
        spacing = finite_scalar('lawnmower_spacing', self.spacing)
        if spacing == 0.0 and self.legs > 1:
            raise ValueError('lawnmower_spacing must not be 0 with more than one leg')
        if isinstance(self.legs, bool) or not isinstance(self.legs, int) or self.legs < 1:
            raise ValueError(f'lawnmower_legs must be an integer >= 1, got {self.legs!r}')
        finite_scalar('lawnmower_speed', self.speed, low=0.0, low_open=True)
        finite_scalar('ramp_time', self.ramp_time, low=0.0, low_open=True)
        if self.speed * self.ramp_time > self.leg_length:
            raise ValueError(f'lawnmower_leg_length ({self.leg_length} m) must be at least '
                             f'lawnmower_speed x ramp_time ({self.speed * self.ramp_time} m), '
                             'the distance of the ramps')
        self._plan()

    def _plan(self) -> None:
        h, v, ramp, length = self.heading, self.speed, self.ramp_time, self.leg_length
        d0 = np.array([math.cos(h), math.sin(h)])
        side = math.copysign(1.0, self.spacing)
        across = side * np.array([-math.sin(h), math.cos(h)])     # starboard x sign
        t, pos = 0.0, np.array(self.start[:2])
        pieces = []
        for k in range(self.legs):
            d = d0 if k % 2 == 0 else -d0
            psi = h if k % 2 == 0 else h + side * math.pi
            ramp_in, ramp_out = k == 0, k == self.legs - 1
            dur = length / v + 0.5 * ramp * (ramp_in + ramp_out)
            pieces.append((t, 'leg', (pos.copy(), d, psi, dur, ramp_in, ramp_out)))
            t, pos = t + dur, pos + length * d
            if k + 1 < self.legs:
                dur = 35.0 * abs(self.spacing) / (16.0 * v)
                pieces.append((t, 'turn', (pos.copy(), d, across, h + side * 0.5 * math.pi,
                                           dur)))
                t, pos = t + dur, pos + abs(self.spacing) * across
        pieces.append((t, 'end', (pos.copy(), h if self.legs % 2 else h + side * math.pi)))
        object.__setattr__(self, '_pieces', tuple(pieces))
        object.__setattr__(self, '_starts', tuple(p[0] for p in pieces))

    @property
    def end_time(self) -> float:
        return self._starts[-1]

    def _leg(self, tl: float, dur: float, ramp_in: bool, ramp_out: bool):
        """Distance along the leg and its two derivatives, tl s after the leg's start."""
        v, ramp = self.speed, self.ramp_time
        if ramp_in and tl < ramp:
            b, db, _ = smoothstep5(tl / ramp)
            return v * ramp * smoothstep5_integral(tl / ramp), v * b, v * db / ramp
        if ramp_out and tl > dur - ramp:
            u = (dur - tl) / ramp
            b, db, _ = smoothstep5(u)
            return self.leg_length - v * ramp * smoothstep5_integral(u), v * b, -v * db / ramp
        return (0.5 * v * ramp if ramp_in else 0.0) + v * (tl - (ramp if ramp_in else 0.0)), \
            v, 0.0

    def sample(self, t: float) -> ReferenceSample:
        z = self.start[2]
        t = max(t, 0.0)
        t0, kind, data = self._pieces[bisect.bisect_right(self._starts, t) - 1]
        if kind == 'end':
            pos, psi = data
            return _at_rest((pos[0], pos[1], z), psi)
        if kind == 'leg':
            pos, d, psi, dur, ramp_in, ramp_out = data
            s, sd, sdd = self._leg(t - t0, dur, ramp_in, ramp_out)
            p, vel, acc = pos + s * d, sd * d, sdd * d
            yaw = (psi, 0.0, 0.0)
        else:
            pos, d, across, mid, dur = data
            u = (t - t0) / dur
            a = poly_derivatives(TURN_ALONG, u, 3)
            c = poly_derivatives(TURN_ACROSS, u, 3)
            along = self.speed * dur      # TURN_ALONG' = +-1 at the ends: speed V
            width = abs(self.spacing)
            p = pos + along * a[0] * d + width * c[0] * across
            vel, acc, jerk = ((along * a[n] * d + width * c[n] * across) / dur ** n
                              for n in (1, 2, 3))
            yaw = heading_of(vel, acc, jerk, mid)
        return ReferenceSample(eta=np.array([p[0], p[1], z, yaw[0]]),
                               eta_dot=np.array([vel[0], vel[1], 0.0, yaw[1]]),
                               eta_ddot=np.array([acc[0], acc[1], 0.0, yaw[2]]))
