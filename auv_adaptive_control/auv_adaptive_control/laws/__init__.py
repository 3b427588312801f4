"""The control laws: one module each, registered by name (laws/base.py says what a law
provides). Every module of this package is imported before the registry answers, the
built-in ones first, in the order of the ``law`` parameter's choices."""
from __future__ import annotations

from .base import (  # noqa: F401
    BUILTIN,
    LAWS,
    FloatLawParams,
    Law,
    LawGains,
    LawParams,
    law_parameter_name,
    preset_gamma,
    register_law,
    registered,
)


def law_names() -> tuple[str, ...]:
    """The registered laws' names: the ``law`` parameter's and ``--law``'s choices."""
    return LAWS.names()


def all_laws() -> tuple[Law, ...]:
    """The registered laws, in the order of :func:`law_names`."""
    return LAWS.entries()


def adaptive_laws() -> tuple[Law, ...]:
    """The registered laws that adapt their estimate (Gamma presets of their own; a law
    without them has Gamma fixed), in the order of :func:`law_names`."""
    return tuple(law for law in all_laws() if law.gamma_presets)


def get_law(name: str) -> Law:
    """The law called ``name`` (ValueError listing the choices)."""
    return LAWS.get(name)
