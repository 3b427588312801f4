"""Declares a NodeParameters spec on an rclpy node and keeps its core config in step.

Every parameter is declared with a typed default and a descriptor. A change at run time
rebuilds the core config through the spec's ``build``; a value the core refuses is
rejected with its reason and the old configuration stays in force. Read-only parameters
(rclpy refuses those) and ``use_sim_time`` are start-only.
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


class DeclaredParameters(Generic[Core]):
    """The live, validated core config of a node; ``core`` is always a valid one."""

    def __init__(self, node: Node, spec: NodeParameters[Core],
                 on_change: Callable[[Core], None] | None = None) -> None:
        self._node = node
        self._spec = spec
        self._on_change = on_change
        for s in spec.specs:
            node.declare_parameter(s.name, s.default, _descriptor(s))
        self.values: dict[str, Any] = {s.name: self._read(s) for s in spec.specs}
        self.core: Core = spec.build(self.values)   # ValueError at start: the node refuses
        node.add_on_set_parameters_callback(self._on_set)

    def _read(self, s: ParamSpec) -> Any:
        value = self._node.get_parameter(s.name).value
        return list(value) if isinstance(s.default, list) else value

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        specs = {s.name: s for s in self._spec.specs}
        for p in params:
            if p.name in START_ONLY:
                reason = (f'{p.name} is start-only: {START_ONLY[p.name]}; restart the node '
                          'to change it')
                self._node.get_logger().warning(f'parameter change refused: {reason}')
                return SetParametersResult(successful=False, reason=reason)
            s = specs.get(p.name)
            if s is None:
                continue            # not ours
            if p.type_ != _type_of(s) and not (
                    p.type_ == Parameter.Type.INTEGER and _type_of(s) == Parameter.Type.DOUBLE):
                return SetParametersResult(
                    successful=False,
                    reason=f'{p.name}: expected {_type_of(s).name}, got {p.type_.name}')
            candidate[p.name] = list(p.value) if isinstance(s.default, list) else p.value
        try:
            core = self._spec.build(candidate)
        except ValueError as exc:
            self._node.get_logger().warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        self.values, self.core = candidate, core
        if self._on_change is not None:
            self._on_change(core)
        return SetParametersResult(successful=True)


def declare(node: Node, spec: NodeParameters[Core],
            on_change: Callable[[Core], None] | None = None) -> DeclaredParameters[Core]:
    """Declare ``spec`` on ``node``; raises ValueError if the start values are invalid."""
    return DeclaredParameters(node, spec, on_change)
