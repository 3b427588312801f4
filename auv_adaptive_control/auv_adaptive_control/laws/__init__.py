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


def get_law(name: str) -> Law:
    """The law called ``name`` (ValueError listing the choices)."""
    return LAWS.get(name)
