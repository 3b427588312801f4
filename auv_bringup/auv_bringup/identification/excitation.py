"""How well a dive's data determine each parameter (pure numpy), said per parameter:

- ``good``: its standard error is within GOOD_RELATIVE of a scale of its kind: a mass
  its value; a damping the axis' whole damping coefficient at the dive's typical top
  speed v (linear + quadratic v, the quadratic term's error counted at v), so that a
  damping that is truly near zero (a vehicle's linear sway damping) is good when the data
  bound it tightly; a bias the RMS force on its axis;
- ``confounded``: not good, and its estimate moves with another one's (|correlation| of
  the two estimates at least CONFOUNDED_CORRELATION): the data cannot tell the two apart,
  for example linear from quadratic damping when an axis moved at one speed only;
- ``weak``: not good, and no single other parameter to blame: the axis moved too little;
- ``not_excited``: the data do not determine it at all (it lies in the regressor's null
  space, e.g. an axis that never moved).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .estimation import Solution
from .model import axis_of

GOOD_RELATIVE = 0.05
CONFOUNDED_CORRELATION = 0.9
NULL_SHARE = 1e-6
STATUSES = ('good', 'confounded', 'weak', 'not_excited')


@dataclass(frozen=True)
class ParameterExcitation:
    status: str
    relative_std: float | None        # std / the scale of its kind (see the module)
    partner: str | None               # the parameter it is most correlated with
    correlation: float | None

    def reason(self) -> str:
        if self.status == 'good':
            return 'determined by the data'
        if self.status == 'not_excited':
            return ('not determined by the data' + (f' (only together with {self.partner})'
                                                    if self.partner else ''))
        if self.status == 'confounded':
            return (f'cannot be told apart from {self.partner} (correlation '
                    f'{self.correlation:+.3f})')
        return 'little excitation: its axis moved too little or too slowly'

    def as_dict(self) -> dict[str, Any]:
        return {'status': self.status, 'relative_std': self.relative_std,
                'partner': self.partner,
                'correlation': self.correlation, 'reason': self.reason()}


def _finite(v: float) -> float | None:
    return float(v) if np.isfinite(v) else None


def assess(solution: Solution, names: Sequence[str], y: np.ndarray, top_speed: np.ndarray
           ) -> dict[str, ParameterExcitation]:
    """Each parameter's excitation from the solution, the filtered wrench ``y`` (m, 4) it
    was solved for, and the dive's typical top speed per axis (4,)."""
    values, std, cov = solution.values, solution.std, solution.covariance
    with np.errstate(invalid='ignore', divide='ignore'):
        corr = cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
    force_rms = np.sqrt(np.mean(y ** 2, axis=0)) if len(y) else np.zeros(4)
    index = {n: i for i, n in enumerate(names)}
    out: dict[str, ParameterExcitation] = {}
    for p, name in enumerate(names):
        axis = axis_of(name)
        others = [q for q in range(len(names)) if q != p]
        if solution.null[p] > NULL_SHARE or not np.isfinite(std[p]):
            partner = _null_partner(solution, p, others)
            out[name] = ParameterExcitation('not_excited', None,
                                            names[partner] if partner is not None else None,
                                            None)
            continue
        row = np.abs(np.nan_to_num(corr[p, others], nan=0.0))
        q = others[int(np.argmax(row))] if others else None
        rho = float(corr[p, q]) if q is not None and np.isfinite(corr[p, q]) else None
        error, scale = _error_and_scale(name, values, std[p], index, axis, top_speed,
                                        force_rms)
        relative = error / scale if scale > 0.0 else np.inf
        if relative <= GOOD_RELATIVE:
            status = 'good'
        elif rho is not None and abs(rho) >= CONFOUNDED_CORRELATION:
            status = 'confounded'
        else:
            status = 'weak'
        out[name] = ParameterExcitation(status, _finite(relative),
                                        names[q] if q is not None else None, rho)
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
    scale = linear + quadratic * v
    return (std * v if name.startswith('quadratic') else std), scale


def _null_partner(solution: Solution, p: int, others: list[int]) -> int | None:
    """The other parameter that shares most of ``p``'s null-space direction, if any."""
    null_space = solution.null_space
    if not len(null_space) or not others:
        return None
    weight = np.abs(null_space[:, p])[:, None] * np.abs(null_space[:, others])
    share = weight.sum(axis=0)
    return others[int(np.argmax(share))] if np.max(share) > NULL_SHARE else None

