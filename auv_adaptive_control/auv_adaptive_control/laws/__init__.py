"""The control laws: one module each, registered by name (laws/base.py says what a law
provides). Every module of this package is imported before the registry answers, the
built-in ones first, in the order of the ``law`` parameter's choices."""
from __future__ import annotations

import importlib
import pkgutil

from auv_common.core.validation import choice
from .base import (FloatLawParams, Law, LawGains, LawParams, preset_gamma,  # noqa: F401
                   register_law, registered)

BUILTIN = ('paper', 'slotine_li', 'pd', 'computed_torque')
_loaded = False


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    found = sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name != 'base')
    for module in (*BUILTIN, *(m for m in found if m not in BUILTIN)):
        importlib.import_module(f'{__name__}.{module}')


def _rank(entry: object) -> int:
    module = type(entry).__module__.rpartition('.')[2]
    return BUILTIN.index(module) if module in BUILTIN else len(BUILTIN)


def _ordered() -> dict:
    """The registry, the built-in modules' entries first in BUILTIN's order (whatever
    order they were imported in), then the others in registration order."""
    _load()
    return dict(sorted(registered().items(), key=lambda item: _rank(item[1])))


def law_names() -> tuple[str, ...]:
    """The registered laws' names: the ``law`` parameter's and ``--law``'s choices."""
    return tuple(_ordered())


def all_laws() -> tuple[Law, ...]:
    """The registered laws, in the order of :func:`law_names`."""
    return tuple(_ordered().values())


def get_law(name: str) -> Law:
    """The law called ``name`` (ValueError listing the choices)."""
    _load()
    entry = registered().get(name) if isinstance(name, str) else None
    if entry is None:
        choice('law', name, law_names())       # raises, naming the choices
        raise AssertionError(name)
    return entry
