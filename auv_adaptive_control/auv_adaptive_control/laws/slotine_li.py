"""The adaptive law that fits the body-frame plant: Slotine-Li in Fossen's form
(docs/control.md section 4), 12 parameters, body-frame regressor with Coriolis; the
loop's rate feedback includes M Lambda.

    e = eta - eta_d;  eta_r' = eta_d' - Lambda e;  eta_r'' = eta_d'' - Lambda e'
    s = eta' - eta_r';  nu_r = J^T eta_r';  nu_r' = J^T eta_r'' + (d/dt J^T) eta_r'
    tau = Y(nu, nu_r, nu_r') theta_hat - J^T K_D s,   theta_hat' = -Gamma Y^T J^T s
With V = 1/2 s^T M* s + 1/2 theta~^T Gamma^-1 theta~:  V' = -s^T (K_D + D*) s <= 0.
``computed-torque`` is the same law with Gamma = 0 (fixed nominal parameters).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Sequence

import numpy as np

from auv_common.core.frames import world_to_body
from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import finite_vector
from auv_common.core.vehicle_parameters import PAPER_BODY_THETA, body_theta_of

from .base import (
    PAPER_K_D,
    PAPER_LAMBDA,
    LawGains,
    LawOutput,
    preset_gamma,
    register_law,
    tracking_errors,
)

SLOTINE_LI_PARAM_NAMES: tuple[str, ...] = ('m11', 'm22', 'm33', 'm44', 'Xu', 'Yv', 'Zw', 'Nr',
                                           'Xuu', 'Yvv', 'Zww', 'Nrr')
# masses, linear damping, quadratic damping (chosen to be fast enough
# to take the spiral's heave damping within seconds, slow enough to stay smooth at 100 Hz)
SLOTINE_LI_GAMMA_RECOMMENDED: tuple[float, ...] = (200.0, 200.0, 200.0, 20.0,
                                                   200.0, 200.0, 200.0, 20.0,
                                                   500.0, 500.0, 500.0, 50.0)


@dataclass(frozen=True)
class SlotineLiParams:
    k_d: tuple[float, ...] = PAPER_K_D
    lam: tuple[float, ...] = PAPER_LAMBDA
    gamma: tuple[float, ...] = SLOTINE_LI_GAMMA_RECOMMENDED
    theta0: tuple[float, ...] = tuple(0.5 * v for v in PAPER_BODY_THETA)

    names = SLOTINE_LI_PARAM_NAMES
    frame = 'body'

    def __post_init__(self) -> None:
        object.__setattr__(self, 'k_d', finite_vector('k_d', self.k_d, 4, positive=True))
        object.__setattr__(self, 'lam', finite_vector('lambda', self.lam, 4, positive=True))
        object.__setattr__(self, 'gamma',
                           finite_vector('gamma', self.gamma, 12, nonnegative=True))
        object.__setattr__(self, 'theta0', finite_vector('theta0', self.theta0, 12))

    @staticmethod
    def theta_of(mass, damping_linear, damping_quadratic) -> list[float]:
        return body_theta_of(mass, damping_linear, damping_quadratic)

    def evaluate(self, eta, eta_dot, ref, theta) -> LawOutput:
        return slotine_li_law(eta, eta_dot, ref, theta, self)


def reference_velocities(eta: np.ndarray, eta_dot: np.ndarray, ref: ReferenceSample,
                         lam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(s, nu, nu_r, nu_r'): world sliding variable, body velocity, body reference
    velocity and its exact time derivative (with the d/dt J^T term)."""
    e, e_dot = tracking_errors(eta, eta_dot, ref)
    eta_r_dot = ref.eta_dot - lam * e
    eta_r_ddot = ref.eta_ddot - lam * e_dot
    psi, r = eta[3], eta_dot[3]
    c, sn = math.cos(psi), math.sin(psi)
    nu = world_to_body(psi, eta_dot)
    nu_r = world_to_body(psi, eta_r_dot)
    # d/dt J^T(psi) = r [[-s, c], [-c, -s]] on the x-y block
    djt = np.array([r * (-sn * eta_r_dot[0] + c * eta_r_dot[1]),
                    r * (-c * eta_r_dot[0] - sn * eta_r_dot[1]), 0.0, 0.0])
    nu_r_dot = world_to_body(psi, eta_r_ddot) + djt
    return eta_dot - eta_r_dot, nu, nu_r, nu_r_dot


def slotine_li_regressor(nu: np.ndarray, nu_r: np.ndarray, nu_r_dot: np.ndarray) -> np.ndarray:
    """Y (4 x 12) with Y theta = M nu_r' + C(nu) nu_r + D(nu) nu_r."""
    u, v, w, r = nu
    ur, vr, wr, rr = nu_r
    y = np.zeros((4, 12))
    y[0, 0], y[0, 1], y[0, 4], y[0, 8] = nu_r_dot[0], -v * rr, ur, abs(u) * ur
    y[1, 1], y[1, 0], y[1, 5], y[1, 9] = nu_r_dot[1], u * rr, vr, abs(v) * vr
    y[2, 2], y[2, 6], y[2, 10] = nu_r_dot[2], wr, abs(w) * wr
    y[3, 3], y[3, 1], y[3, 0], y[3, 7], y[3, 11] = nu_r_dot[3], v * ur, -u * vr, rr, abs(r) * rr
    return y


def slotine_li_law(eta: np.ndarray, eta_dot: np.ndarray, ref: ReferenceSample,
                   theta: np.ndarray, params: SlotineLiParams) -> LawOutput:
    lam, k_d = np.asarray(params.lam), np.asarray(params.k_d)
    s, nu, nu_r, nu_r_dot = reference_velocities(eta, eta_dot, ref, lam)
    y = slotine_li_regressor(nu, nu_r, nu_r_dot)
    s_body = world_to_body(eta[3], s)
    tau = y @ theta - world_to_body(eta[3], k_d * s)
    rate = -np.asarray(params.gamma) * (y.T @ s_body)
    return LawOutput(tau=tau, theta_rate=rate, s=s, regressor=y, e_rows=s_body)


class SlotineLiLaw:
    name = 'slotine-li'
    summary = 'body-frame adaptive, 12 parameters'
    param_names = SLOTINE_LI_PARAM_NAMES
    frame = 'body'
    momentum_feedback = True
    gamma_presets = MappingProxyType({'recommended': SLOTINE_LI_GAMMA_RECOMMENDED,
                                      'default': SLOTINE_LI_GAMMA_RECOMMENDED})
    float_path = False
    vectorised = False
    parameters = ()                  # no parameters of its own

    def theta_of(self, mass: Sequence[float], damping_linear: Sequence[float],
                 damping_quadratic: Sequence[float]) -> list[float]:
        return SlotineLiParams.theta_of(mass, damping_linear, damping_quadratic)

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        return preset_gamma(self, preset, custom)

    def build(self, gains: LawGains) -> SlotineLiParams:
        return SlotineLiParams(k_d=gains.k_d, lam=gains.lam, gamma=gains.gamma,
                               theta0=gains.theta0)


SLOTINE_LI = register_law(SlotineLiLaw())
