"""Slotine-Li in Fossen's form (slotine_li.py, docs/control.md 4): body frame, 12
parameters, the loop's rate feedback includes M Lambda."""
from __future__ import annotations

from types import MappingProxyType
from typing import Sequence

from ..slotine_li import SLOTINE_LI_GAMMA_RECOMMENDED, SLOTINE_LI_PARAM_NAMES, SlotineLiParams
from .base import LawGains, preset_gamma, register_law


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

    def theta_of(self, mass: Sequence[float], damping_linear: Sequence[float],
                 damping_quadratic: Sequence[float]) -> list[float]:
        return SlotineLiParams.theta_of(mass, damping_linear, damping_quadratic)

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        return preset_gamma(self, preset, custom)

    def build(self, gains: LawGains) -> SlotineLiParams:
        return SlotineLiParams(k_d=gains.k_d, lam=gains.lam, gamma=gains.gamma,
                               theta0=gains.theta0)


SLOTINE_LI = register_law(SlotineLiLaw())
