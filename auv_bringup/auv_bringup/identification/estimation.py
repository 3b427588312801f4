"""The equations of a dive and their least-squares solution (pure numpy).

The equation of motion, filtered by the zero-phase kernel of filtering.py, gives at
each evaluation time t_j and axis a one linear equation in the parameters:

    sum_p X[j, a, p] theta_p = (h * tau_a)(t_j)

with X the filtered regressor: h' * nu in the mass columns, h * (C(nu) nu + D(nu) nu)
rows in the others, -1 in the bias column of its axis. The axes are weighted by the
inverse of their residual's RMS (found by a first solve), the columns scaled to unit
norm, and the solution's covariance estimated with the residuals' correlation over the
kernel's width (Newey-West, Bartlett weights): the filtered equations of nearby times
share their samples, so their errors are not independent.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .filtering import KernelFilter
from .model import BIASES, PARAMETERS, acceleration_rows, motion_rows

RANK_TOLERANCE = 1e-7       # singular values below this share of the largest: null space
GAP_SAMPLES = 5             # a gap of more than this many median intervals breaks the data
MIN_GAP_S = 0.25            # ... and at least this long
DELAY_REFINEMENT = 4        # each grid of the delay's search this much finer than the last


@dataclass(frozen=True)
class Dive:
    """What a dive recorded, in seconds: odometry stamps ``t`` (ascending, distinct) with
    the pose ``eta`` (world, NED) and body twist ``nu`` (FRD), the wrench ``tau`` the
    vehicle received (body FRD, held from each stamp ``t_cmd`` to the next), and the
    spans of time the controller was ACTIVE."""

    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    t_cmd: np.ndarray
    tau: np.ndarray
    spans: tuple[tuple[float, float], ...]


def _breaks(t: np.ndarray) -> np.ndarray:
    """(k, 2) the intervals between successive samples longer than a gap."""
    if len(t) < 2:
        return np.zeros((0, 2))
    dt = np.diff(t)
    limit = max(MIN_GAP_S, GAP_SAMPLES * float(np.median(dt)))
    at = np.nonzero(dt > limit)[0]
    return np.column_stack([t[at], t[at + 1]])


def equation_times(dive: Dive, half_width: float, stride: float, max_delay: float,
                   until: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """(times, span index): evaluation times every ``stride`` s whose whole kernel window
    lies in one ACTIVE span before ``until``, covered by odometry and by commands
    (delayed by up to ``max_delay``) without a gap."""
    gaps = np.vstack([_breaks(dive.t), _breaks(dive.t_cmd)])
    times, spans = [], []
    first_cmd = dive.t_cmd[0] + max_delay if len(dive.t_cmd) else np.inf
    for k, (a, b) in enumerate(dive.spans):
        lo = max(a, first_cmd, dive.t[0] if len(dive.t) else np.inf) + half_width
        hi = min(b, until, dive.t[-1] if len(dive.t) else -np.inf) - half_width
        if hi < lo:
            continue
        at = np.arange(lo, hi + 1e-9, stride)
        ok = np.ones(len(at), dtype=bool)
        for g0, g1 in gaps:
            ok &= (at + half_width <= g0) | (at - half_width >= g1)
        times.append(at[ok])
        spans.append(np.full(int(ok.sum()), k))
    if not times:
        return np.zeros(0), np.zeros(0, dtype=int)
    return np.concatenate(times), np.concatenate(spans)


def regressor(dive: Dive, at: np.ndarray, half_width: float, bias: bool,
              coriolis: bool = True) -> np.ndarray:
    """X (len(at), 4, 12 or 16): the filtered regressor at the evaluation times (without
    ``coriolis``: of a vehicle whose axes do not couple)."""
    f = KernelFilter(half_width, at)
    n = len(at)
    motion = f.samples(dive.t, motion_rows(dive.nu, coriolis).reshape(len(dive.t), -1))
    accel = f.samples(dive.t, dive.nu, derivative=True)
    x = motion.reshape(n, 4, len(PARAMETERS)) + acceleration_rows(accel)
    if bias:
        x = np.concatenate([x, np.broadcast_to(-np.eye(4), (n, 4, 4))], axis=2)
    return x


def filtered_wrench(dive: Dive, at: np.ndarray, half_width: float, delay: float
                    ) -> np.ndarray:
    """(len(at), 4): h * tau at the evaluation times, the commands taking effect
    ``delay`` s after their stamps."""
    end = float(dive.t[-1]) if len(dive.t) else 0.0
    return KernelFilter(half_width, at).held(dive.t_cmd + delay, dive.tau, end + delay)


def parameter_names(bias: bool) -> tuple[str, ...]:
    return PARAMETERS + (BIASES if bias else ())


@dataclass(frozen=True)
class Solution:
    """A weighted least-squares solution: values and covariance of the parameters, the
    residual (equations x axes, in N and N m), the axis weights and what the scaled
    regressor's singular values say (``null_space``: rows, the directions of the scaled
    parameters that the data do not determine)."""

    values: np.ndarray
    covariance: np.ndarray
    residual: np.ndarray
    weights: np.ndarray
    singular_values: np.ndarray
    null_space: np.ndarray

    @property
    def null(self) -> np.ndarray:
        """Each parameter's share of the null space (0: determined by the data)."""
        return np.sum(self.null_space ** 2, axis=0)

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    @property
    def condition(self) -> float:
        s = self.singular_values
        return float(s[0] / s[-1]) if len(s) and s[-1] > 0 else float('inf')


class ScaledSystem:
    """The weighted, column-scaled regressor of a set of equations, decomposed once, so
    that right-hand sides (one per trial delay) are solved cheaply."""

    def __init__(self, x: np.ndarray, weights: np.ndarray) -> None:
        m, axes, p = x.shape
        self.shape = (m, axes, p)
        self.weights = weights
        a = (x * weights[None, :, None]).reshape(m * axes, p)
        scale = np.linalg.norm(a, axis=0)
        self.scale = np.where(scale > 0.0, scale, 1.0)
        self.a = a / self.scale
        # the SVD from the small Gram matrix (the columns are scaled: well conditioned
        # enough to square), far cheaper than factoring the tall matrix itself
        eigenvalues, v = np.linalg.eigh(self.a.T @ self.a)
        order = np.argsort(eigenvalues)[::-1]
        s = np.sqrt(np.maximum(eigenvalues[order], 0.0))
        vt = v[:, order].T
        self.rank = int(np.sum(s > RANK_TOLERANCE * (s[0] if len(s) else 0.0)))
        self.u = (self.a @ vt[:self.rank].T) / s[:self.rank]
        self.s, self.vt = s, vt

    def weighted(self, y: np.ndarray) -> np.ndarray:
        return (y * self.weights[None, :]).reshape(-1)

    def residual_norm2(self, y: np.ndarray) -> float:
        b = self.weighted(y)
        return float(b @ b - np.sum((self.u.T @ b) ** 2))

    def solve(self, y: np.ndarray, span: np.ndarray, lags: int) -> Solution:
        m, axes, p = self.shape
        r = self.rank
        b = self.weighted(y)
        v = self.vt[:r].T
        z = v @ ((self.u.T @ b) / self.s[:r])
        e = b - self.a @ z
        # Newey-West: scores per equation time, correlated over +-lags within a span
        scores = (self.a * e[:, None]).reshape(m, axes, p).sum(axis=1)
        meat = scores.T @ scores
        for lag in range(1, lags + 1):
            same = span[lag:] == span[:-lag]
            if not np.any(same):
                continue
            g = scores[lag:][same].T @ scores[:-lag][same]
            meat += (1.0 - lag / (lags + 1.0)) * (g + g.T)
        bread = v @ np.diag(1.0 / self.s[:r] ** 2) @ v.T
        dof = max(m * axes - r, 1)
        cov_scaled = bread @ meat @ bread * (m * axes / dof)
        null_space = self.vt[r:]
        null = np.sum(null_space ** 2, axis=0)
        if np.any(null > 1e-6):      # no bound for what the data cannot see
            undetermined = null > 1e-6
            cov_scaled[undetermined, :] = np.nan
            cov_scaled[:, undetermined] = np.nan
        residual = e.reshape(m, axes) / self.weights[None, :]
        return Solution(values=z / self.scale,
                        covariance=cov_scaled / np.outer(self.scale, self.scale),
                        residual=residual, weights=self.weights,
                        singular_values=self.s, null_space=null_space)


def axis_weights(x: np.ndarray, y: np.ndarray, span: np.ndarray, lags: int,
                 rounds: int = 2) -> np.ndarray:
    """Weights per axis, the inverse of each axis' residual RMS, from ``rounds`` solves
    (the first with the inverse RMS of the axis' filtered wrench)."""
    rms = np.sqrt(np.mean(y ** 2, axis=0))
    weights = 1.0 / np.where(rms > 0.0, rms, 1.0)
    for _ in range(rounds):
        sol = ScaledSystem(x, weights).solve(y, span, 0)
        rms = np.sqrt(np.mean(sol.residual ** 2, axis=0))
        floor = 1e-9 * max(float(np.max(rms)), 1e-300)
        weights = 1.0 / np.maximum(rms, floor)
    return weights / np.max(weights)


def best_delay(system: ScaledSystem, wrench_at, max_delay: float, step: float) -> float:
    """The command delay in [0, max_delay] whose filtered wrench the model explains best
    (least weighted residual): on a grid of DELAY_REFINEMENT^2 steps, then of
    DELAY_REFINEMENT steps around its best point, then of ``step`` around that one,
    refined by a parabola through the best fine point and its neighbours."""
    if max_delay <= 0.0:
        return 0.0

    def best_of(grid: np.ndarray) -> tuple[int, np.ndarray]:
        cost = np.array([system.residual_norm2(wrench_at(d)) for d in grid])
        return int(np.argmin(cost)), cost
    best, spacing = 0.0, step * DELAY_REFINEMENT ** 2
    lo, hi = 0.0, max_delay
    while True:
        grid = np.arange(lo, hi + 1e-12, spacing)
        k, cost = best_of(grid)
        best = float(grid[k])
        if spacing <= step:
            break
        lo, hi = max(0.0, best - spacing), min(max_delay, best + spacing)
        spacing = max(step, spacing / DELAY_REFINEMENT)
    if 0 < k < len(grid) - 1:
        c0, c1, c2 = cost[k - 1], cost[k], cost[k + 1]
        curvature = c0 - 2.0 * c1 + c2
        if curvature > 0.0:
            return float(best + 0.5 * spacing * (c0 - c2) / curvature)
    return best
