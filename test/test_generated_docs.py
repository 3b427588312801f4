"""The parts of docs/ that the code defines are what `make docs` writes from it: the QoS
table of docs/architecture.md from auv_common/ros/qos.py, the flags of
docs/simulation.md from auv-sim's parser."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from test_docs import table_problems

from auv_bringup.cli import build_parser
from auv_common.ros import qos

ROOT = Path(__file__).resolve().parents[1]


def _tool():
    spec = importlib.util.spec_from_file_location('docs_tool', ROOT / 'tools' / 'docs.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


DOCS = _tool()


@pytest.mark.parametrize('page', sorted({page for page, _marker in DOCS.BLOCKS}))
def test_each_page_is_what_make_docs_writes(page):
    now, written = DOCS.generated()[ROOT / page]
    assert now == written, f'{page} differs from the code: run make docs'
    assert table_problems(written) == []


def test_the_qos_table_follows_the_profiles():
    text = DOCS.qos_tables()
    offered = DOCS.describe(qos.TOPIC_QOS['cmd_wrench'])
    assert f'| `cmd_wrench` | `geometry_msgs/msg/WrenchStamped` | controller | {offered} |' \
        in text
    assert DOCS.describe(QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=7,
                                    reliability=ReliabilityPolicy.BEST_EFFORT,
                                    durability=DurabilityPolicy.TRANSIENT_LOCAL)) == \
        'best effort, keep last 7, transient local'
    assert DOCS.describe(QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1)) == \
        'reliable, keep all, volatile'


def test_the_flags_table_lists_every_flag_with_its_default():
    text = DOCS.flags_tables(build_parser())
    parser = build_parser()
    for action in parser._actions:
        if action.option_strings == ['-h', '--help']:
            continue
        flag = max(action.option_strings, key=len)
        row, = (line for line in text.splitlines()
                if line.startswith((f'| `{flag} ', f'| `{flag}` ')))
        default = DOCS.shown_default(action)
        assert (f'| `{default}` |' in row) if default else ('|  |' in row), row
    assert '| `--dt SECONDS` | `0.01` |' in text
    assert '| `--plant paper\\|body\\|body6` | `paper` |' in text


def test_a_page_without_its_markers_is_an_error():
    with pytest.raises(ValueError, match='no <!-- x:begin -->'):
        DOCS.between_markers('no markers here', 'x', 'text')
    assert DOCS.between_markers('a\n<!-- x:begin -->\nold\n<!-- x:end -->\nb', 'x', 'new') == \
        'a\n<!-- x:begin -->\nnew\n<!-- x:end -->\nb'
