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


class Disturbances:
    """The disturbance state of one run: the current process and the noise generator.

    ``current(k)`` is the world-frame current held over plant step k (t_k to t_k+1);
    ``measure(eta, nu)`` is one measurement, drawn anew at each call: call it once per
    published state.
    """

    def __init__(self, params: DisturbanceParams, mean_current, dt: float) -> None:
        self.params = params
        self._mean = np.array(finite_vector('current', mean_current, 3))
        self._current_rng, self._noise_rng = random_streams(params.seed)
        self._k = 0
        if params.gauss_markov:
            self._a, self._b = gm_coefficients(params.current_gm_time_constant,
                                               params.current_gm_sigma, dt)
            self._c = self._mean + params.current_gm_sigma * self._current_rng.standard_normal(3)
        else:
            self._c = self._mean.copy()
        self._pose_std = np.array(params.noise_pose_std)
        self._twist_std = np.array(params.noise_twist_std)

    def set_mean_current(self, mean_current) -> None:
        """A new mean (the ``current`` parameter changed at run time), from the next step."""
        mean = np.array(finite_vector('current', mean_current, 3))
        if not self.params.gauss_markov:
            self._c = mean.copy()
        self._mean = mean

    def current(self, k: int) -> np.ndarray:
        """World current (3,) over step ``k``; steps are taken in order, never back."""
        if k < self._k:
            raise ValueError(f'current for step {k} asked after step {self._k}: the process '
                             'only moves forward')
        if self.params.gauss_markov:
            while self._k < k:
                self._c = gm_step(self._c, self._mean, self._a, self._b,
                                  self._current_rng.standard_normal(3))
                self._k += 1
        self._k = k
        return self._c.copy()

    def measure(self, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(eta_m, nu_m): pose and body twist with white noise; the inputs when noise-free."""
        if not self.params.noisy:
            return np.array(eta, dtype=float), np.array(nu, dtype=float)
        w = self._noise_rng.standard_normal(8)
        return (np.asarray(eta, dtype=float) + self._pose_std * w[:4],
                np.asarray(nu, dtype=float) + self._twist_std * w[4:])

    def measure_values(self, eta, nu) -> tuple[list[float], list[float]]:
        """:meth:`measure` as float lists (the same draws and numbers)."""
        if not self.params.noisy:
            return [float(v) for v in eta], [float(v) for v in nu]
        eta_m, nu_m = self.measure(eta, nu)
        return eta_m.tolist(), nu_m.tolist()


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
