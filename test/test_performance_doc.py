"""bench/performance_doc.py turns the suite's JSON into docs/performance.md: checked on a
small fixture (test/data/bench_small.json) in a scratch tree, not on a real suite run."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from test_docs import link_targets, table_problems

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / 'test' / 'data' / 'bench_small.json'
SWEEP_FIXTURE = ROOT / 'test' / 'data' / 'sweep_small.json'
SCRIPT = ROOT / 'bench' / 'performance_doc.py'


def generate(tmp_path: Path, source: Path) -> subprocess.CompletedProcess[str]:
    out, figure = tmp_path / 'docs' / 'performance.md', tmp_path / 'docs' / 'figures' / 'l.png'
    return subprocess.run([sys.executable, str(SCRIPT), '--json', str(source), '--out',
                           str(out), '--figure', str(figure)], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)


def test_the_page_has_every_table_rendering_and_the_figure(tmp_path: Path) -> None:
    pytest.importorskip('matplotlib')
    done = generate(tmp_path, FIXTURE)
    assert done.returncode == 0, done.stderr
    text = (tmp_path / 'docs' / 'performance.md').read_text()
    assert text.startswith('# Performance\n')
    assert table_problems(text) == []
    for expected in ('2 x fixture CPU', '| fixture target | 1 | met |',
                     '500 Hz (events, best-effort subscriptions, SCHED_FIFO 40)',
                     '| short run | 3000 | 2100 |', 'skipped (--skip)'):
        assert expected in text, expected
    images = [t for t in link_targets(text) if t.endswith('.png')]
    assert images == ['figures/l.png']
    assert (tmp_path / 'docs' / 'figures' / 'l.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_the_figure_legend_names_each_run_once() -> None:
    code = ('import json, sys; sys.path.insert(0, "bench"); import run_all; '
            f'runs = json.load(open({str(FIXTURE)!r}))["results"]["realtime"]["runs"]; '
            'print(json.dumps([f"{r[\'rate_hz\']} {run_all.realtime_variant(r)}" '
            'for r in runs]))')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT, check=True)
    labels = json.loads(done.stdout)
    assert len(labels) == 5 and len(set(labels)) == len(labels), labels


def test_missing_or_foreign_json_is_refused_with_the_reason(tmp_path: Path) -> None:
    done = generate(tmp_path, tmp_path / 'none.json')
    assert done.returncode == 2 and 'run make bench first' in done.stderr
    foreign = tmp_path / 'foreign.json'
    foreign.write_text('{"a": 1}')
    done = generate(tmp_path, foreign)
    assert done.returncode == 2 and 'not a bench/run_all.py result' in done.stderr
    assert not (tmp_path / 'docs' / 'performance.md').exists()


SWEEP_BLOCK = ('<!-- sweep:begin -->\n## Sweeps on a Dask cluster (bench/sweep.py)\n\n'
               '| a | b |\n|---|---|\n| 1 | 2 |\n<!-- sweep:end -->')


def test_a_new_page_keeps_the_sweep_section_or_marks_where_it_goes(tmp_path: Path) -> None:
    page = tmp_path / 'docs' / 'performance.md'
    done = generate(tmp_path, FIXTURE)
    assert done.returncode == 0, done.stderr
    text = page.read_text()
    assert ('<!-- sweep:begin -->\nNot measured on this page yet: `python bench/sweep.py '
            '--doc docs/performance.md`.\n<!-- sweep:end -->') in text
    # what bench/sweep.py --doc wrote between the markers stays when the page is made anew
    page.write_text(text.replace(text[text.index('<!-- sweep:begin -->'):
                                      text.index('<!-- sweep:end -->') + 18], SWEEP_BLOCK))
    done = generate(tmp_path, FIXTURE)
    assert done.returncode == 0, done.stderr
    text = page.read_text()
    assert text.count(SWEEP_BLOCK) == 1 and text.count('<!-- sweep:begin -->') == 1
    assert table_problems(text) == []


def test_the_sweep_section_renders_from_its_json_and_says_what_is_derived() -> None:
    code = ('import json, sys; sys.path.insert(0, "bench"); import sweep; '
            f'm = json.load(open({str(SWEEP_FIXTURE)!r})); '
            'print(json.dumps({"text": sweep.section(m), "paper": sweep.on_paper(m)}))')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120, cwd=ROOT, check=True)
    out = json.loads(done.stdout)
    text, paper = out['text'], out['paper']
    assert text.startswith('## Sweeps on a Dask cluster (bench/sweep.py)\n')
    assert table_problems(text) == []
    assert 'Target: the sweep on a local cluster of 2 workers at >= 0.8 x the process pool' \
        in text
    assert 'On paper (derived from the measured numbers above, not measured)' in text
    assert "Each repeat's ratio, wall: 0.73, 1.10, 1.23, 1.31, 0.81; CPU: " in text
    rates = [r['runs_per_s'] for r in paper]
    assert rates == sorted(rates) and paper[-1]['bound'] == 'client and scheduler'
    assert paper[0]['bound'] == 'workers'
