"""The paper's law (law.py: Sahu & Subudhi eqs. 9-11 and 37): world frame, 8 parameters,
the float path of the controller node and the batch's vectorised engine."""
from __future__ import annotations

from types import MappingProxyType
from typing import Sequence

from ..law import GAMMA_PRESETS, PAPER_PARAM_NAMES, PaperLawParams
from .base import LawGains, preset_gamma, register_law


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

    def theta_of(self, mass: Sequence[float], damping_linear: Sequence[float],
                 damping_quadratic: Sequence[float]) -> list[float]:
        return PaperLawParams.theta_of(mass, damping_linear, damping_quadratic)

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        return preset_gamma(self, preset, custom)

    def build(self, gains: LawGains) -> PaperLawParams:
        return PaperLawParams(k_d=gains.k_d, lam=gains.lam, gamma=gains.gamma,
                              alpha0=gains.theta0)


PAPER = register_law(PaperLaw())
