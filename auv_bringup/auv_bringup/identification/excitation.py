"""How well a dive's data determine each parameter (pure numpy), said per parameter.

Two kinds of evidence. What the motion of each axis was (:class:`AxisMotion`): how far
its velocity and acceleration rose above the measurement noise, and whether its speed
took many values or stayed at one; and what the least-squares solution says: each
standard error against a scale of its kind (a mass against its value; a damping against
the axis' damping coefficient at the dive's top speed v, linear + quadratic v, the
quadratic term's error counted at v, so that a damping that is truly near zero is good
when the data bound it tightly; a bias against the RMS force on its axis). The motion
comes first: a least-squares error can be small for the wrong reason (the motion the
fit explains was driven by the water, not by the recorded wrench).

- ``good``: the axis moved and accelerated well above the noise, at many speeds (for a
  damping), and the standard error is within GOOD_RELATIVE of the scale;
- ``confounded``: the data cannot tell it apart from another parameter: linear from
  quadratic damping when the axis moved at nearly one speed (the spread of |speed| below
  MIN_SPEED_SPREAD of the top speed), or estimates that move together (|correlation| of
  at least CONFOUNDED_CORRELATION) with a standard error beyond GOOD_RELATIVE;
- ``weak``: the axis hardly moved or accelerated (less than MIN_SNR times the noise), or
  its standard error is beyond GOOD_RELATIVE with no single other parameter to blame;
- ``not_excited``: the data do not determine it at all (it lies in the regressor's null
  space, e.g. an axis that never moved in noise-free data).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .estimation import Solution
from .model import AXES, axis_of

GOOD_RELATIVE = 0.05
CONFOUNDED_CORRELATION = 0.9
MIN_SNR = 10.0
MIN_SPEED_SPREAD = 0.1
NULL_SHARE = 1e-6
STATUSES = ('good', 'confounded', 'weak', 'not_excited')


@dataclass(frozen=True)
class AxisMotion:
    """How one axis moved over the fitted data: its top speed (a high quantile of
    |velocity|), the spread of |velocity| (its standard deviation over the top speed),
    and the RMS velocity and filtered acceleration over their noise levels."""

    top_speed: float
    speed_spread: float
    velocity_snr: float
    acceleration_snr: float

    def as_dict(self) -> dict[str, float | None]:
        return {k: _finite(getattr(self, k)) for k in
                ('top_speed', 'speed_spread', 'velocity_snr', 'acceleration_snr')}


@dataclass(frozen=True)
class ParameterExcitation:
    status: str
    relative_std: float | None        # std / the scale of its kind (see the module)
    partner: str | None               # the parameter it is most correlated with
    correlation: float | None
    why: str

    def reason(self) -> str:
        return self.why

    def as_dict(self) -> dict[str, Any]:
        return {'status': self.status, 'relative_std': self.relative_std,
                'partner': self.partner, 'correlation': self.correlation,
                'reason': self.why}


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def _sibling(name: str) -> str:
    kind, axis = name.rsplit('_', 1)
    other = 'quadratic_damping' if kind == 'linear_damping' else 'linear_damping'
    return f'{other}_{axis}'


def assess(solution: Solution, names: Sequence[str], y: np.ndarray,
           motion: Sequence[AxisMotion]) -> dict[str, ParameterExcitation]:
    """Each parameter's excitation from the solution, the filtered wrench ``y`` (m, 4) it
    was solved for and each axis' motion."""
    values, std, cov = solution.values, solution.std, solution.covariance
    with np.errstate(invalid='ignore', divide='ignore'):
        corr = cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    force_rms = np.sqrt(np.mean(y ** 2, axis=0)) if len(y) else np.zeros(4)
    index = {n: i for i, n in enumerate(names)}
    top_speed = np.array([m.top_speed for m in motion])
    out: dict[str, ParameterExcitation] = {}
    for p, name in enumerate(names):
        axis = axis_of(name)
        m = motion[axis]
        others = [q for q in range(len(names)) if q != p]
        if solution.null[p] > NULL_SHARE or not np.isfinite(std[p]):
            partner = _null_partner(solution, p, others)
            partner_name = names[partner] if partner is not None else None
            out[name] = ParameterExcitation(
                'not_excited', None, partner_name, None,
                'not determined by the data' + (f' (only together with {partner_name})'
                                                if partner_name else ''))
            continue
        row = np.abs(np.nan_to_num(corr[p, others], nan=0.0))
        q = others[int(np.argmax(row))] if others else None
        rho = float(corr[p, q]) if q is not None and np.isfinite(corr[p, q]) else None
        error, scale = _error_and_scale(name, values, std[p], index, axis, top_speed,
                                        force_rms)
        relative = _finite(error / scale) if scale > 0.0 else None
        damping = name.startswith(('linear', 'quadratic'))
        mass = name.startswith(('mass', 'inertia'))
        if not name.startswith('bias') and m.velocity_snr < MIN_SNR:
            status, partner, why = 'weak', None, (
                f'its axis hardly moved (velocity {m.velocity_snr:.3g} x the noise)')
        elif mass and m.acceleration_snr < MIN_SNR:
            status, partner, why = 'weak', None, (
                f'its axis hardly accelerated ({m.acceleration_snr:.3g} x the noise)')
        elif damping and m.speed_spread < MIN_SPEED_SPREAD:
            sibling = _sibling(name)
            status, partner, why = 'confounded', sibling, (
                f'cannot be told apart from {sibling}: the {AXES[axis]} axis moved at '
                f'nearly one speed (|speed| spread {100 * m.speed_spread:.2g} % of '
                f'{m.top_speed:.3g})')
        elif relative is not None and relative <= GOOD_RELATIVE:
            status, partner, why = 'good', names[q] if q is not None else None, \
                'determined by the data'
        elif rho is not None and abs(rho) >= CONFOUNDED_CORRELATION:
            status, partner, why = 'confounded', names[q], (
                f'cannot be told apart from {names[q]} (correlation {rho:+.3f})')
        else:
            status, partner, why = 'weak', names[q] if q is not None else None, (
                'little excitation: its standard error is '
                + (f'{100 * relative:.3g} % of its scale' if relative is not None
                   else 'unbounded'))
        out[name] = ParameterExcitation(status, relative, partner,
                                        rho if partner == (names[q] if q is not None
                                                           else None) else None, why)
    return out


def _error_and_scale(name: str, values: np.ndarray, std: float, index: dict[str, int],
                     axis: int, top_speed: np.ndarray, force_rms: np.ndarray
                     ) -> tuple[float, float]:
    """(its error, the scale it is judged against), in the units of the scale."""
    if name.startswith('bias'):
        return std, float(force_rms[axis])
    if name.startswith(('mass', 'inertia')):
        return std, abs(float(values[index[name]]))
    suffix = name.rsplit('_', 1)[1]
    v = float(top_speed[axis])
    linear = abs(float(values[index[f'linear_damping_{suffix}']]))
    quadratic = abs(float(values[index[f'quadratic_damping_{suffix}']]))
    return (std * v if name.startswith('quadratic') else std), linear + quadratic * v


def _null_partner(solution: Solution, p: int, others: list[int]) -> int | None:
    """The other parameter that shares most of ``p``'s null-space direction, if any."""
    null_space = solution.null_space
    if not len(null_space) or not others:
        return None
    weight = np.abs(null_space[:, p])[:, None] * np.abs(null_space[:, others])
    share = weight.sum(axis=0)
    return others[int(np.argmax(share))] if np.max(share) > NULL_SHARE else None
