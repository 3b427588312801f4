"""The trajectories: one module each, registered by name (scenarios/base.py says what a
scenario provides). Every module of this package is imported before the registry
answers, the built-in ones first, in the order of the ``scenario`` parameter's choices."""
from __future__ import annotations

import importlib
import pkgutil

from auv_common.core.parameters import ParamSpec
from auv_common.core.validation import choice

from .base import FloatPath, Path, Scenario, register_scenario, registered  # noqa: F401

BUILTIN = ('paper_circle', 'paper_spiral', 'helix', 'waypoints', 'lawnmower', 'excite')
NOT_SCENARIOS = ('base', 'common')
_loaded = False


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    found = sorted(m.name for m in pkgutil.iter_modules(__path__)
                   if m.name not in NOT_SCENARIOS)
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


def scenario_names() -> tuple[str, ...]:
    """The registered scenarios: the ``scenario`` parameter's and ``--scenario``'s choices."""
    return tuple(_ordered())


def all_scenarios() -> tuple[Scenario, ...]:
    return tuple(_ordered().values())


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name`` (ValueError listing the choices)."""
    _load()
    entry = registered().get(name) if isinstance(name, str) else None
    if entry is None:
        choice('scenario', name, scenario_names())       # raises, naming the choices
        raise AssertionError(name)
    return entry


def scenario_parameters() -> tuple[ParamSpec, ...]:
    """Every scenario's node parameters, each once, in registration order. Scenarios may
    share a parameter (the same ParamSpec); two different ones of a name are refused."""
    specs: dict[str, tuple[str, ParamSpec]] = {}
    for scenario in all_scenarios():
        for spec in scenario.parameters:
            seen = specs.setdefault(spec.name, (scenario.name, spec))
            if seen[1] != spec:
                raise ValueError(f'parameter {spec.name!r} of scenario {scenario.name!r} '
                                 f'differs from the one of {seen[0]!r}')
    return tuple(spec for _, spec in specs.values())
