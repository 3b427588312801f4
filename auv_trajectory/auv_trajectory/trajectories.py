"""Desired trajectories (pure numpy): the paper's circle and spiral, and a quintic blend-in.

A trajectory maps time t (s, from its start) to a ReferenceSample: pose, rate and
acceleration in the world frame (NED), all analytic.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_adaptive_control.frames import wrap_angle
from auv_adaptive_control.reference import ReferenceSample
from auv_adaptive_control.validation import choice, finite_scalar, finite_vector

SCENARIOS = ('paper-circle', 'paper-spiral')


@dataclass(frozen=True)
class TrajectoryParams:
    """The paper's Case 1 / Case 2 family, optionally blended in from a start pose.

    circle:  x = R sin(w t), y = R cos(w t), z = depth,               psi = heading
    spiral:  x = R sin(w t), y = R cos(w t), z = depth0 + rate * t,   psi = heading
    The paper's values: R = 10 m, w = 0.01 rad/s, depth 10 m (circle), z = t (spiral),
    psi = pi/3.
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


def _paper_path(p: TrajectoryParams, t: float) -> ReferenceSample:
    r, w = p.radius, p.angular_rate
    sn, cs = math.sin(w * t), math.cos(w * t)
    if p.scenario == 'paper-circle':
        z, zd = p.depth, 0.0
    else:
        z, zd = p.spiral_start_depth + p.descent_rate * t, p.descent_rate
    return ReferenceSample(eta=np.array([r * sn, r * cs, z, p.heading]),
                           eta_dot=np.array([r * w * cs, -r * w * sn, zd, 0.0]),
                           eta_ddot=np.array([-r * w * w * sn, -r * w * w * cs, 0.0, 0.0]))


def smoothstep5(u: float) -> tuple[float, float, float]:
    """Quintic 10u^3 - 15u^4 + 6u^5 on [0, 1] and its first two derivatives in u."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def sample(p: TrajectoryParams, t: float) -> ReferenceSample:
    """The desired state at time ``t`` (s since the trajectory's start).

    With a blend-in of length T from pose p0 (at rest): eta_d = p0 + b(t/T) (path - p0),
    b the quintic smoothstep, so eta_d starts at p0 with zero rate and acceleration and
    joins the path at T with its pose, rate and acceleration (C2 throughout).
    """
    path = _paper_path(p, t)
    if p.blend_time <= 0.0 or t >= p.blend_time:
        return path
    big_t = p.blend_time
    b, db, ddb = smoothstep5(t / big_t)
    p0 = np.asarray(p.blend_from)
    gap = path.eta - p0
    gap[3] = wrap_angle(gap[3])
    eta = p0 + b * gap
    eta_dot = (db / big_t) * gap + b * path.eta_dot
    eta_ddot = (ddb / big_t ** 2) * gap + 2.0 * (db / big_t) * path.eta_dot + b * path.eta_ddot
    return ReferenceSample(eta=eta, eta_dot=eta_dot, eta_ddot=eta_ddot)
