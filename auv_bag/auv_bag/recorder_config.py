"""The recorder's parameters: declared with descriptors, validated in one place (a bad
value is refused with the reason), built into a frozen RecorderConfig.

Pure: no rclpy (the node declares them through auv_common.ros.ros_parameters).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping

from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.validation import choice, finite_scalar
from auv_common.ros import topics


@dataclass(frozen=True)
class RecorderConfig:
    """Validated recorder parameters."""

    bag_dir: str
    topics: tuple[str, ...]
    run_metadata: Mapping[str, Mapping[str, str]]
    loop_reliability: str = 'reliable'
    history_depth: int = 1000
    queue_limit_mb: int = 256
    rescan_period: float = 0.5
    read_parameters: bool = True
    controller: str = 'controller'


def parse_run_metadata(text: str) -> dict[str, dict[str, str]]:
    """``run_metadata`` JSON: an object of record name -> {key: string value}."""
    try:
        doc = json.loads(text or '{}')
    except json.JSONDecodeError as exc:
        raise ValueError(f'run_metadata must be a JSON object, got {text!r}: {exc}') from None
    if not isinstance(doc, dict):
        raise ValueError(f'run_metadata must be a JSON object, got {type(doc).__name__}')
    for name, record in doc.items():
        if not isinstance(record, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in record.items()):
            raise ValueError(f'run_metadata[{name!r}] must be an object of string values, '
                             f'got {record!r}')
    return doc


def _bounded_int(name: str, value: Any, low: int, high: int) -> int:
    v = int(value)
    if not low <= v <= high:
        raise ValueError(f'{name} must be within [{low}, {high}], got {v}')
    return v


def _build(values: Mapping[str, Any]) -> RecorderConfig:
    bag_dir = str(values['bag_dir']).strip()
    if not bag_dir:
        raise ValueError('bag_dir is required: the directory to create for the bag, '
                         'e.g. -p bag_dir:=bags/run1')
    names = tuple(str(t).strip() for t in values['topics'])
    if not names or any(not t for t in names):
        raise ValueError(f'topics must be a non-empty list of topic names or patterns, '
                         f'got {list(names)}')
    return RecorderConfig(
        bag_dir, names, parse_run_metadata(str(values['run_metadata'])),
        choice('loop_reliability', values['loop_reliability'], topics.LOOP_RELIABILITY),
        _bounded_int('history_depth', values['history_depth'], *DEPTH_RANGE),
        _bounded_int('queue_limit_mb', values['queue_limit_mb'], *QUEUE_MB_RANGE),
        finite_scalar('rescan_period', values['rescan_period'], low=RESCAN_RANGE[0],
                      high=RESCAN_RANGE[1]),
        bool(values['read_parameters']), str(values['controller']).strip())


DEPTH_RANGE = (10, 100_000)
QUEUE_MB_RANGE = (1, 16_384)
RESCAN_RANGE = (0.05, 10.0)

RECORDER_PARAMETERS: NodeParameters[RecorderConfig] = NodeParameters(
    node_name='recorder',
    specs=(
        ParamSpec('bag_dir', '', 'Bag directory to create; must not exist or be empty',
                  read_only=True),
        # a tuple, not a list: ParamSpec turns list defaults into floats
        ParamSpec('topics', topics.RECORDED_BY_DEFAULT,
                  'Topics to record: names or glob patterns (* also matches /); relative '
                  'ones resolve in the node namespace, "/*" is every topic', read_only=True),
        ParamSpec('run_metadata', '{}',
                  'JSON object: record name -> {key: string}; each becomes an MCAP '
                  'Metadata record (on the command line quote it as YAML text: '
                  '-p "run_metadata:=\'{...}\'")', read_only=True),
        ParamSpec('loop_reliability', 'reliable', 'reliable: request reliable delivery '
                  'wherever the publishers offer it (nothing lost while they keep it); '
                  'best_effort: never ask for retransmission (less CPU for the publishers; '
                  'a message can be lost when the machine is overloaded)', read_only=True,
                  choices=topics.LOOP_RELIABILITY),
        ParamSpec('history_depth', 1000, 'Messages each subscription holds for the '
                  'recorder between two takes', read_only=True, low=DEPTH_RANGE[0],
                  high=DEPTH_RANGE[1]),
        ParamSpec('queue_limit_mb', 256, 'Memory for messages taken but not yet written '
                  '(MiB); a message beyond it is counted lost, the recorder never waits '
                  'for the disk', read_only=True, low=QUEUE_MB_RANGE[0],
                  high=QUEUE_MB_RANGE[1]),
        ParamSpec('rescan_period', 0.5, 'Seconds between two looks at the graph for new '
                  'topics and publishers', read_only=True, low=RESCAN_RANGE[0],
                  high=RESCAN_RANGE[1]),
        ParamSpec('read_parameters', True, 'Read the parameters of every node in the '
                  'namespace into the bag metadata', read_only=True),
        ParamSpec('controller', 'controller', 'The controller node (relative names in '
                  'the recorder\'s namespace): every topic it subscribes to or publishes is '
                  'recorded, remapped or not, and the bag names its odometry, reference, '
                  'command and estimate topics; empty: none', read_only=True),
    ),
    build=_build,
)


__all__ = ['RECORDER_PARAMETERS', 'RecorderConfig', 'parse_run_metadata']
