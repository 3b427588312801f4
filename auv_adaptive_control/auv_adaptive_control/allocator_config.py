"""Parameters of allocator_node and the validated config they build (pure)."""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from auv_common.core.allocation import Allocator
from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.thrusters import PRESETS, layout
from auv_common.core.validation import finite_scalar

# a ROS topic name, relative, absolute or private; every token starts with a letter or _
TOPIC_NAME = re.compile(r'(~/|/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')


@dataclass(frozen=True)
class AllocatorNodeConfig:
    allocator: Allocator
    command_timeout: float     # s: older (by stamp) or no command this long: zero thrust
    max_wrench: float          # a component beyond this in magnitude is refused as absurd
    thruster_topics: tuple[str, ...] = ()   # one std_msgs/Float64 topic per thruster


def thruster_topics(pattern: str, names: Sequence[str]) -> tuple[str, ...]:
    """The topic of each thruster from ``pattern`` with {name}, {index} (0-based, the
    thruster's place in the layout) and {number} (index + 1) filled in; () for ''.
    ValueError when the pattern names another field, gives two thrusters one topic, or
    gives a name that is not a ROS topic name."""
    if not pattern:
        return ()
    try:
        out = tuple(pattern.format(name=n, index=i, number=i + 1) for i, n in enumerate(names))
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f'thruster_topic_pattern {pattern!r}: only {{name}}, {{index}} and '
                         f'{{number}} can be filled in ({type(exc).__name__}: {exc})') from None
    if len(set(out)) != len(out):
        raise ValueError(f'thruster_topic_pattern {pattern!r} gives two thrusters the same '
                         'topic: put {name}, {index} or {number} in it')
    for topic in out:
        if not TOPIC_NAME.fullmatch(topic):
            raise ValueError(f'thruster_topic_pattern {pattern!r} gives {topic!r}, not a ROS '
                             'topic name (letters, digits, _ and /; no token starting with '
                             'a digit)')
    return out


def _build(v: Mapping[str, Any]) -> AllocatorNodeConfig:
    allocator = Allocator(layout(v['layout']))
    return AllocatorNodeConfig(
        allocator=allocator,
        command_timeout=finite_scalar('command_timeout', v['command_timeout'], low=1e-3,
                                      high=60.0),
        max_wrench=finite_scalar('max_wrench', v['max_wrench'], low=1e-3, high=1e9),
        thruster_topics=thruster_topics(v['thruster_topic_pattern'], allocator.layout.names))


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
        ParamSpec('thruster_topic_pattern', '', 'also publish each thruster\'s force (N) as '
                  'std_msgs/Float64 on its own topic, as Gazebo\'s thruster plugin takes it: '
                  'a pattern with {name}, {index} (0-based) or {number} (1-based), e.g. '
                  '/model/bluerov2_heavy/joint/thruster{number}_joint/cmd_thrust; empty: none',
                  read_only=True),
    ),
    build=_build,
)
