"""The trajectories: one module each, registered by name (scenarios/base.py says what a
scenario provides). Every module of this package is imported before the registry
answers, the built-in ones first, in the order of the ``scenario`` parameter's choices."""
from __future__ import annotations

from auv_common.core.parameters import ParamSpec

from .base import BUILTIN, SCENARIOS, FloatPath, Path, Scenario, register_scenario, registered  # noqa: F401


def scenario_names() -> tuple[str, ...]:
    """The registered scenarios: the ``scenario`` parameter's and ``--scenario``'s choices."""
    return SCENARIOS.names()


def all_scenarios() -> tuple[Scenario, ...]:
    return SCENARIOS.entries()


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name`` (ValueError listing the choices)."""
    return SCENARIOS.get(name)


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
