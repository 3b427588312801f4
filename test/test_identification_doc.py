"""docs/identification.md's tables are what bench/identification.py writes from
docs/identification.json: the block between the markers is the bench's table of that
data (so the page cannot disagree with its numbers), it renders, and it has a row per
case of the bench."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from test_docs import table_problems

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / 'docs' / 'identification.md'
DATA = ROOT / 'docs' / 'identification.json'


def _bench():
    sys.path.insert(0, str(ROOT / 'bench'))
    try:
        import identification
    finally:
        sys.path.remove(str(ROOT / 'bench'))
    return identification


def _block(bench) -> str:
    page = PAGE.read_text()
    begin, end = f'<!-- {bench.MARKER}:begin -->\n', f'\n<!-- {bench.MARKER}:end -->'
    assert begin in page and end in page, 'the markers of the generated tables'
    return page.split(begin, 1)[1].split(end, 1)[0]


def test_the_page_holds_the_bench_tables_of_its_data() -> None:
    bench = _bench()
    data = json.loads(DATA.read_text())
    block = _block(bench)
    assert block == bench.table(data['rows'], data['durations'], data['plans'])
    assert table_problems(block) == []
    assert block.count(bench.HEADER) == 2
    assert len(data['rows']) == len(bench.CASES)
    assert len(data['durations']) == len(bench.DURATIONS) + 1
    assert [p['vehicle'] for p in data['plans']] == list(bench.PROFILES)
    for row in data['rows'] + data['durations']:
        assert 'failed' not in row, row
        assert bench.table_row(row) in block
