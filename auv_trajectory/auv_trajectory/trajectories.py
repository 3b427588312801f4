"""Desired trajectories (pure numpy): the paper's circle and spiral, the scenarios beyond
the paper (``paths``: helix, waypoints, lawnmower; ``excite``), and a quintic blend-in.

A trajectory maps time t (s, from its start) to a ReferenceSample: pose, rate and
acceleration in the world frame (NED), all analytic and C2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from auv_common.core.frames import wrap_angle
from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import choice, finite_scalar, finite_vector

from .excite import Excite
from .paths import Helix, Lawnmower, WaypointPath
from .profiles import smoothstep5

SCENARIOS = ('paper-circle', 'paper-spiral', 'helix', 'waypoints', 'lawnmower', 'excite')
# a square at 2 m depth and back, 40 s per side: [t, x, y, z] per waypoint
DEFAULT_WAYPOINTS = (0.0, 0.0, 0.0, 0.0, 40.0, 10.0, 0.0, 2.0, 80.0, 10.0, 10.0, 2.0,
                     120.0, 0.0, 10.0, 2.0, 160.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TrajectoryParams:
    """Every scenario's parameters, optionally blended in from a start pose.

    circle:  x = R sin(w t), y = R cos(w t), z = depth,               psi = heading
    spiral:  x = R sin(w t), y = R cos(w t), z = depth0 + rate * t,   psi = heading
    The paper's values: R = 10 m, w = 0.01 rad/s, depth 10 m (circle), z = t (spiral),
    psi = pi/3.
    helix: the spiral with the yaw along the horizontal tangent (paths.Helix);
    waypoints, lawnmower: paths.WaypointPath, paths.Lawnmower; excite: excite.Excite.
    The parameters of every scenario are validated whatever the scenario (the node may
    switch scenario at run time); ``path`` is the built path of the chosen one.
    """

    scenario: str = 'paper-circle'
    radius: float = 10.0
    angular_rate: float = 0.01
    depth: float = 10.0
    spiral_start_depth: float = 0.0
    descent_rate: float = 1.0
    heading: float = math.pi / 3.0
    blend_time: float = 0.0                       # 0: no blend-in
    blend_from: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    waypoints: tuple[float, ...] = DEFAULT_WAYPOINTS
    waypoint_turn_fraction: float = 0.25
    lawnmower_start: tuple[float, ...] = (0.0, 0.0, 0.0)
    lawnmower_heading: float = 0.0
    lawnmower_leg_length: float = 40.0
    lawnmower_spacing: float = 10.0
    lawnmower_legs: int = 4
    lawnmower_speed: float = 0.5
    excite_center: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    excite_amplitude: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    excite_frequency: float = 0.1
    ramp_time: float = 20.0                       # lawnmower and excite: ramp from rest
    path: Any = field(init=False, repr=False, compare=False)
    blend_psi_offset: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        choice('scenario', self.scenario, SCENARIOS)
        finite_scalar('radius', self.radius, low=0.0)
        finite_scalar('angular_rate', self.angular_rate)
        finite_scalar('depth', self.depth)
        finite_scalar('spiral_start_depth', self.spiral_start_depth)
        finite_scalar('descent_rate', self.descent_rate)
        finite_scalar('heading', self.heading)
        finite_scalar('blend_time', self.blend_time, low=0.0)
        object.__setattr__(self, 'blend_from', finite_vector('blend_from', self.blend_from, 4))
        paths = {
            'helix': Helix(radius=self.radius, angular_rate=self.angular_rate,
                           start_depth=self.spiral_start_depth,
                           descent_rate=self.descent_rate, heading=self.heading),
            'waypoints': WaypointPath(waypoints=tuple(self.waypoints),
                                      turn_fraction=self.waypoint_turn_fraction,
                                      heading=self.heading),
            'lawnmower': Lawnmower(start=tuple(self.lawnmower_start),
                                   heading=self.lawnmower_heading,
                                   leg_length=self.lawnmower_leg_length,
                                   spacing=self.lawnmower_spacing, legs=self.lawnmower_legs,
                                   speed=self.lawnmower_speed, ramp_time=self.ramp_time),
            'excite': Excite(center=tuple(self.excite_center),
                             amplitude=tuple(self.excite_amplitude),
                             frequency=self.excite_frequency, ramp_time=self.ramp_time),
        }
        object.__setattr__(self, 'waypoints', paths['waypoints'].waypoints)
        object.__setattr__(self, 'lawnmower_start', paths['lawnmower'].start)
        object.__setattr__(self, 'excite_center', paths['excite'].center)
        object.__setattr__(self, 'excite_amplitude', paths['excite'].amplitude)
        object.__setattr__(self, 'path', paths.get(self.scenario))
        # the blend turns the shortest way from blend_from's yaw to the path's at t = 0; the
        # path's yaw is then offset by the whole turns (2 pi k) that makes it continuous
        d = _path_sample(self, 0.0).eta[3] - self.blend_from[3]
        object.__setattr__(self, 'blend_psi_offset',
                           2.0 * math.pi * round((d - wrap_angle(d)) / (2.0 * math.pi))
                           if self.blend_time > 0.0 else 0.0)

    @property
    def end_time(self) -> float | None:
        """When a path with an end (waypoints, lawnmower) comes to rest for good; None for
        the unbounded ones."""
        return getattr(self.path, 'end_time', None)


def _paper_path_values(p: TrajectoryParams, t: float) -> tuple[tuple[float, ...], ...]:
    """(eta_d, eta_d', eta_d'') of the paper's circle or spiral, as floats."""
    r, w = p.radius, p.angular_rate
    sn, cs = math.sin(w * t), math.cos(w * t)
    if p.scenario == 'paper-circle':
        z, zd = p.depth, 0.0
    else:
        z, zd = p.spiral_start_depth + p.descent_rate * t, p.descent_rate
    return ((r * sn, r * cs, z, p.heading),
            (r * w * cs, -r * w * sn, zd, 0.0),
            (-r * w * w * sn, -r * w * w * cs, 0.0, 0.0))


def _paper_path(p: TrajectoryParams, t: float) -> ReferenceSample:
    rows = np.array(_paper_path_values(p, t))      # one array, three row views
    return ReferenceSample(eta=rows[0], eta_dot=rows[1], eta_ddot=rows[2])


def _path_sample(p: TrajectoryParams, t: float) -> ReferenceSample:
    return _paper_path(p, t) if p.path is None else p.path.sample(t)


def sample(p: TrajectoryParams, t: float) -> ReferenceSample:
    """The desired state at time ``t`` (s since the trajectory's start), any scenario.

    With a blend-in of length T from pose p0 (at rest): eta_d = p0 + b(t/T) (path - p0),
    b the quintic smoothstep, so eta_d starts at p0 with zero rate and acceleration and
    joins the path at T with its pose, rate and acceleration (C2 throughout). The yaw
    turns the shortest way (at t = 0) and stays continuous: with a blend, the path's psi
    is reported minus ``blend_psi_offset`` (a multiple of 2 pi, the same heading).
    """
    path = _path_sample(p, t)
    if p.blend_time <= 0.0:
        return path
    offset = p.blend_psi_offset
    if t >= p.blend_time:
        if offset == 0.0:
            return path
        eta = path.eta.copy()
        eta[3] -= offset
        return ReferenceSample(eta=eta, eta_dot=path.eta_dot, eta_ddot=path.eta_ddot)
    big_t = p.blend_time
    b, db, ddb = smoothstep5(t / big_t)
    p0 = np.asarray(p.blend_from)
    gap = path.eta - p0
    wrapped = wrap_angle(gap[3])        # + whole turns that keep it continuous in t
    gap[3] = wrapped + 2.0 * math.pi * round((gap[3] - offset - wrapped) / (2.0 * math.pi))
    eta = p0 + b * gap
    eta_dot = (db / big_t) * gap + b * path.eta_dot
    eta_ddot = (ddb / big_t ** 2) * gap + 2.0 * (db / big_t) * path.eta_dot + b * path.eta_ddot
    return ReferenceSample(eta=eta, eta_dot=eta_dot, eta_ddot=eta_ddot)


def sample_values(p: TrajectoryParams, t: float) -> tuple[Sequence[float], ...]:
    """:func:`sample` as three sequences of floats (eta_d, eta_d', eta_d''): the same
    numbers, without arrays where :func:`sample` returns the paper's path as it is (the
    lean offline engine samples the reference at every step)."""
    if p.path is None and (p.blend_time <= 0.0
                           or (t >= p.blend_time and p.blend_psi_offset == 0.0)):
        return _paper_path_values(p, t)
    s = sample(p, t)
    return s.eta.tolist(), s.eta_dot.tolist(), s.eta_ddot.tolist()
