"""The adaptive law of Sahu & Subudhi (2014), eqs. 9-11 and 37, as printed.

tau = Y(eta_d', eta_d'') alpha_hat - K_D s,   alpha_hat' = -Gamma Y^T s,
s = e_v + Lambda e_p, with the desired-state regressor and 8 parameters
alpha = [m11, d11, m22, d22, m33, d33, m44, d44] (d_ii: quadratic damping).
tau is an inertial-frame force (the paper's plant is written in world coordinates).
docs/control.md, sections 1-2, says what is printed and what is wrong.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from .adaptation import AdaptationParams
from auv_common.core.frames import wrap_angle
from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import finite_vector
from auv_common.core.vehicle_parameters import PAPER_ALPHA, alpha_of

if TYPE_CHECKING:
    from .laws.base import FloatLawParams, LawParams

PAPER_PARAM_NAMES: tuple[str, ...] = ('m11', 'd11', 'm22', 'd22', 'm33', 'd33', 'm44', 'd44')
# Table 1: masses and the quadratic damping coefficients (the regressor's columns)
PAPER_ALPHA_TRUE: tuple[float, ...] = PAPER_ALPHA
PAPER_K_D: tuple[float, ...] = (10.0, 20.0, 50.0, 10.0)
PAPER_LAMBDA: tuple[float, ...] = (50.0, 10.0, 20.0, 20.0)
GAMMA_PRESETS: dict[str, tuple[float, ...]] = {
    # as printed: positive semi-definite, d22, m33 and d33 never adapt
    'paper': (200.0, 10.0, 20.0, 0.0, 0.0, 0.0, 10.0, 10.0),
    # positive definite (docs/control.md 2.3)
    'recommended': (200.0, 10.0, 20.0, 10.0, 20.0, 10.0, 10.0, 10.0),
}


@dataclass(frozen=True)
class PaperLawParams:
    """Gains and initial estimate of the paper's law, validated on construction."""

    k_d: tuple[float, ...] = PAPER_K_D
    lam: tuple[float, ...] = PAPER_LAMBDA
    gamma: tuple[float, ...] = GAMMA_PRESETS['paper']
    alpha0: tuple[float, ...] = tuple(0.5 * a for a in PAPER_ALPHA_TRUE)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'k_d', finite_vector('k_d', self.k_d, 4, positive=True))
        object.__setattr__(self, 'lam', finite_vector('lambda', self.lam, 4, positive=True))
        object.__setattr__(self, 'gamma',
                           finite_vector('gamma', self.gamma, 8, nonnegative=True))
        object.__setattr__(self, 'alpha0', finite_vector('alpha0', self.alpha0, 8))

    names = PAPER_PARAM_NAMES
    frame = 'world'
    parameter_rows = (0, 0, 1, 1, 2, 2, 3, 3)     # row i of Y holds m_ii and d_ii

    @property
    def theta0(self) -> tuple[float, ...]:
        return self.alpha0

    @staticmethod
    def theta_of(mass, damping_linear, damping_quadratic) -> list[float]:
        """alpha of a vehicle: masses and quadratic damping, interleaved (eq. 38)."""
        return alpha_of(mass, damping_quadratic)

    def evaluate(self, eta, eta_dot, ref, theta) -> 'LawOutput':
        return paper_law(eta, eta_dot, ref, theta, self)

    def values(self, eta: Sequence[float], eta_dot: Sequence[float], eta_d: Sequence[float],
               eta_d_dot: Sequence[float], eta_d_ddot: Sequence[float],
               theta: Sequence[float]) -> tuple[list[float], list[float]]:
        """:meth:`evaluate` on floats: (tau, alpha_hat') as lists."""
        _, _, tau, rate = paper_law_values(eta, eta_dot, eta_d, eta_d_dot, eta_d_ddot, theta,
                                           self.lam, self.k_d, self.gamma)
        return tau, rate


@dataclass(frozen=True)
class LawOutput:
    """One evaluation of a law.

    ``tau`` is in the law's frame; the gradient adaptation is
    theta' = -Gamma Y^T e_rows (``theta_rate``), where ``e_rows`` is the sliding
    variable in the frame of the regressor's rows (world for the paper law, body for
    Slotine-Li); ``s`` is the world-frame sliding variable.
    """

    tau: np.ndarray
    theta_rate: np.ndarray
    s: np.ndarray
    regressor: np.ndarray | None = None       # Y (4 x P)
    e_rows: np.ndarray | None = None


# flat indices of Y's entries (i, 2i) and (i, 2i + 1) in a row-major 4 x 8 array
_MASS_COLUMNS = np.array([10 * i for i in range(4)])
_DAMPING_COLUMNS = _MASS_COLUMNS + 1


def paper_regressor(ref: ReferenceSample) -> np.ndarray:
    """Y of eq. 37 (4 x 8): rows [eta_d_i'', |eta_d_i'| eta_d_i'] in columns (m_ii, d_ii)."""
    y = np.zeros(32)
    y[_MASS_COLUMNS] = ref.eta_ddot
    y[_DAMPING_COLUMNS] = np.abs(ref.eta_dot) * ref.eta_dot
    return y.reshape(4, 8)


def tracking_errors(eta: np.ndarray, eta_dot: np.ndarray,
                    ref: ReferenceSample) -> tuple[np.ndarray, np.ndarray]:
    """(e_p, e_v) with the yaw error wrapped to [-pi, pi)."""
    e_p = eta - ref.eta
    e_p[3] = wrap_angle(e_p[3])
    return e_p, eta_dot - ref.eta_dot


def paper_law_axis(e_p, e_v, eta_d_dot, eta_d_ddot, alpha_m, alpha_d, lam, k_d, gamma_m,
                   gamma_d) -> tuple:
    """Eqs. 9-11 on one axis: (s, tau, m_ii rate, d_ii rate), with the regressor row
    [eta_d'', |eta_d'| eta_d'] against alpha = (m_ii, d_ii).

    Floats for one axis, or numpy arrays that broadcast together: a batch evaluates
    every axis of every run in one call, with (4, N) arrays (auv_sim_plant.batch).
    """
    s = e_v + lam * e_p
    y_d = abs(eta_d_dot) * eta_d_dot
    return (s, eta_d_ddot * alpha_m + y_d * alpha_d - k_d * s,
            -gamma_m * (eta_d_ddot * s), -gamma_d * (y_d * s))


def paper_law_values(eta, eta_dot, eta_d, eta_d_dot, eta_d_ddot, alpha, lam, k_d, gamma
                     ) -> tuple[list, list, list, list]:
    """:func:`tracking_errors` and eqs. 9-11 axis by axis (:func:`paper_law_axis`) on
    sequences indexed by axis (by parameter for ``alpha`` and ``gamma``): (e_p, s, tau,
    alpha_hat') as lists of 4, 4, 4 and 8 entries. Floats for one state (the controller
    node's path), or equal-shape numpy arrays for a batch of runs; the same IEEE
    operations as the array form, so the numbers are bit-equal. The regressor is
    diagonal by axis: row i holds eta_d_i'' and |eta_d_i'| eta_d_i' in columns 2i, 2i+1."""
    # written out: 4 axes, at every sample (loops and comprehensions over 4 entries cost
    # about twice as much)
    e_p = [eta[0] - eta_d[0], eta[1] - eta_d[1], eta[2] - eta_d[2],
           wrap_angle(eta[3] - eta_d[3])]
    v0, v1, v2, v3 = (eta_dot[0] - eta_d_dot[0], eta_dot[1] - eta_d_dot[1],
                      eta_dot[2] - eta_d_dot[2], eta_dot[3] - eta_d_dot[3])
    l0, l1, l2, l3 = lam
    k0, k1, k2, k3 = k_d
    s0, t0, m0, d0 = paper_law_axis(e_p[0], v0, eta_d_dot[0], eta_d_ddot[0], alpha[0],
                                    alpha[1], l0, k0, gamma[0], gamma[1])
    s1, t1, m1, d1 = paper_law_axis(e_p[1], v1, eta_d_dot[1], eta_d_ddot[1], alpha[2],
                                    alpha[3], l1, k1, gamma[2], gamma[3])
    s2, t2, m2, d2 = paper_law_axis(e_p[2], v2, eta_d_dot[2], eta_d_ddot[2], alpha[4],
                                    alpha[5], l2, k2, gamma[4], gamma[5])
    s3, t3, m3, d3 = paper_law_axis(e_p[3], v3, eta_d_dot[3], eta_d_ddot[3], alpha[6],
                                    alpha[7], l3, k3, gamma[6], gamma[7])
    return (e_p, [s0, s1, s2, s3], [t0, t1, t2, t3],
            [m0, d0, m1, d1, m2, d2, m3, d3])


def paper_law(eta: np.ndarray, eta_dot: np.ndarray, ref: ReferenceSample,
              alpha_hat: np.ndarray, params: PaperLawParams) -> LawOutput:
    """Eqs. 9-11: inertial force and adaptation rate for one state."""
    # float lists: for 4 axes, Python floats are several times faster than numpy calls
    _, s, tau, rate = paper_law_values(
        np.asarray(eta).tolist(), np.asarray(eta_dot).tolist(), ref.eta.tolist(),
        ref.eta_dot.tolist(), ref.eta_ddot.tolist(), np.asarray(alpha_hat).tolist(),
        params.lam, params.k_d, params.gamma)
    s = np.array(s)
    return LawOutput(tau=np.array(tau), theta_rate=np.array(rate), s=s,
                     regressor=paper_regressor(ref), e_rows=s)


@dataclass
class AdaptiveController:
    """Discrete-time driver of a law (laws/base.py ``LawParams``): one call per state
    sample.

    The estimate is integrated by explicit Euler between samples: at a sample at time
    t_k it first advances theta_hat by (t_k - t_{k-1}) times the rate found at t_{k-1},
    then evaluates the law. A gap longer than ``max_gap_ns`` (lost data) is not
    integrated: the estimate is frozen across it rather than jumping. ``adaptation``
    modifies the gradient rate (projection, leakage, dead zone; see adaptation.py), and
    ``mask`` (per row of the regressor, 0 or 1) stops adaptation on saturated axes.
    """

    params: LawParams
    adaptation: AdaptationParams | None = None
    max_gap_ns: int = 500_000_000
    frozen: bool = False                 # e-stop, watchdog or by request: theta held
    # the estimate and its last rate are float lists (for a few entries, Python floats
    # are several times faster than numpy calls), replaced by each update and never
    # changed in place; theta_hat is the estimate as an array, made when asked for
    _theta: list[float] = field(init=False, repr=False)
    _theta_array: np.ndarray | None = field(init=False, default=None, repr=False)
    _last_t_ns: int | None = field(init=False, default=None)
    _last_rate: list[float] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.reset()

    @property
    def theta_hat(self) -> np.ndarray:
        if self._theta_array is None:
            self._theta_array = np.array(self._theta, dtype=float)
        return self._theta_array

    @theta_hat.setter
    def theta_hat(self, value) -> None:
        self._set_theta(np.asarray(value, dtype=float).tolist())

    @property
    def theta_values(self) -> list[float]:
        """The estimate as a list of floats (not to be changed in place)."""
        return self._theta

    def _set_theta(self, theta: list[float]) -> None:
        self._theta, self._theta_array = theta, None

    def reset(self) -> None:
        """Back to the initial estimate, with no time history."""
        self._set_theta([float(v) for v in self.params.theta0])
        self.theta_prior = np.array(self._theta, dtype=float)
        self.forget_time()

    def forget_time(self) -> None:
        """The next sample starts a new time history (its source restarted)."""
        self._last_t_ns = None
        self._last_rate = None

    @property
    def names(self) -> tuple[str, ...]:
        return self.params.names

    def update(self, t_ns: int, eta: np.ndarray, eta_dot: np.ndarray, ref: ReferenceSample,
               mask: Callable[[LawOutput], np.ndarray] | None = None) -> LawOutput:
        """Advance the estimate to ``t_ns`` and evaluate the law there.

        ``mask(out)`` may say which regressor rows may adapt at this sample (computed
        from the law's output, e.g. the axes not in saturation).
        """
        self._advance(t_ns)
        out = self.params.evaluate(eta, eta_dot, ref, self.theta_hat)
        rate = out.theta_rate
        if mask is not None or (self.adaptation is not None and self.adaptation.active):
            rows = None if mask is None else mask(out)
            rate = adapted_rate(out, np.asarray(self.params.gamma), self.theta_hat,
                                self.theta_prior, self.adaptation, rows)
        self._last_t_ns = t_ns
        self._last_rate = np.asarray(rate, dtype=float).tolist()
        return out

    def update_values(self, t_ns: int, eta, eta_dot, eta_d, eta_d_dot, eta_d_ddot,
                      mask: Callable[[list], list] | None = None) -> list[float]:
        """:meth:`update` of a law with a float path (``Law.float_path``) and unmodified
        or projected adaptation, for a state and reference given as float sequences:
        the law's force as a list. The same operations as update(), without its arrays
        (the controller node's path: a few microseconds per sample instead of about
        ten). ``mask(tau)`` may return which rows may adapt (a list of 4 bools), or None
        for all."""
        self._advance(t_ns)
        p: FloatLawParams = self.params      # type: ignore[assignment]
        tau, rate = p.values(eta, eta_dot, eta_d, eta_d_dot, eta_d_ddot, self._theta)
        rows = None if mask is None else mask(tau)
        if rows is not None:
            rate = [r if rows[row] else 0.0 for row, r in zip(p.parameter_rows, rate)]
        self._last_t_ns = t_ns
        self._last_rate = rate
        return tau

    @property
    def last_rate(self) -> list[float] | None:
        """The rate found at the last sample (None before the first), as floats."""
        return self._last_rate

    def snapshot(self) -> tuple:
        """What an update changes, for :meth:`restore` (the lists are replaced, never
        modified in place, so no copy is needed)."""
        return self._theta, self._last_t_ns, self._last_rate

    def restore(self, snapshot: tuple) -> None:
        theta, self._last_t_ns, self._last_rate = snapshot
        self._set_theta(theta)

    def _advance(self, t_ns: int) -> None:
        """theta_hat from the last sample to ``t_ns``: one Euler step with the last rate,
        unless frozen or across a gap longer than ``max_gap_ns``."""
        if self._last_t_ns is None or self._last_rate is None:
            return
        gap = t_ns - self._last_t_ns
        if gap <= 0:
            raise ValueError(f'sample time {t_ns} ns not after the last one '
                             f'{self._last_t_ns} ns')
        if gap <= self.max_gap_ns and not self.frozen:
            h = gap / 1e9
            if self.adaptation is not None:
                self._set_theta(self.adaptation.euler_values(self._theta, h, self._last_rate))
            else:
                self._set_theta([t + h * r for t, r in zip(self._theta, self._last_rate)])


def adapted_rate(out: LawOutput, gamma: np.ndarray, theta: np.ndarray, prior: np.ndarray,
                 adaptation, rows: np.ndarray | None) -> np.ndarray:
    """theta' = -Gamma (Y^T (rows * e_rows)) with the adaptation's modifications."""
    if out.regressor is None or out.regressor.shape[1] == 0:
        return out.theta_rate
    e = out.e_rows if rows is None else out.e_rows * rows
    rate = -gamma * (out.regressor.T @ e)
    if adaptation is not None:
        rate = adaptation.modify(rate, out, gamma, theta, prior)
    return rate
