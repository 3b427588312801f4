"""Desired trajectories (pure numpy): a registered scenario's path (``scenarios``: the
paper's circle and spiral, helix, waypoints, lawnmower, excite), and a quintic blend-in.

A trajectory maps time t (s, from its start) to a ReferenceSample: pose, rate and
acceleration in the world frame (NED), all analytic and C2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from auv_common.core.frames import wrap_angle
from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import choice, finite_scalar, finite_vector

from .profiles import smoothstep5  # noqa: F401 (re-exported)
from .scenarios import FloatPath, Path, all_scenarios, scenario_names, scenario_parameters
from .scenarios.waypoints import DEFAULT_WAYPOINTS  # noqa: F401 (re-exported)

SCENARIOS = scenario_names()
NO_BLEND = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Trajectory:
    """The path of scenario ``scenario``, optionally blended in from a start pose
    ``blend_from`` (at rest) over ``blend_time`` seconds (0: none)."""

    scenario: str
    path: Path
    blend_time: float = 0.0
    blend_from: tuple[float, ...] = NO_BLEND
    blend_psi_offset: float = field(init=False, repr=False, compare=False)
    _float_path: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        finite_scalar('blend_time', self.blend_time, low=0.0)
        object.__setattr__(self, 'blend_from', finite_vector('blend_from', self.blend_from, 4))
        object.__setattr__(self, '_float_path', isinstance(self.path, FloatPath))
        # the blend turns the shortest way from blend_from's yaw to the path's at t = 0; the
        # path's yaw is then offset by the whole turns (2 pi k) that makes it continuous
        d = self.path.sample(0.0).eta[3] - self.blend_from[3]
        object.__setattr__(self, 'blend_psi_offset',
                           2.0 * math.pi * round((d - wrap_angle(d)) / (2.0 * math.pi))
                           if self.blend_time > 0.0 else 0.0)

    @property
    def end_time(self) -> float | None:
        """When a path with an end (waypoints, lawnmower) comes to rest for good; None for
        the unbounded ones."""
        return getattr(self.path, 'end_time', None)


def build_trajectory(values: Mapping[str, Any]) -> Trajectory:
    """The trajectory of the node's parameter values (``scenario``, ``blend_time``,
    ``blend_from`` and every scenario's parameters). Every registered scenario's
    parameters are validated whatever the scenario (the node may switch at run time)."""
    name = choice('scenario', values['scenario'], scenario_names())
    paths = {s.name: s.build(values) for s in all_scenarios()}
    return Trajectory(scenario=name, path=paths[name], blend_time=values['blend_time'],
                      blend_from=tuple(values['blend_from']))


def make_trajectory(scenario: str = 'paper-circle', blend_time: float = 0.0,
                    blend_from: Sequence[float] = NO_BLEND, **values: Any) -> Trajectory:
    """:func:`build_trajectory` with the node's defaults for what is not given (keyword
    names are the node's parameter names)."""
    defaults = {spec.name: spec.default for spec in scenario_parameters()}
    unknown = set(values) - set(defaults)
    if unknown:
        raise ValueError(f'not a trajectory parameter: {", ".join(sorted(unknown))}')
    return build_trajectory({**defaults, **values, 'scenario': scenario,
                             'blend_time': blend_time, 'blend_from': blend_from})


def sample(p: Trajectory, t: float) -> ReferenceSample:
    """The desired state at time ``t`` (s since the trajectory's start), any scenario.

    With a blend-in of length T from pose p0 (at rest): eta_d = p0 + b(t/T) (path - p0),
    b the quintic smoothstep, so eta_d starts at p0 with zero rate and acceleration and
    joins the path at T with its pose, rate and acceleration (C2 throughout). The yaw
    turns the shortest way (at t = 0) and stays continuous: with a blend, the path's psi
    is reported minus ``blend_psi_offset`` (a multiple of 2 pi, the same heading).
    """
    path = p.path.sample(t)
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


def sample_values_at(p: Trajectory, t: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`sample_values` at every time of the ascending array ``t`` at once, as three
    (len(t), 4) arrays, through the float path's expressions evaluated on arrays; None
    when that is not how :func:`sample_values` samples every one of them (no float path,
    or a blend-in that still acts at the first time)."""
    if not p._float_path or len(t) == 0 or not (
            p.blend_time <= 0.0 or (t[0] >= p.blend_time and p.blend_psi_offset == 0.0)):
        return None
    rows = p.path.values(t, np)  # type: ignore[attr-defined]
    return tuple(np.stack(np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in row)),
                          axis=1) for row in rows)   # type: ignore[return-value]


def sample_values(p: Trajectory, t: float) -> tuple[Sequence[float], ...]:
    """:func:`sample` as three sequences of floats (eta_d, eta_d', eta_d''): the same
    numbers, without arrays where :func:`sample` returns a float path's sample as it is
    (the offline loop samples the reference at every step)."""
    if p._float_path and (p.blend_time <= 0.0
                          or (t >= p.blend_time and p.blend_psi_offset == 0.0)):
        return p.path.values(t)  # type: ignore[attr-defined]
    s = sample(p, t)
    return s.eta.tolist(), s.eta_dot.tolist(), s.eta_ddot.tolist()
