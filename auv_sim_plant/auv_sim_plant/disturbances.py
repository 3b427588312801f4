"""Seeded disturbances of the simulated vehicle (pure numpy): ocean current as a
first-order Gauss-Markov process, white measurement noise, and model mismatch.

All are off by default, and off means absent: no random number is drawn and the
numbers are bit-identical to a run without this module.

- Current: c_{k+1} = mean + a (c_k - mean) + sigma sqrt(1 - a^2) w_k, a = exp(-dt/T),
  w_k ~ N(0, I_3), per world (NED) axis; the exact discretisation of the continuous
  first-order process dc = -(c - mean)/T dt + sigma sqrt(2/T) dW, whose stationary
  standard deviation is sigma and whose autocorrelation is exp(-|lag|/T). c_0 is drawn
  from the stationary distribution, so the process is stationary from the first step.
  T = 0 is a constant current (mean, the ``current`` plant parameter).
- Noise: white Gaussian noise added to the published pose [x, y, z, psi] and body twist
  [u, v, w, r]; the state itself is not touched.
- Current and noise have separate random streams (spawned from one seed), so switching
  the noise on or off does not change the current sequence.
- Mismatch: 12 scale factors on [mass(4), damping_linear(4), damping_quadratic(4)] of
  the nominal plant give the TRUE plant, the one integrated; the controller is told the
  nominal one.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from auv_common.core.validation import finite_scalar, finite_vector

from .dynamics import PlantParams

NO_MISMATCH = (1.0,) * 12
MAX_SEED = 2 ** 31 - 1          # the range of the ROS integer parameter


@dataclass(frozen=True)
class DisturbanceParams:
    """Current process and measurement noise of the simulated vehicle, validated."""

    current_gm_time_constant: float = 0.0                   # s; 0: constant current
    current_gm_sigma: float = 0.0                           # m/s, stationary std per axis
    noise_pose_std: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)    # x, y, z (m), psi (rad)
    noise_twist_std: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)   # u, v, w (m/s), r (rad/s)
    seed: int = 0

    def __post_init__(self) -> None:
        finite_scalar('current_gm_time_constant', self.current_gm_time_constant, low=0.0)
        finite_scalar('current_gm_sigma', self.current_gm_sigma, low=0.0)
        if self.current_gm_sigma > 0.0 and self.current_gm_time_constant == 0.0:
            raise ValueError('current_gm_sigma must be 0 when current_gm_time_constant is 0 '
                             f'(constant current); got {self.current_gm_sigma}')
        object.__setattr__(self, 'noise_pose_std', finite_vector(
            'noise_pose_std', self.noise_pose_std, 4, nonnegative=True))
        object.__setattr__(self, 'noise_twist_std', finite_vector(
            'noise_twist_std', self.noise_twist_std, 4, nonnegative=True))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f'seed must be an integer in [0, {MAX_SEED}], got {self.seed!r}')

    @property
    def gauss_markov(self) -> bool:
        return self.current_gm_sigma > 0.0

    @property
    def noisy(self) -> bool:
        return any(self.noise_pose_std) or any(self.noise_twist_std)


def random_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(current, noise): the two independent generators of a run's ``seed``."""
    current_seq, noise_seq = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(current_seq), np.random.default_rng(noise_seq)


def gm_coefficients(time_constant: float, sigma: float, dt: float) -> tuple[float, float]:
    """(a, b) of the exact step c' = mean + a (c - mean) + b w of a first-order GM process."""
    a = math.exp(-dt / time_constant)
    return a, sigma * math.sqrt(-math.expm1(-2.0 * dt / time_constant))


def gm_step(c: np.ndarray, mean: np.ndarray, a: float, b: float, w: np.ndarray) -> np.ndarray:
    """One exact step of the GM process from ``c`` with standard normal ``w``."""
    return mean + a * (c - mean) + b * w


DRAW_BLOCK = 64              # steps of draws per generator call
TRANSPOSE_RUNS = 128         # runs per slice of the step-major copy of a block


class _Streams:
    """Standard normal draws of each run's generator, ``width`` per step, drawn in blocks
    (a block of draws is the same numbers as the draws one at a time): per step a list
    of ``width`` floats (one run) or a (width, N) array (a view into a buffer that the
    next block overwrites: use it within the step)."""

    def __init__(self, generators: list[np.random.Generator], width: int) -> None:
        self._gens = generators
        self._one = len(generators) == 1
        # each run's block as its generator fills it, and the same numbers step-major
        self._drawn = np.empty((len(generators), DRAW_BLOCK, width))
        self._by_step = (None if self._one
                         else np.empty((DRAW_BLOCK, width, len(generators))))
        self._floats: list[list[float]] = []
        self._row = DRAW_BLOCK

    def next(self) -> Any:
        if self._row == DRAW_BLOCK:
            self._draw_block()
        row = self._row
        self._row += 1
        return self._floats[row] if self._one else self._by_step[row]

    def _draw_block(self) -> None:
        for generator, out in zip(self._gens, self._drawn):
            generator.standard_normal(out=out)     # the draws of DRAW_BLOCK steps in order
        if self._one:
            self._floats = self._drawn[0].tolist()
        else:
            # transposed in slices of runs that stay in cache (a whole-block transpose
            # of (runs, block, width) costs more than drawing the numbers)
            for j in range(0, len(self._gens), TRANSPOSE_RUNS):
                np.copyto(self._by_step[:, :, j:j + TRANSPOSE_RUNS],
                          self._drawn[j:j + TRANSPOSE_RUNS].transpose(1, 2, 0))
        self._row = 0


class Disturbances:
    """The disturbance state of one run, or of a batch of runs at once.

    ``current(k)`` is the world-frame current held over plant step k (t_k to t_k+1);
    ``measure(eta, nu)`` is one measurement, drawn anew at each call: call it once per
    published state. One run (``params`` a DisturbanceParams): floats; a batch
    (``params`` a sequence, one per run, with ``mean_current`` one (3,) per run): the
    same numbers for every run as its own one-run instance gives, as stacked arrays,
    (4, N) for a pose or twist and (3, N) for the current. The runs of a batch share
    the switches (noise on or off, Gauss-Markov current on or off).
    """

    def __init__(self, params: DisturbanceParams | Sequence[DisturbanceParams],
                 mean_current, dt: float) -> None:
        self._one = isinstance(params, DisturbanceParams)
        runs = [params] if self._one else list(params)
        means = [mean_current] if self._one else list(mean_current)
        if not runs or len(means) != len(runs):
            raise ValueError(f'one mean current per run: {len(runs)} runs, {len(means)} '
                             'mean currents')
        first = runs[0]
        if any((p.noisy, p.gauss_markov) != (first.noisy, first.gauss_markov) for p in runs):
            raise ValueError('the runs of a batch share the disturbance switches (noise, '
                             'Gauss-Markov current)')
        self.params = first
        self.noisy, self.gauss_markov = first.noisy, first.gauss_markov
        generators = [random_streams(p.seed) for p in runs]
        self._current_rng = generators[0][0] if self._one else None
        self._noise_rng = generators[0][1] if self._one else None
        self._k = 0
        self._mean = self._values([finite_vector('current', m, 3) for m in means])
        self._pose_std = self._values([p.noise_pose_std for p in runs])
        self._twist_std = self._values([p.noise_twist_std for p in runs])
        self._noise = _Streams([g[1] for g in generators], 8) if self.noisy else None
        self._c = self._mean
        if self.gauss_markov:
            a_b = [gm_coefficients(p.current_gm_time_constant, p.current_gm_sigma, dt)
                   for p in runs]
            self._a = self._values([[a for a, _ in a_b]])
            self._b = self._values([[b for _, b in a_b]])
            sigma = self._values([[p.current_gm_sigma for p in runs]])
            first_draw = self._values([g[0].standard_normal(3) for g in generators])
            if self._one:
                self._a, self._b, sigma = self._a[0], self._b[0], sigma[0]
                self._c = [m + sigma * w for m, w in zip(self._mean, first_draw)]
            else:
                self._a, self._b, sigma = self._a[:, 0], self._b[:, 0], sigma[:, 0]
                self._c = self._mean + sigma * first_draw
            self._current_noise = _Streams([g[0] for g in generators], 3)

    def _values(self, per_run: Sequence[Sequence[float]]) -> Any:
        """One run: its values as floats; a batch: (entries, N)."""
        if self._one:
            return [float(v) for v in per_run[0]]
        return np.array([[float(v) for v in run] for run in per_run]).T.copy()

    def set_mean_current(self, mean_current) -> None:
        """A new mean (the ``current`` parameter changed at run time), from the next step;
        one run."""
        mean = [float(v) for v in finite_vector('current', mean_current, 3)]
        if not self.gauss_markov:
            self._c = list(mean)
        self._mean = mean

    def current(self, k: int):
        """World current over step ``k``; steps are taken in order, never back. One run:
        3 floats; a batch: (3, N)."""
        if k < self._k:
            raise ValueError(f'current for step {k} asked after step {self._k}: the process '
                             'only moves forward')
        if self.gauss_markov:
            while self._k < k:
                w = self._current_noise.next()
                if self._one:
                    self._c = [gm_step(c, m, self._a, self._b, w_i)
                               for c, m, w_i in zip(self._c, self._mean, w)]
                else:
                    self._c = gm_step(self._c, self._mean, self._a, self._b, w)
                self._k += 1
        self._k = k
        return self._c

    def measure_values(self, eta, nu) -> tuple[Any, Any]:
        """(eta_m, nu_m): pose and body twist with white noise (the inputs when
        noise-free). One run: float sequences in, float lists out; a batch: (4, N)."""
        if not self.noisy:
            return (_float_list(eta), _float_list(nu)) if self._one else (eta, nu)
        w = self._noise.next()
        if self._one:
            pose, twist = self._pose_std, self._twist_std
            return ([eta[i] + pose[i] * w[i] for i in range(4)],
                    [nu[i] + twist[i] * w[4 + i] for i in range(4)])
        return eta + self._pose_std * w[:4], nu + self._twist_std * w[4:]

    def measure(self, eta, nu) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`measure_values` as arrays (the same draws and numbers)."""
        eta_m, nu_m = self.measure_values([float(v) for v in eta], [float(v) for v in nu])
        return np.array(eta_m, dtype=float), np.array(nu_m, dtype=float)


def _float_list(values) -> list[float]:
    return values if isinstance(values, list) else [float(v) for v in values]


def mismatch_factors(value) -> tuple[float, ...]:
    """The 12 scale factors, validated: finite and > 0."""
    return finite_vector('mismatch', value, 12, positive=True)


def apply_mismatch(plant: PlantParams, factors=NO_MISMATCH) -> PlantParams:
    """The true plant: ``plant``'s mass, linear and quadratic damping scaled per axis by
    ``factors`` = [mass(4), damping_linear(4), damping_quadratic(4)]."""
    f = mismatch_factors(factors)
    if f == NO_MISMATCH:
        return plant
    return dataclasses.replace(
        plant,
        mass=tuple(m * s for m, s in zip(plant.mass, f[0:4])),
        damping_linear=tuple(d * s for d, s in zip(plant.damping_linear, f[4:8])),
        damping_quadratic=tuple(d * s for d, s in zip(plant.damping_quadratic, f[8:12])))
