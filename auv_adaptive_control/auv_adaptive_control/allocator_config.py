"""Parameters of allocator_node and the validated config they build (pure)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from auv_common.core.allocation import Allocator
from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.thrusters import PRESETS, layout
from auv_common.core.validation import finite_scalar


@dataclass(frozen=True)
class AllocatorNodeConfig:
    allocator: Allocator
    command_timeout: float     # s: older (by stamp) or no command this long: zero thrust
    max_wrench: float          # a component beyond this in magnitude is refused as absurd


def _build(v: Mapping[str, Any]) -> AllocatorNodeConfig:
    return AllocatorNodeConfig(
        allocator=Allocator(layout(v['layout'])),
        command_timeout=finite_scalar('command_timeout', v['command_timeout'], low=1e-3,
                                      high=60.0),
        max_wrench=finite_scalar('max_wrench', v['max_wrench'], low=1e-3, high=1e9))


ALLOCATOR_PARAMETERS: NodeParameters[AllocatorNodeConfig] = NodeParameters(
    node_name='allocator',
    specs=(
        ParamSpec('layout', 'bluerov2-heavy', 'thruster layout: a preset (' + ', '.join(PRESETS)
                  + ') or the path of a layout YAML file', read_only=True),
        ParamSpec('command_timeout', 0.5, 'a command stamped this much older than the '
                  "node's clock, or no command for this long (s), gives zero thrust",
                  low=1e-3, high=60.0),
        ParamSpec('max_wrench', 1e5, 'a command with a force (N) or moment (N m) component '
                  'beyond this in magnitude is refused as absurd: zero thrust instead',
                  low=1e-3, high=1e9),
    ),
    build=_build,
)
