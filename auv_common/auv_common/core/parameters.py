"""Node parameters as data: one spec per parameter, shared by the node, the YAML files,
the offline run and the command line, so a value means the same everywhere.

Pure (no rclpy): ``ros_parameters`` turns a spec into declared ROS parameters.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Generic, Mapping, Sequence, TypeVar

Core = TypeVar('Core')
BUILD_CACHE_SIZE = 256


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter: name, typed default, description and static range."""

    name: str
    default: Any                      # bool, int, float, str, or a list of float
    description: str
    read_only: bool = False           # structural: fixed for the node's lifetime
    low: float | None = None          # numeric range, as ROS descriptors show it
    high: float | None = None
    choices: Sequence[str] = ()

    def __post_init__(self) -> None:
        if isinstance(self.default, list):
            object.__setattr__(self, 'default', [float(v) for v in self.default])


@dataclass(frozen=True)
class NodeParameters(Generic[Core]):
    """The parameters of one node and the function that builds its core from them.

    ``build`` receives every parameter's value by name and returns the validated core
    configuration, raising ValueError with the reason for a bad value. ``shown`` (if
    given) gives the values a core puts in force for parameters a preset may override
    (the node writes them back, so a parameter always reads what is in force);
    ``implied`` (if given) gives, for the values given so far, the values ``shown`` in
    force and a change request (name -> value), the other parameters the change implies
    (a value given alone makes its preset custom).
    """

    node_name: str
    specs: tuple[ParamSpec, ...]
    build: Callable[[Mapping[str, Any]], Core]
    shown: Callable[[Core], Mapping[str, Any]] | None = None
    implied: Callable[[Mapping[str, Any], Mapping[str, Any], Mapping[str, Any]],
                      Mapping[str, Any]] | None = None
    _built: dict[str, Core] = field(default_factory=dict, init=False, compare=False,
                                    repr=False)

    def __post_init__(self) -> None:
        names = [s.name for s in self.specs]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:       # a node cannot declare a parameter twice
            raise ValueError(f'{self.node_name}: parameters declared twice: {", ".join(twice)}')

    def defaults(self) -> dict[str, Any]:
        return {s.name: s.default for s in self.specs}

    def values(self, overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Defaults updated with ``overrides``, each coerced to its parameter's type (as
        ROS would hold it); an unknown name or a wrong type is a ValueError."""
        specs = {s.name: s for s in self.specs}
        values = self.defaults()
        for key, value in (overrides or {}).items():
            if key not in specs:
                raise ValueError(f'{self.node_name}: unknown parameter {key!r}; known: '
                                 f'{", ".join(sorted(specs))}')
            values[key] = coerce(specs[key], value)
        return values

    def build_from(self, overrides: Mapping[str, Any] | None = None) -> Core:
        """The core built from the defaults updated with ``overrides``.

        Cores are frozen, so equal values give the same object: remembered (up to
        BUILD_CACHE_SIZE of them), because a batch of a thousand runs that differ only in
        a seed builds the same trajectory a thousand times (a tenth of its set-up)."""
        values = self.values(overrides)
        key = repr(sorted(values.items()))    # exact: repr round-trips floats
        core = self._built.get(key)
        if core is None:
            core = self.build(values)         # a ValueError is raised, never remembered
            if len(self._built) >= BUILD_CACHE_SIZE:
                self._built.clear()
            self._built[key] = core
        return core


def coerce(spec: ParamSpec, value: Any) -> Any:
    """``value`` as the type of ``spec.default`` (int -> float allowed, as ROS allows in
    YAML), or ValueError naming the parameter."""
    default = spec.default
    try:
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise TypeError
            return value
        if isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise TypeError
            return value
        if isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError
            return float(value)
        if isinstance(default, str):
            if not isinstance(value, str):
                raise TypeError
            return value
        if isinstance(value, (str, bytes)) or any(isinstance(v, bool) for v in value):
            raise TypeError
        if isinstance(default, tuple):      # a string array (a JSON list when recorded)
            if not all(isinstance(v, str) for v in value):
                raise TypeError
            return tuple(value)
        return [float(v) for v in value]
    except (TypeError, ValueError):
        kind = ('list of numbers' if isinstance(default, list) else
                'list of strings' if isinstance(default, tuple) else type(default).__name__)
        raise ValueError(f'parameter {spec.name} must be a {kind}, got {value!r}') from None


def _yaml_value(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    return '[' + ', '.join(_yaml_value(v) for v in value) + ']'


def to_yaml(spec: NodeParameters) -> str:
    """The package's config/<node>.yaml: every parameter at its default, described.

    Written by ``make config``; a test checks the installed files equal the specs.
    """
    lines = [f'# Parameters of {spec.node_name}_node (defaults). Every one is declared with '
             'a descriptor:', f'#   ros2 param describe /auv/{spec.node_name} <name>',
             f'/**/{spec.node_name}:', '  ros__parameters:']
    for s in spec.specs:
        lines.append(f'    # {s.description}' + (' [read-only]' if s.read_only else ''))
        lines.append(f'    {s.name}: {_yaml_value(s.default)}')
    return '\n'.join(lines) + '\n'
