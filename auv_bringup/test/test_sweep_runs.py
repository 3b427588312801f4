"""auv-sweep's runs without a cluster: every run checked by auv-sim before any run, the
batch engine's runs in batches and the others alone, each record equal to auv-sim run
alone with its argv (to 1e-9), failures as rows; runs.jsonl's whole-line appends and
reads; results.csv and report.md from the records."""
import csv
import json
import math

import pytest
import yaml

from auv_bringup.cli import main as auv_sim
from auv_bringup.cli import refusing_parser
from auv_bringup.sweep import report
from auv_bringup.sweep.execution import check, finished_task, run_task
from auv_bringup.sweep.spec import auv_sim_options, parse_spec
from auv_bringup.sweep.store import RunsFile, RunsFileError, write_results
from auv_common.core.metrics import max_abs_difference

OPTIONS = auv_sim_options(refusing_parser())


def spec_of(text: str):
    return parse_spec(yaml.safe_load(text), OPTIONS)


def auv_sim_summary(argv, tmp_path) -> dict:
    """What ``auv-sim ARGV --summary FILE`` writes, its wall-clock block left out."""
    out = tmp_path / 'alone.json'
    assert auv_sim([*argv, '--quiet', '--summary', str(out)]) == 0
    summary = json.loads(out.read_text())
    summary.pop('run')
    return summary


MONTE_CARLO = """
base: {duration: 60, plant: body, noise: [0.01, 0.01]}
grid: {gamma: [paper, recommended]}
samples:
  n: 3
  seed: 11
  vary: {alpha0: {uniform: [0.3, 1.4]}, current: {normal: [[0.05, 0, 0], [0.02, 0.02, 0]]}}
"""


def test_a_batched_task_and_runs_alone_equal_auv_sim_alone(tmp_path):
    spec = spec_of(MONTE_CARLO)
    checked = check(spec.runs())
    assert not checked.refused and not checked.singles and len(checked.groups) == 1
    (task,) = checked.tasks(threads=1)
    assert len(task) == 6
    batched = run_task(task)
    assert [r['id'] for r in batched] == list(range(6))
    for rec, (run_id, argv) in zip(batched, task):
        assert rec['error'] is None and rec['argv'] == argv
        expected = auv_sim_summary(argv, tmp_path)
        assert max_abs_difference(rec['summary'], expected) < 1e-9, run_id
        (alone,) = run_task([(run_id, argv)])
        assert max_abs_difference(alone['summary'], expected) < 1e-9, run_id
    # the runs really differ (seeds, draws): not one run six times
    assert len({r['summary']['rms_error_after_50s']['x'] for r in batched}) == 6


def test_runs_the_batch_engine_does_not_take_run_one_by_one(tmp_path):
    spec = spec_of('base: {duration: 20, plant: body}\ngrid: {law: [paper, slotine-li], '
                   'alpha0: [0.5, 0.8, 1.1]}')
    checked = check(spec.runs())
    assert [run_id for run_id, _ in checked.singles] == [3, 4, 5]      # slotine-li
    assert [[run_id for run_id, _ in g] for g in checked.groups] == [[0, 1, 2]]
    tasks = checked.tasks(threads=2, max_batch=2)
    assert [[run_id for run_id, _ in t] for t in tasks] == [[0, 1], [2], [3], [4], [5]]
    assert [[run_id for run_id, _ in t] for t in checked.tasks(threads=1)] == [
        [0, 1, 2], [3], [4], [5]]
    for task in tasks:
        for rec in run_task(task):
            assert max_abs_difference(rec['summary'], auv_sim_summary(rec['argv'], tmp_path)
                                      ) < 1e-9


DIVERGING = "['controller.k_d=[1e5,1e5,1e5,1e5]', 'controller.saturation=[1e6,1e6,1e6,1e6]']"


def test_a_refused_or_diverging_run_is_a_row_with_its_error(tmp_path, capsys):
    spec = spec_of(f'base: {{duration: 20, dt: 0.1}}\ngrid: {{alpha0: [0.5, -1.0]}}\n'
                   f'samples: {{n: 2, vary: {{param: {{choice: [[], {DIVERGING}]}}}}}}')
    checked = check(spec.runs())
    refused = {r['id']: r for r in checked.refused}
    assert sorted(refused) == [2, 3]
    for rec in refused.values():
        assert rec['summary'] is None and 'alpha0' in rec['error']
        # the message auv-sim itself gives for that argv (exit 2, usage error)
        with pytest.raises(SystemExit, match='2'):
            auv_sim(rec['argv'])
        assert rec['error'] in capsys.readouterr().err
    (task,) = checked.tasks(threads=1)
    records = {r['id']: r for r in run_task(task)}
    wild = [i for i, r in records.items() if r['error'] is not None]
    assert wild and all(records[i]['summary'] is None for i in wild)
    for i in wild:
        assert records[i]['error'].startswith('the controller stopped at t = ')
        assert auv_sim(records[i]['argv']) == 1        # auv-sim: the same run diverges
        assert records[i]['error'] in capsys.readouterr().err
    calm = [i for i, r in records.items() if r['error'] is None]
    assert calm, 'the choice drew the diverging gains for every run: change the seed'
    # a refused argv reaching a worker is a row too
    (rec,) = run_task([(2, refused[2]['argv'])])
    assert rec['error'] == refused[2]['error']
    # what a worker returns: the same records as runs.jsonl lines, their ids, the failures
    done = finished_task(task)
    assert done.ids == [run_id for run_id, _ in task] and done.failed == len(wild)
    assert [json.loads(line) for line in done.lines.splitlines()] == [
        json.loads(json.dumps(records[i])) for i in done.ids]


# --- runs.jsonl ----------------------------------------------------------------------------
def rec(run_id: int, error: str | None = None) -> dict:
    return {'id': run_id, 'argv': ['--seed', str(run_id)],
            'summary': None if error else {'samples': run_id}, 'error': error}


def test_appends_are_whole_lines_read_back_by_id(tmp_path):
    runs = RunsFile(tmp_path)
    assert list(runs.scan()) == []
    runs.append([rec(3), rec(1)])
    runs.append([])
    runs.append([rec(2, 'refused'), rec(1)])         # an id again is ignored on reading
    text = runs.path.read_bytes()
    assert text.endswith(b'\n') and len(text.splitlines()) == 4
    assert [r['id'] for r in runs.scan()] == [3, 1, 2] and runs.repeated == 1
    assert [r['id'] for r in runs.records_by_id()] == [1, 2, 3]


def test_an_unfinished_last_line_is_dropped_and_its_run_runs_again(tmp_path):
    runs = RunsFile(tmp_path)
    runs.append([rec(0), rec(1)])
    whole = runs.path.read_bytes()
    runs.path.write_bytes(whole + json.dumps(rec(2)).encode()[:17])     # a cut write
    assert [r['id'] for r in runs.scan()] == [0, 1]
    assert runs.dropped == 17 and runs.path.read_bytes() == whole
    runs.append([rec(2)])
    assert [r['id'] for r in RunsFile(tmp_path).scan()] == [0, 1, 2]


@pytest.mark.parametrize('line', [b'{"id": 1', b'[1, 2]', b'{"id": 1, "argv": []}',
                                  b'{"id": "1", "argv": [], "summary": null, "error": null}'])
def test_a_line_that_is_no_record_is_refused_and_the_file_kept(tmp_path, line):
    runs = RunsFile(tmp_path)
    runs.append([rec(0)])
    runs.path.write_bytes(runs.path.read_bytes() + line + b'\n')
    before = runs.path.read_bytes()
    with pytest.raises(RunsFileError, match='line 2'):
        list(runs.scan())
    assert runs.path.read_bytes() == before


# --- results.csv and report.md -------------------------------------------------------------
def sweep_records(tmp_path):
    spec = spec_of('base: {duration: 55, dt: 0.05}\ngrid: {gamma: [paper, recommended], '
                   'alpha0: [0.5, -1]}\nsamples: {n: 3, seed: 2, vary: {mismatch: '
                   '{uniform: [0.8, 1.2]}}}')
    checked = check(spec.runs())
    runs = RunsFile(tmp_path)
    runs.append(checked.refused)
    for task in checked.tasks(threads=1):
        runs.append(run_task(task))
    list(runs.scan())

    def pairs():
        for r in runs.records_by_id():
            yield spec.run_at(r['id']).options, r
    return spec, pairs


def test_results_csv_has_one_row_per_run_with_options_error_and_numbers(tmp_path):
    spec, pairs = sweep_records(tmp_path)
    assert write_results(tmp_path / 'results.csv', spec.option_names, pairs) == 12
    rows = list(csv.DictReader((tmp_path / 'results.csv').open()))
    assert [int(r['id']) for r in rows] == list(range(12))
    assert list(rows[0])[:7] == ['id', 'duration', 'dt', 'gamma', 'alpha0', 'mismatch', 'seed']
    for row, (values, record) in zip(rows, pairs()):
        assert float(row['mismatch']) == values['mismatch']
        if record['error']:
            assert row['alpha0'] == '-1' and row['rms_error_after_50s.x'] == ''
        else:
            assert float(row['rms_error_after_50s.x']) == \
                record['summary']['rms_error_after_50s']['x']
            assert float(row['alpha_hat_final.m11']) > 0


@pytest.mark.parametrize('figures', [True, False], ids=['matplotlib', 'without matplotlib'])
def test_the_report_has_its_tables_and_figures_or_says_how_to_get_them(tmp_path, figures,
                                                                       monkeypatch):
    if figures:
        pytest.importorskip('matplotlib')
    else:
        monkeypatch.setattr(report, '_pyplot', lambda: None)
    spec, pairs = sweep_records(tmp_path)
    runs = report.collect(pairs())
    text = report.write_report(tmp_path, spec, 'spec.yaml', runs).read_text()
    assert text.startswith('# Sweep spec.yaml\n')
    assert '| 12 | 6 | 6 | 0 | 4 | 3 | 2 |' in text
    for heading in ('## Tracking error against gamma (grid)',
                    '## Tracking error against alpha0 (grid)',
                    '## Tracking error against mismatch (drawn: uniform [0.8, 1.2])',
                    '## Distribution over the 3 samples of each grid point',
                    '## The 6 worst runs', '## Failed runs (6)'):
        assert heading in text, heading
    worst = text.split('## The 6 worst runs')[1].split('##')[0]
    position = [float(line.split('|')[2]) for line in worst.splitlines()
                if line.startswith('| ') and line[2].isdigit()]
    assert len(position) == 6 and position == sorted(position, reverse=True)
    assert all(math.isfinite(p) for p in position)
    assert '`auv-sim --duration 55 --dt 0.05 --gamma' in worst
    pictures = sorted(p.name for p in (tmp_path / 'figures').glob('*.png')) \
        if (tmp_path / 'figures').exists() else []
    if figures:
        assert pictures == ['rms-distribution.png', 'rms-vs-alpha0.png', 'rms-vs-gamma.png',
                            'rms-vs-mismatch.png']
        assert all(f'(figures/{p})' in text for p in pictures)
        assert 'matplotlib is not installed' not in text
    else:
        assert pictures == [] and 'matplotlib is not installed here' in text
