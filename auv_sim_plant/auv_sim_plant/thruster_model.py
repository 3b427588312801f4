"""Simulated thrusters (pure): setpoints (N) -> the thrust the thrusters give -> wrench.

Per thruster: the dead band (a setpoint smaller in magnitude than the layout's dead band
gives no thrust), the thrust curve (steady thrust = gain_forward x setpoint forward,
gain_reverse x setpoint in reverse: 1, 1 is a thruster exactly as the allocator assumes
it; other values are a thruster stronger or weaker one way than the other), the layout's
limits, and a first-order lag of time constant ``time_constant`` towards that steady
thrust. A failed thruster gives no thrust whatever it is told. The thrusts become the
6-DOF body wrench through the same geometry the allocator uses (thrusters.py).

Over a step the setpoint is held; the lag is integrated exactly, and the wrench applied
over the step is the one of the step's MEAN thrust, so an RK4 step with the wrench held
sees the impulse the lagged thrusters deliver.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_common.core.thrusters import ThrusterLayout
from auv_common.core.validation import finite_scalar

MAX_TIME_CONSTANT = 10.0      # s


@dataclass(frozen=True)
class ThrusterPlantParams:
    time_constant: float = 0.0          # s; 0: thrust follows the setpoint at once
    gain_forward: float = 1.0           # steady thrust per N of forward setpoint
    gain_reverse: float = 1.0           # ... of reverse setpoint
    failed: tuple[int, ...] = ()        # indices of thrusters that give no thrust

    def __post_init__(self) -> None:
        finite_scalar('thruster time_constant', self.time_constant, low=0.0,
                      high=MAX_TIME_CONSTANT)
        for key in ('gain_forward', 'gain_reverse'):
            finite_scalar(f'thruster {key}', getattr(self, key), low=0.0, high=2.0,
                          low_open=True)
        object.__setattr__(self, 'failed', tuple(int(i) for i in self.failed))


class ThrusterPlant:
    """The thrusters of ``layout`` with the imperfections of ``params``; ``thrust`` is
    the state (N per thruster)."""

    def __init__(self, layout: ThrusterLayout, params: ThrusterPlantParams = ThrusterPlantParams()
                 ) -> None:
        n = len(layout.thrusters)
        bad = [i for i in params.failed if not 0 <= i < n]
        if bad:
            raise ValueError(f'failed thruster indices {bad} outside 0..{n - 1} '
                             f'({", ".join(layout.names)})')
        self.layout, self.params = layout, params
        self.matrix = layout.full_matrix
        self.upper, self.lower = layout.max_forward, -layout.max_reverse
        self.dead_band = layout.dead_band
        self.working = np.ones(n)
        self.working[list(params.failed)] = 0.0
        self.thrust = np.zeros(n)

    def steady_thrust(self, setpoints) -> np.ndarray:
        """The thrust each thruster settles at for ``setpoints`` (N)."""
        s = np.asarray(setpoints, dtype=float)
        if s.shape != self.upper.shape or not np.all(np.isfinite(s)):
            raise ValueError(f'setpoints must be {len(self.upper)} finite numbers, got '
                             f'{setpoints!r}')
        s = np.where(np.abs(s) < self.dead_band, 0.0, s)
        t = np.where(s >= 0.0, self.params.gain_forward * s, self.params.gain_reverse * s)
        return np.clip(t, self.lower, self.upper) * self.working

    def step(self, setpoints, dt: float) -> np.ndarray:
        """Advance the thrust over ``dt`` with ``setpoints`` held; returns the 6-DOF body
        wrench [X, Y, Z, K, M, N] of the mean thrust over the step."""
        target = self.steady_thrust(setpoints)
        tc = self.params.time_constant
        if tc == 0.0:
            self.thrust = target
            return self.matrix @ target
        decay = math.exp(-dt / tc)
        gap = self.thrust - target
        mean = target + gap * (tc / dt) * (1.0 - decay)
        self.thrust = target + gap * decay
        return self.matrix @ mean
