"""The desired state the controller tracks, and the window of samples it arrives in.

A trajectory publisher sends windows of samples on a fixed time grid (pose, rate and
acceleration, world frame). The controller looks up the sample at an odometry stamp:
exact on the grid (the lockstep case, bit-identical to the offline run), linear
interpolation between grid points otherwise (a real vehicle's odometry times).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from auv_common.core.frames import reference_fields, wrap_angle

# the numbers of a window point, per field, as a reference message carries them
FIELD_NAMES = ('translation', 'rotation', 'linear_velocity', 'angular_velocity',
               'linear_acceleration', 'angular_acceleration')


@dataclass(frozen=True)
class ReferenceSample:
    """eta_d, eta_d' and eta_d'' (world frame, [x, y, z, psi]) at one instant."""

    eta: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray


@dataclass(frozen=True)
class ReferenceWindow:
    """Samples at increasing absolute times ``t_ns`` (integer nanoseconds)."""

    t_ns: tuple[int, ...]
    samples: tuple[ReferenceSample, ...]
    frame_id: str = ''               # the frame of the message (the samples are NED)
    # the samples' numbers as (n, k) arrays by FIELD_NAMES (NED), when read from a message
    fields: Mapping[str, np.ndarray] | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if len(self.t_ns) != len(self.samples) or not self.t_ns:
            raise ValueError('reference window needs as many times as samples, at least one')
        if any(b <= a for a, b in zip(self.t_ns, self.t_ns[1:])):
            raise ValueError('reference window times must increase strictly')

    def arrays(self) -> Mapping[str, np.ndarray]:
        """The samples' numbers as (n, k) arrays by FIELD_NAMES: the checks of a whole
        window read these."""
        if self.fields is not None:
            return self.fields
        rows = [reference_fields(s.eta, s.eta_dot, s.eta_ddot) for s in self.samples]
        return {name: np.array([row[i] for row in rows], dtype=float)
                for i, name in enumerate(FIELD_NAMES)}

    @property
    def start_ns(self) -> int:
        return self.t_ns[0]

    @property
    def end_ns(self) -> int:
        return self.t_ns[-1]

    def covers(self, t_ns: int) -> bool:
        return self.t_ns[0] <= t_ns <= self.t_ns[-1]

    def values_at(self, t_ns: int) -> tuple[list[float], list[float], list[float]]:
        """:meth:`sample_at` as float lists (eta_d, eta_d', eta_d''), for the controller
        node's float path; a window that keeps its samples as floats (messages.py) gives
        them without making arrays."""
        i = bisect.bisect_left(self.t_ns, t_ns)
        if i < len(self.t_ns) and self.t_ns[i] == t_ns:
            values = getattr(self.samples, 'values', None)
            if values is not None:
                return values(i)
        s = self.sample_at(t_ns)
        return s.eta.tolist(), s.eta_dot.tolist(), s.eta_ddot.tolist()

    def sample_at(self, t_ns: int) -> ReferenceSample:
        """The sample at ``t_ns``: exact on a grid point, else linearly interpolated."""
        if not self.covers(t_ns):
            raise ValueError(f'time {t_ns} ns outside the reference window '
                             f'[{self.t_ns[0]}, {self.t_ns[-1]}] ns')
        i = bisect.bisect_left(self.t_ns, t_ns)
        if self.t_ns[i] == t_ns:
            return self.samples[i]
        a, b = self.samples[i - 1], self.samples[i]
        w = (t_ns - self.t_ns[i - 1]) / (self.t_ns[i] - self.t_ns[i - 1])
        eta = a.eta + w * (b.eta - a.eta)
        eta[3] = a.eta[3] + w * wrap_angle(b.eta[3] - a.eta[3])
        return ReferenceSample(eta, a.eta_dot + w * (b.eta_dot - a.eta_dot),
                               a.eta_ddot + w * (b.eta_ddot - a.eta_ddot))
