"""Zero-phase kernel filtering of sampled signals (pure numpy): the smoothed value of a
signal, the smoothed value of its derivative, and the smoothed value of a piecewise-
constant input, all through one symmetric kernel.

The kernel is the triweight h(s) = 35/(32 T) (1 - (s/T)^2)^3 on [-T, T] (unit area, its
first two derivatives zero at the ends). For a signal x, (h * x)'(t) = (h' * x)(t):
filtering the equation of motion with h gives an equation between filtered quantities
that holds exactly, with the acceleration replaced by h' * nu. No measured signal is
differentiated, the noise is averaged over 2 T, and because h is symmetric nothing is
delayed (zero phase). Sampled signals are integrated by the trapezoid rule (accurate:
the integrand and its first derivatives vanish at the kernel's ends); a piecewise-
constant input (a command held until the next one) is integrated exactly through the
kernel's cumulative integral.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_C = 35.0 / 32.0
CHUNK = 4096            # evaluation times per block (bounds the memory of one block)


def kernel(s: np.ndarray, half_width: float) -> np.ndarray:
    """h(s): the triweight kernel of half-width T (1/s)."""
    u = np.clip(np.asarray(s, dtype=float) / half_width, -1.0, 1.0)
    return _C / half_width * (1.0 - u * u) ** 3


def kernel_derivative(s: np.ndarray, half_width: float) -> np.ndarray:
    """h'(s) (1/s^2)."""
    u = np.clip(np.asarray(s, dtype=float) / half_width, -1.0, 1.0)
    return -6.0 * _C / half_width ** 2 * u * (1.0 - u * u) ** 2


def kernel_integral(s: np.ndarray, half_width: float) -> np.ndarray:
    """H(s) = integral of h from -inf to s: 0 below -T, 1 above T."""
    u = np.clip(np.asarray(s, dtype=float) / half_width, -1.0, 1.0)
    v = u * u
    return 0.5 + _C * u * (1.0 + v * (-1.0 + v * (0.6 - v / 7.0)))


def derivative_noise_gain(half_width: float, spacing: float) -> float:
    """The standard deviation of (h' * x) for white noise of unit standard deviation on
    samples ``spacing`` s apart: sqrt(spacing * integral of h'^2)."""
    # integral of u^2 (1 - u^2)^4 over [-1, 1], expanded term by term
    moment = 2.0 * (1.0 / 3.0 - 4.0 / 5.0 + 6.0 / 7.0 - 4.0 / 9.0 + 1.0 / 11.0)
    return float(np.sqrt(spacing * 36.0 * _C ** 2 * moment / half_width ** 3))


@dataclass(frozen=True)
class KernelFilter:
    """The filter of half-width ``half_width`` (s) evaluated at times ``at`` (s)."""

    half_width: float
    at: np.ndarray

    def __post_init__(self) -> None:
        if not (np.isfinite(self.half_width) and self.half_width > 0.0):
            raise ValueError(f'half_width must be > 0 s, got {self.half_width}')

    def samples(self, t: np.ndarray, x: np.ndarray, derivative: bool = False) -> np.ndarray:
        """(h * x)(at), or (h' * x)(at) = (h * x')(at), of the signal sampled as ``x``
        (n, k) at the ascending times ``t`` (n,), trapezoid rule; (len(at), k)."""
        t = np.asarray(t, dtype=float)
        x = np.asarray(x, dtype=float).reshape(len(t), -1)
        weights = np.empty_like(t)              # trapezoid weights of irregular samples
        if len(t) > 1:
            weights[1:-1] = 0.5 * (t[2:] - t[:-2])
            weights[0], weights[-1] = 0.5 * (t[1] - t[0]), 0.5 * (t[-1] - t[-2])
        else:
            weights[:] = 0.0
        shape = kernel_derivative if derivative else kernel
        return self._apply(t, lambda block, s: shape(s, self.half_width) * weights[block],
                           x)

    def held(self, t: np.ndarray, x: np.ndarray, end: float) -> np.ndarray:
        """(h * x)(at) of the piecewise-constant signal that takes the value x[k] from
        t[k] to t[k + 1] (the last one until ``end``), exactly; (len(at), k)."""
        t = np.asarray(t, dtype=float)
        x = np.asarray(x, dtype=float).reshape(len(t), -1)
        t_next = np.append(t[1:], max(end, t[-1]) if len(t) else end)
        T = self.half_width

        def weights(block: np.ndarray, s: np.ndarray) -> np.ndarray:
            # s = at - t[k]: the share of the kernel over [t[k], t[k + 1]]
            s_next = s - (t_next[block] - t[block])
            return kernel_integral(s, T) - kernel_integral(s_next, T)
        return self._apply(t, weights, x, reach_back=np.max(t_next - t, initial=0.0))

    def _apply(self, t: np.ndarray, weights, x: np.ndarray,
               reach_back: float = 0.0) -> np.ndarray:
        """sum_i weights(i, at - t_i) x_i over the samples within the kernel's reach of
        each evaluation time, in blocks of evaluation times."""
        at = np.asarray(self.at, dtype=float)
        out = np.zeros((len(at), x.shape[1]))
        if not len(t) or not len(at):
            return out
        T = self.half_width
        lo = np.searchsorted(t, at - T - reach_back, side='left')
        hi = np.searchsorted(t, at + T, side='right')
        for start in range(0, len(at), CHUNK):
            rows = slice(start, start + CHUNK)
            first, width = lo[rows], int(np.max(hi[rows] - lo[rows], initial=0))
            if width == 0:
                continue
            idx = first[:, None] + np.arange(width)[None, :]
            valid = idx < hi[rows][:, None]
            idx = np.minimum(idx, len(t) - 1)
            w = np.where(valid, weights(idx, at[rows, None] - t[idx]), 0.0)
            out[rows] = np.einsum('jb,jbk->jk', w, x[idx])
        return out
