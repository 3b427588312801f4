"""The adaptive law of Sahu & Subudhi (2014), eqs. 9-11 and 37, as printed: world frame,
8 parameters, the float path of the controller node and the batch's vectorised engine.

tau = Y(eta_d', eta_d'') alpha_hat - K_D s,   alpha_hat' = -Gamma Y^T s,
s = e_v + Lambda e_p, with the desired-state regressor and 8 parameters
alpha = [m11, d11, m22, d22, m33, d33, m44, d44] (d_ii: quadratic damping).
tau is an inertial-frame force (the paper's plant is written in world coordinates).
docs/control.md, sections 1-2, says what is printed and what is wrong.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Sequence

import numpy as np

from auv_common.core.frames import wrap_angle
from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import finite_vector
from auv_common.core.vehicle_parameters import PAPER_ALPHA, alpha_of

from .base import (
    PAPER_K_D,
    PAPER_LAMBDA,
    LawGains,
    LawOutput,
    preset_gamma,
    register_law,
)

PAPER_PARAM_NAMES: tuple[str, ...] = ('m11', 'd11', 'm22', 'd22', 'm33', 'd33', 'm44', 'd44')
# Table 1: masses and the quadratic damping coefficients (the regressor's columns)
PAPER_ALPHA_TRUE: tuple[float, ...] = PAPER_ALPHA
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

    def evaluate(self, eta, eta_dot, ref, theta) -> LawOutput:
        return paper_law(eta, eta_dot, ref, theta, self)

    def values(self, eta: Sequence[float], eta_dot: Sequence[float], eta_d: Sequence[float],
               eta_d_dot: Sequence[float], eta_d_ddot: Sequence[float],
               theta: Sequence[float]) -> tuple[list[float], list[float]]:
        """:meth:`evaluate` on floats: (tau, alpha_hat') as lists."""
        _, _, tau, rate = paper_law_values(eta, eta_dot, eta_d, eta_d_dot, eta_d_ddot, theta,
                                           self.lam, self.k_d, self.gamma)
        return tau, rate


# flat indices of Y's entries (i, 2i) and (i, 2i + 1) in a row-major 4 x 8 array
_MASS_COLUMNS = np.array([10 * i for i in range(4)])
_DAMPING_COLUMNS = _MASS_COLUMNS + 1


def paper_regressor(ref: ReferenceSample) -> np.ndarray:
    """Y of eq. 37 (4 x 8): rows [eta_d_i'', |eta_d_i'| eta_d_i'] in columns (m_ii, d_ii)."""
    y = np.zeros(32)
    y[_MASS_COLUMNS] = ref.eta_ddot
    y[_DAMPING_COLUMNS] = np.abs(ref.eta_dot) * ref.eta_dot
    return y.reshape(4, 8)


def paper_law_axis(e_p, e_v, eta_d_dot, eta_d_ddot, alpha_m, alpha_d, lam, k_d, gamma_m,
                   gamma_d) -> tuple:
    """Eqs. 9-11 on one axis: (s, tau, m_ii rate, d_ii rate), with the regressor row
    [eta_d'', |eta_d'| eta_d'] against alpha = (m_ii, d_ii).

    Floats for one axis, or numpy arrays that broadcast together: a batch evaluates
    every axis of every run in one call, with (4, N) arrays (auv_bringup.batch).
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


class PaperLaw:
    name = 'paper'
    summary = 'Sahu & Subudhi eqs. 9-11, 37'
    param_names = PAPER_PARAM_NAMES
    frame = 'world'
    momentum_feedback = False
    # 'default' is the paper's printed Gamma
    gamma_presets = MappingProxyType({'paper': GAMMA_PRESETS['paper'],
                                      'recommended': GAMMA_PRESETS['recommended'],
                                      'default': GAMMA_PRESETS['paper']})
    float_path = True
    vectorised = True
    parameters = ()                  # no parameters of its own

    def theta_of(self, mass: Sequence[float], damping_linear: Sequence[float],
                 damping_quadratic: Sequence[float]) -> list[float]:
        return PaperLawParams.theta_of(mass, damping_linear, damping_quadratic)

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        return preset_gamma(self, preset, custom)

    def build(self, gains: LawGains) -> PaperLawParams:
        return PaperLawParams(k_d=gains.k_d, lam=gains.lam, gamma=gains.gamma,
                              alpha0=gains.theta0)


PAPER = register_law(PaperLaw())
