"""Computed torque: Slotine-Li with Gamma = 0, its parameters fixed at the initial
estimate (the nominal vehicle scaled by alpha0_fraction)."""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

from .base import register_law
from .slotine_li import SLOTINE_LI_PARAM_NAMES, SlotineLiLaw


class ComputedTorqueLaw(SlotineLiLaw):
    name = 'computed-torque'
    summary = 'slotine-li with fixed nominal parameters'
    gamma_presets: Mapping[str, tuple[float, ...]] = MappingProxyType({})

    def gamma(self, preset: str, custom: tuple[float, ...]) -> tuple[float, ...]:
        return (0.0,) * len(SLOTINE_LI_PARAM_NAMES)      # whatever the preset


COMPUTED_TORQUE = register_law(ComputedTorqueLaw())
