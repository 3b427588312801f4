"""The actuator envelope and gains a controller may command with while active (pure).

While the lifecycle is active the values in force at activation are a hard bound: a
change that raises any saturation limit or gain (K_D, Lambda, Gamma) above it is refused
with the reason; lowering, and raising back up to the bound, are allowed. A larger
envelope is set while inactive and takes effect with the next activation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence


@dataclass(frozen=True)
class Envelope:
    saturation: tuple[float, ...]
    k_d: tuple[float, ...]
    lam: tuple[float, ...]
    gamma: tuple[float, ...]

    @classmethod
    def of(cls, config) -> Envelope:
        """The envelope of a ControllerNodeConfig."""
        law = config.law
        return cls(tuple(config.saturation), tuple(law.k_d), tuple(law.lam), tuple(law.gamma))


def _raised(name: str, new: Sequence[float], bound: Sequence[float]) -> str | None:
    if len(new) != len(bound):
        return f'{name} changes size ({len(bound)} -> {len(new)})'
    for i, (x, b) in enumerate(zip(new, bound)):
        if x > b:
            return f'{name}[{i}] {x:g} > {b:g}'
    return None


def raise_problem(bound: Envelope, new: Envelope) -> str | None:
    """Why ``new`` goes beyond ``bound`` (the envelope at activation), or None."""
    raised = [p for p in (_raised('saturation', new.saturation, bound.saturation),
                          _raised('k_d', new.k_d, bound.k_d),
                          _raised('lambda', new.lam, bound.lam),
                          _raised('gamma', new.gamma, bound.gamma)) if p]
    if not raised:
        return None
    return (f'raising the envelope while active is refused ({"; ".join(raised)}, the value '
            'in force at activation): deactivate, set it, then activate')
