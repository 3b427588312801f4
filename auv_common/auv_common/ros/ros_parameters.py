"""Declares a NodeParameters spec on an rclpy node and keeps its core config in step.

Every parameter is declared with a typed default and a descriptor. A change at run time
rebuilds the core config through the spec's ``build``; a value the core refuses (or the
node's own ``check`` of the new core, such as a limit raised while commanding) is
rejected with its reason and the old configuration stays in force. Read-only parameters
(rclpy refuses those) and ``use_sim_time`` are start-only.

Values in force: where a preset decides a parameter's value (the spec's ``shown``), the
parameter is set to what is in force, at the start and with every change (a pre-set
callback adds them to the change, so they are set together and announced on
/parameter_events), so ``ros2 param get`` and a recorder's parameter snapshot read the
values the node uses; the values given (``values``) are what the next build starts from.
A change also carries what it implies (the spec's ``implied``).
"""
from __future__ import annotations

from typing import Any, Callable, Generic, TypeVar

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from auv_common.core.parameters import NodeParameters, ParamSpec

Core = TypeVar('Core')
# rclpy's own parameters that no project node lets change at run time, and why
START_ONLY = {'use_sim_time': 'switching clocks at run time would freeze time and every '
                              'timeout on a vehicle'}


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.choices:
        desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    if spec.low is not None and spec.high is not None:
        if isinstance(spec.default, bool):
            pass
        elif isinstance(spec.default, int):
            desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                               step=0)]
        elif isinstance(spec.default, float):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low), to_value=float(spec.high), step=0.0)]
    return desc


def _type_of(spec: ParamSpec) -> Parameter.Type:
    if isinstance(spec.default, list):
        return Parameter.Type.DOUBLE_ARRAY
    return Parameter.Type.from_parameter_value(spec.default)


def _parameter(spec: ParamSpec, value: Any) -> Parameter:
    if isinstance(spec.default, list):       # typed: an empty list has no type of its own
        return Parameter(spec.name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
    return Parameter(spec.name, _type_of(spec), value)


class DeclaredParameters(Generic[Core]):
    """The live, validated core config of a node; ``core`` is always a valid one."""

    def __init__(self, node: Node, spec: NodeParameters[Core],
                 on_change: Callable[[Core], None] | None = None,
                 check: Callable[[Core], str | None] | None = None,
                 build: Callable[[dict[str, Any]], Core] | None = None) -> None:
        self._node = node
        self._spec = spec
        self._build = build or spec.build
        self._specs = {s.name: s for s in spec.specs}
        self._on_change = on_change
        self._check = check
        self._showing = False
        self._trial: tuple[dict[str, Any], Core] | None = None
        self._display: set[str] = set()
        for s in spec.specs:
            node.declare_parameter(s.name, s.default, _descriptor(s))
        self.values: dict[str, Any] = {s.name: self._read(s) for s in spec.specs}
        self.core: Core = self._build(self.values)   # ValueError at start: the node refuses
        node.add_pre_set_parameters_callback(self._pre_set)
        node.add_on_set_parameters_callback(self._on_set)
        self.show(self.core)

    def _read(self, s: ParamSpec) -> Any:
        value = self._node.get_parameter(s.name).value
        return list(value) if isinstance(s.default, list) else value

    def rebuild(self) -> Core:
        """The core of the values given, built again (the node's ``build`` depends on
        something besides them: a measurement), in force and shown; ValueError (the old
        core kept) if it cannot be built."""
        core = self._build(self.values)
        self.show(core)
        return core

    def show(self, core: Core) -> None:
        """Put ``core`` in force and set the parameters a preset decides to the values
        it uses. The values given stay what later changes start from (``values``)."""
        self.core = core
        shown = self._not_shown(core, {})
        if shown:
            self._showing = True
            try:
                self._node.set_parameters_atomically(
                    [_parameter(self._specs[k], v) for k, v in shown.items()])
            finally:
                self._showing = False

    def shown(self) -> dict[str, Any]:
        """The values in force of the parameters a preset decides."""
        if self._spec.shown is None:
            return {}
        return {k: list(v) if isinstance(self._specs[k].default, list) else v
                for k, v in self._spec.shown(self.core).items()}

    def _not_shown(self, core: Core, setting: dict[str, Any]) -> dict[str, Any]:
        """The values ``core`` puts in force that the parameters (after ``setting``) do
        not hold."""
        if self._spec.shown is None:
            return {}
        out = {}
        for k, v in self._spec.shown(core).items():
            v = list(v) if isinstance(self._specs[k].default, list) else v
            if v != (setting[k] if k in setting else self._read(self._specs[k])):
                out[k] = v
        return out

    def _pre_set(self, params: list[Parameter]) -> list[Parameter]:
        """A change, with the parameters it implies and the values it puts in force."""
        self._display = set()
        if self._showing:
            return params
        changes = {p.name: self._value(p) for p in params if p.name in self._specs}
        if not changes or any(p.name in START_ONLY for p in params):
            return params
        implied = (dict(self._spec.implied(self.values, self.shown(), changes))
                   if self._spec.implied else {})
        candidate = {**self.values, **changes, **implied}
        try:
            core = self._build(candidate)
        except ValueError:
            return params               # refused in _on_set, with the reason
        self._trial = (candidate, core)
        display = self._not_shown(core, {**changes, **implied})
        self._display = set(display) - set(changes) - set(implied)
        by_name = {p.name: p for p in params}
        by_name.update({k: _parameter(self._specs[k], v)
                        for k, v in {**implied, **display}.items()})
        return list(by_name.values())

    def _value(self, p: Parameter) -> Any:
        return list(p.value) if isinstance(self._specs[p.name].default, list) else p.value

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        if self._showing:
            return SetParametersResult(successful=True)
        display, self._display = self._display, set()     # shown only: not given values
        candidate = dict(self.values)
        specs = self._specs
        for p in params:
            if p.name in START_ONLY:
                reason = (f'{p.name} is start-only: {START_ONLY[p.name]}; restart the node '
                          'to change it')
                self._node.get_logger().warning(f'parameter change refused: {reason}')
                return SetParametersResult(successful=False, reason=reason)
            s = specs.get(p.name)
            if s is None or p.name in display:
                continue            # not ours, or a value in force shown
            if p.type_ != _type_of(s) and not (
                    p.type_ == Parameter.Type.INTEGER and _type_of(s) == Parameter.Type.DOUBLE):
                return SetParametersResult(
                    successful=False,
                    reason=f'{p.name}: expected {_type_of(s).name}, got {p.type_.name}')
            candidate[p.name] = list(p.value) if isinstance(s.default, list) else p.value
        trial, self._trial = self._trial, None
        try:
            core = (trial[1] if trial is not None and trial[0] == candidate
                    else self._build(candidate))
        except ValueError as exc:
            return self._refuse(str(exc))
        problem = self._check(core) if self._check is not None else None
        if problem:
            return self._refuse(problem)
        self.values, self.core = candidate, core
        if self._on_change is not None:
            self._on_change(core)
        return SetParametersResult(successful=True)

    def _refuse(self, reason: str) -> SetParametersResult:
        self._node.get_logger().warning(f'parameter change refused: {reason}')
        return SetParametersResult(successful=False, reason=reason)


def declare(node: Node, spec: NodeParameters[Core],
            on_change: Callable[[Core], None] | None = None,
            check: Callable[[Core], str | None] | None = None,
            build: Callable[[dict[str, Any]], Core] | None = None
            ) -> DeclaredParameters[Core]:
    """Declare ``spec`` on ``node``; raises ValueError if the start values are invalid.
    ``check``: the node's own veto of a new core at run time (a reason, or None);
    ``build``: the node's way of building it from the values (default: the spec's)."""
    return DeclaredParameters(node, spec, on_change, check, build)
