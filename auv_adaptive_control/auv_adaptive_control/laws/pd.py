"""Baseline PD: the same K_D s feedback as the paper's law (world frame), no
feedforward, nothing adapted."""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Sequence

import numpy as np

from .base import (
    PAPER_K_D,
    PAPER_LAMBDA,
    LawGains,
    LawOutput,
    gains_4,
    register_law,
    tracking_errors,
)


@dataclass(frozen=True)
class PDParams:
    k_d: tuple[float, ...] = PAPER_K_D
    lam: tuple[float, ...] = PAPER_LAMBDA

    names: tuple[str, ...] = ()
    frame = 'world'
    gamma: tuple[float, ...] = ()
    theta0: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        k_d, lam = gains_4(self.k_d, self.lam)
        object.__setattr__(self, 'k_d', k_d)
        object.__setattr__(self, 'lam', lam)

    @staticmethod
    def theta_of(mass, damping_linear, damping_quadratic) -> list[float]:
        return []

    def evaluate(self, eta, eta_dot, ref, theta) -> LawOutput:
        e_p, e_v = tracking_errors(eta, eta_dot, ref)
        s = e_v + np.asarray(self.lam) * e_p
        return LawOutput(tau=-np.asarray(self.k_d) * s, theta_rate=np.zeros(0), s=s,
                         regressor=np.zeros((4, 0)), e_rows=s)


class PDLaw:
    name = 'pd'
    summary = 'K_D s only'
    param_names: tuple[str, ...] = ()
    frame = 'world'
    momentum_feedback = False
    gamma_presets: Mapping[str, tuple[float, ...]] = MappingProxyType({})
    float_path = False
    vectorised = False
    parameters = ()                  # no parameters of its own

    def theta_of(self, mass: Sequence[float], damping_linear: Sequence[float],
                 damping_quadratic: Sequence[float]) -> list[float]:
        return []

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        return ()                   # nothing is adapted, whatever the preset

    def build(self, gains: LawGains) -> PDParams:
        return PDParams(k_d=gains.k_d, lam=gains.lam)


PD = register_law(PDLaw())
