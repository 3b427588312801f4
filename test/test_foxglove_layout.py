"""docs/foxglove/auv_layout.json: a Foxglove layout (panels by id, a mosaic of those ids)
whose every topic is one the project publishes under the default namespace, and whose
every plotted field exists in that topic's message type."""
from __future__ import annotations

import importlib
import json
import re
from pathlib import Path

import pytest

from auv_adaptive_control.allocator_node import ACHIEVABLE, NORMALIZED, SETPOINTS
from auv_common.ros import topics

LAYOUT = Path(__file__).resolve().parents[1] / 'docs' / 'foxglove' / 'auv_layout.json'
PANEL_ID = re.compile(r'^[A-Za-z0-9]+![A-Za-z0-9]+$')
PUBLISHED = {
    **{topics.resolve(t): ty for t, ty in {**topics.TYPES, **topics.VIEW_TYPES}.items()},
    **{topics.resolve(t): 'std_msgs/msg/Float64MultiArray' for t in (SETPOINTS, NORMALIZED)},
    topics.resolve(ACHIEVABLE): 'geometry_msgs/msg/WrenchStamped',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}


@pytest.fixture(scope='module')
def layout():
    return json.loads(LAYOUT.read_text())


def mosaic_ids(node) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert set(node) >= {'first', 'second', 'direction'}, node
    return mosaic_ids(node['first']) + mosaic_ids(node['second'])


def topic_of(message_path: str) -> str:
    """The topic of a Foxglove message path: the longest published name it starts
    with (cmd_wrench/achievable before cmd_wrench), or the part before its first dot."""
    known = [t for t in PUBLISHED if message_path.startswith(t + '.')]
    return max(known, key=len) if known else message_path.split('.')[0]


def message_class(ros_type: str):
    package, _, name = ros_type.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def named_topics(layout) -> dict[str, list[str]]:
    """topic -> the message paths (after the topic name) the layout reads from it."""
    out: dict[str, list[str]] = {}
    for panel_id, cfg in layout['configById'].items():
        kind = panel_id.split('!')[0]
        if kind == '3D':
            for topic in cfg['topics']:
                out.setdefault(topic, [])
        elif kind == 'Plot':
            for series in cfg['paths']:
                topic = topic_of(series['value'])
                out.setdefault(topic, []).append(series['value'][len(topic) + 1:])
        elif kind == 'DiagnosticSummary':
            out.setdefault(cfg['topicToRender'], [])
    return out


def test_the_layout_is_a_foxglove_layout(layout):
    assert set(layout) >= {'configById', 'layout', 'globalVariables', 'userNodes'}
    ids = mosaic_ids(layout['layout'])
    assert sorted(ids) == sorted(layout['configById'])       # every panel placed once
    assert all(PANEL_ID.match(i) for i in ids), ids
    kinds = {i.split('!')[0] for i in ids}
    assert {'3D', 'Plot'} <= kinds


def test_every_topic_it_names_is_published_by_the_project(layout):
    named = named_topics(layout)
    assert set(named) - set(PUBLISHED) == set()
    three_d = next(c for i, c in layout['configById'].items() if i.startswith('3D!'))
    assert {topics.resolve(topics.REFERENCE_PATH), topics.resolve(topics.ODOM_TRAIL)} <= set(
        three_d['topics'])                                 # both paths in the 3-D view
    plotted = {t for t, paths in named.items() if paths}
    assert {topics.resolve(t) for t in (topics.ODOM, topics.REFERENCE_POSE, topics.CMD_WRENCH,
                                        topics.ALPHA_HAT)} <= plotted


def test_every_plotted_field_exists_in_its_message(layout):
    for topic, paths in named_topics(layout).items():
        msg = message_class(PUBLISHED[topic])()
        for path in paths:
            value = msg
            for part in path.split('.'):
                name, _, index = part.partition('[')
                value = getattr(value, name)      # AttributeError: no such field
                if index:
                    assert hasattr(value, '__getitem__'), (topic, path)
                    value = 0.0
            assert isinstance(value, float), (topic, path)
