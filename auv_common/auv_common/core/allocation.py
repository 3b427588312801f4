"""Thruster allocation (pure): body wrench -> thruster forces, within their limits.

The demanded wrench tau (on the layout's DOF: all six for a layout that reaches them,
x, y, z, yaw for a 4-DOF one; the other rows of a 6-DOF demand are ignored there) is
first met by the weighted pseudo-inverse f0 = W^-1 B^T (B W^-1 B^T)^-1 tau, the least
weighted effort. If f0 breaks a thruster's limit (forward and reverse differ), the
forces are redistributed through the null space of B and, only if that cannot meet tau
in full, the WHOLE wrench is scaled: a linear programme finds the largest s in [0, 1]
and forces f with B f = s tau inside every limit. The achieved wrench is then exactly
parallel to the demand (direction error zero, up to rounding), and no allocation that
keeps the direction gives more of it: the largest feasible multiple over all force sets,
not only over multiples of f0.

Dead band: a force smaller than a thruster's dead band is not produced. The allocation
is repeated without such thrusters as long as the rest still reach every allocated DOF
(the others then make up for them exactly); a force still inside a dead band after that
is set to zero, and the achieved wrench says what the thrusters then give.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_common.core.thrusters import DOFS, ThrusterLayout

MAX_PIVOTS = 500      # the programmes have at most ~30 columns; Bland's rule terminates
_EPS = 1e-12


@dataclass(frozen=True)
class Allocation:
    forces: np.ndarray        # N per thruster, positive along its direction
    normalized: np.ndarray    # [-1, 1]: force / max_forward, or / max_reverse if negative
    achieved: np.ndarray      # 6-DOF body wrench [X, Y, Z, K, M, N] the forces give
    scale: float              # s: the fraction of the demand met (1: all of it)

    @property
    def saturated(self) -> bool:
        return self.scale < 1.0


class Allocator:
    """Allocates over ``layout``; ``weights`` (> 0, one per thruster, default equal) set
    the pseudo-inverse's effort weighting W."""

    def __init__(self, layout: ThrusterLayout, weights=None) -> None:
        n = len(layout.thrusters)
        w = np.ones(n) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != (n,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ValueError(f'weights must be {n} finite numbers > 0, got {weights!r}')
        self.layout = layout
        self.rows = [DOFS.index(d) for d in layout.dofs]
        self.b = layout.matrix
        self.b_full = layout.full_matrix
        self.weights = w
        self.upper = layout.max_forward
        self.lower = -layout.max_reverse
        self.dead_band = layout.dead_band
        self._pinv_of: dict[bytes, np.ndarray | None] = {}
        self.pinv = self._pseudo_inverse(np.ones(n, dtype=bool))

    def _pseudo_inverse(self, active: np.ndarray) -> np.ndarray | None:
        """W^-1 B^T (B W^-1 B^T)^-1 over the ``active`` thrusters (zero rows for the
        others), or None if they do not reach every allocated DOF; kept per set of
        thrusters (a closed loop asks for the same few again and again)."""
        key = active.tobytes()
        if key not in self._pinv_of:
            self._pinv_of[key] = self._solve_pseudo_inverse(active)
        return self._pinv_of[key]

    def _solve_pseudo_inverse(self, active: np.ndarray) -> np.ndarray | None:
        b = self.b * active
        gram = (b / self.weights) @ b.T
        if np.linalg.matrix_rank(gram) < b.shape[0]:
            return None
        return (b / self.weights).T @ np.linalg.inv(gram)

    def _solve(self, tau: np.ndarray, pinv: np.ndarray,
               active: np.ndarray) -> tuple[float, np.ndarray]:
        f = pinv @ tau
        upper, lower = self.upper * active, self.lower * active
        if np.any(f > upper) or np.any(f < lower):
            return largest_feasible_multiple(self.b, tau, lower, upper)
        return 1.0, f

    def allocate(self, wrench6) -> Allocation:
        """Forces for the 6-DOF body wrench ``wrench6`` [X, Y, Z, K, M, N] (finite)."""
        w6 = np.asarray(wrench6, dtype=float)
        if w6.shape != (6,) or not np.all(np.isfinite(w6)):
            raise ValueError(f'the wrench must be 6 finite numbers, got {wrench6!r}')
        tau = w6[self.rows]
        active = np.ones(len(self.upper), dtype=bool)
        scale, f = self._solve(tau, self.pinv, active)
        # a force inside a dead band is not produced: allocate again without those
        # thrusters while the others still reach every DOF, else leave it out
        while True:
            small = (f != 0.0) & (np.abs(f) < self.dead_band)
            pinv = self._pseudo_inverse(active & ~small) if np.any(small) else None
            if pinv is None:
                break
            active &= ~small
            scale, f = self._solve(tau, pinv, active)
        f = np.clip(f, self.lower * active, self.upper * active)   # rounding only
        f = np.where(np.abs(f) < self.dead_band, 0.0, f)
        normalized = np.where(f >= 0.0, f / self.upper, f / -self.lower)
        return Allocation(forces=f, normalized=normalized, achieved=self.b_full @ f,
                          scale=scale)


def controller_wrench6(tau4) -> np.ndarray:
    """The controller's [X, Y, Z, N] as a 6-DOF wrench with no roll or pitch moment."""
    x, y, z, n = (float(v) for v in tau4)
    return np.array([x, y, z, 0.0, 0.0, n])


def largest_feasible_multiple(b: np.ndarray, tau: np.ndarray, lower: np.ndarray,
                              upper: np.ndarray) -> tuple[float, np.ndarray]:
    """max s in [0, 1] with B f = s tau, lower <= f <= upper (lower <= 0 <= upper, so
    s = 0, f = 0 is always feasible): (s, f), by a two-phase simplex.

    Standard form in g = f - lower: B g - tau s = -B lower, g + p = upper - lower,
    s + q = 1, all variables >= 0.
    """
    m, n = b.shape
    span = upper - lower
    # columns: g (n), s, p (n), q, artificials (m); last column the right-hand side
    cols = 2 * n + 2 + m
    t = np.zeros((m + n + 2, cols + 1))
    t[:m, :n], t[:m, n], t[:m, -1] = b, -tau, -b @ lower
    scale = np.max(np.abs(t[:m, :n + 1]), axis=1, keepdims=True)
    t[:m] /= np.where(scale > 0, scale, 1.0)
    t[:m][t[:m, -1] < 0] *= -1.0
    t[:m, 2 * n + 2:2 * n + 2 + m] = np.eye(m)
    t[m:m + n, :n] = np.eye(n)
    t[m:m + n, n + 1:2 * n + 1] = np.eye(n)
    t[m:m + n, -1] = span
    t[m + n, n] = t[m + n, 2 * n + 1] = t[m + n, -1] = 1.0
    basis = [2 * n + 2 + i for i in range(m)] + [n + 1 + i for i in range(n)] + [2 * n + 1]
    real = range(2 * n + 2)
    # phase 1: minimise the sum of the artificials
    t[-1] = -t[:m].sum(axis=0)
    t[-1, 2 * n + 2:2 * n + 2 + m] = 0.0
    _simplex(t, basis, real)
    for r, var in enumerate(basis):        # drive artificials left at zero out of the basis
        if var >= 2 * n + 2:
            nonzero = [j for j in real if abs(t[r, j]) > 1e-9]
            if nonzero:
                _pivot(t, basis, r, nonzero[0])
    # phase 2: minimise -s
    t[-1] = 0.0
    t[-1, n] = -1.0
    for r, var in enumerate(basis):
        if var == n:
            t[-1] += t[r]
    _simplex(t, basis, real)
    x = np.zeros(cols)
    for r, var in enumerate(basis):
        x[var] = t[r, -1]
    s = float(x[n])
    # rounding of the pivots: a demand met in full reads 1 - 1e-16 otherwise
    return (1.0 if s > 1.0 - 1e-12 else max(s, 0.0)), x[:n] + lower


def _pivot(t: np.ndarray, basis: list[int], r: int, c: int) -> None:
    t[r] /= t[r, c]
    col = t[:, c].copy()
    col[r] = 0.0
    t -= np.outer(col, t[r])
    basis[r] = c


def _simplex(t: np.ndarray, basis: list[int], allowed) -> None:
    """Minimise the tableau's cost row over the ``allowed`` entering columns (Bland's
    rule: the lowest-index improving column, ties in the ratio test to the lowest
    basic variable), in place."""
    rows = t.shape[0] - 1
    for _ in range(MAX_PIVOTS):
        entering = next((j for j in allowed if t[-1, j] < -1e-10), None)
        if entering is None:
            return
        col = t[:rows, entering]
        ok = col > _EPS
        if not np.any(ok):
            raise ArithmeticError('allocation programme unbounded')   # bounded by design
        ratios = np.full(rows, np.inf)
        ratios[ok] = t[:rows, -1][ok] / col[ok]
        best = ratios.min()
        ties = [r for r in range(rows) if ratios[r] <= best + 1e-12]
        _pivot(t, basis, min(ties, key=lambda r: basis[r]), entering)
    raise ArithmeticError('allocation programme did not converge')
