"""Robust modifications of gradient adaptation (docs/control.md 5): none of them is in the
paper, each is a switch with a documented default.

- projection: after each update, every estimate is clipped to [low, high] x nominal
  (default [0.25, 2]); masses stay positive since low > 0. Bounded estimates whatever
  the noise.
- leakage (sigma-modification): theta' = -Gamma (Y^T s + sigma (theta - theta_prior)),
  theta_prior the initial estimate; bounded, at the price of a small bias.
- deadzone: no adaptation while |s| < delta (noise-level sliding errors carry no
  information); bounded if delta exceeds the noise-induced |s|.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_common.core.validation import choice, finite_scalar, finite_vector

MODES = ('none', 'projection', 'leakage', 'deadzone')
MAX_PROJECTION_FACTOR = 100.0


@dataclass(frozen=True)
class AdaptationParams:
    mode: str = 'none'
    low: tuple[float, ...] = ()          # per-parameter bounds (projection)
    high: tuple[float, ...] = ()
    sigma: float = 0.05
    deadzone: float = 0.01

    def __post_init__(self) -> None:
        choice('adaptation', self.mode, MODES)
        finite_scalar('leakage_sigma', self.sigma, low=0.0)
        finite_scalar('deadzone', self.deadzone, low=0.0)
        if len(self.low) != len(self.high):
            raise ValueError('projection bounds need as many lows as highs')
        for i, (lo, hi) in enumerate(zip(self.low, self.high)):
            if math.isnan(lo) or math.isnan(hi) or lo > hi:
                raise ValueError(f'projection bound {i}: low {lo} > high {hi}')

    @property
    def active(self) -> bool:
        """False when the gradient rate is used unmodified (mode ``none``)."""
        return self.mode != 'none'

    def project(self, theta: np.ndarray) -> np.ndarray:
        if self.mode != 'projection' or not self.low:
            return theta
        return np.clip(theta, self.low, self.high)

    def euler_values(self, theta: list[float], h: float, rate: list[float]) -> list[float]:
        """One Euler step theta + h rate on lists of floats, then :meth:`project` (the same
        numbers; a NaN stays NaN): the estimate's update at every sample, in one pass."""
        if self.mode != 'projection' or not self.low:
            return [t + h * r for t, r in zip(theta, rate)]
        # np.clip's numbers by comparisons (no min/max calls: 8 entries, every sample)
        return [lo if (v := t + h * r) < lo else (hi if v > hi else v)
                for t, r, lo, hi in zip(theta, rate, self.low, self.high)]

    def modify(self, rate: np.ndarray, out, gamma: np.ndarray, theta: np.ndarray,
               prior: np.ndarray) -> np.ndarray:
        if self.mode == 'leakage':
            return rate - self.sigma * gamma * (theta - prior)
        if self.mode == 'deadzone' and float(np.linalg.norm(out.e_rows)) < self.deadzone:
            return np.zeros_like(rate)
        return rate


def projection_bounds(nominal, factors) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """([low] x nominal, [high] x nominal); a parameter whose nominal value is 0 (e.g.
    the paper's zero linear sway damping Yv) gets [0, high x the mean nonzero nominal],
    so it too stays bounded."""
    lo, hi = finite_vector('projection_bounds', factors, 2, positive=True)
    if lo > hi:
        raise ValueError(f'projection_bounds low factor {lo} > high factor {hi}')
    if hi > MAX_PROJECTION_FACTOR:
        raise ValueError(f'projection_bounds high factor must be <= {MAX_PROJECTION_FACTOR:g}, '
                         f'got {hi}')
    nonzero = [abs(n) for n in nominal if n]
    fallback = hi * (sum(nonzero) / len(nonzero)) if nonzero else math.inf
    return (tuple(lo * abs(n) for n in nominal),
            tuple(hi * abs(n) if n else fallback for n in nominal))
