"""auv-sweep's command before and after its runs: what it refuses before any run (with
the reason, exit 2, nothing written), and a resume with nothing left that starts no
cluster and leaves runs.jsonl as it was."""
import pytest

from auv_bringup.cli import refusing_parser
from auv_bringup.sweep import cluster, command
from auv_bringup.sweep.execution import check, run_task
from auv_bringup.sweep.spec import load_spec
from auv_bringup.sweep.store import RunsFile


def refused(capsys, *argv: str) -> str:
    with pytest.raises(SystemExit) as stopped:
        command.main(list(argv))
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert 'Traceback' not in err and err.count('\n') <= 4     # the usage, the reason
    return err


@pytest.fixture
def no_cluster(monkeypatch):
    def connect(*args):
        raise AssertionError('a cluster was started')
    monkeypatch.setattr(cluster, 'connect', connect)


@pytest.mark.parametrize('text,reason', [
    ('base: {durations: 60}', 'auv-sim has no option --durations'),
    ('samples: {n: 0}', 'samples.n: expected a whole number >= 1'),
    ('grid: {alpha0: [-1, -2]}',
     'auv-sim refuses every run; run 0: argument --alpha0: expected a number in [0, 100]'),
    ('base: {gamma: nope}', "auv-sim refuses every run; run 0: argument --gamma: invalid"),
])
def test_a_bad_spec_is_refused_before_any_run(tmp_path, capsys, no_cluster, text, reason):
    spec = tmp_path / 'spec.yaml'
    spec.write_text(text)
    err = refused(capsys, str(spec), '--out', str(tmp_path / 'out'))
    assert reason in err and str(spec) in err
    assert not (tmp_path / 'out' / 'runs.jsonl').exists()


def test_options_and_the_output_directory_are_checked(tmp_path, capsys, no_cluster):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('base: {duration: 1}')
    assert 'not allowed with argument' in refused(
        capsys, str(spec), '--out', str(tmp_path / 'o'), '--workers', '2', '--scheduler',
        'tcp://127.0.0.1:1')
    assert '--workers must be at least 1' in refused(capsys, str(spec), '--out', 'o',
                                                     '--workers', '0')
    assert '--out:' in refused(capsys, str(spec), '--out', str(tmp_path / 'a' / 'b'))
    assert 'cannot read' in refused(capsys, str(tmp_path / 'none.yaml'), '--out', 'o')


def test_a_directory_of_another_spec_is_refused(tmp_path, capsys, no_cluster):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('base: {duration: 5, dt: 0.05}\ngrid: {alpha0: [0.5, 0.9]}')
    out = tmp_path / 'out'
    out.mkdir()
    sweep = load_spec(spec, refusing_parser())
    RunsFile(out).append(run_task([(0, list(sweep.run_at(0).argv))]))
    spec.write_text('base: {duration: 5, dt: 0.05}\ngrid: {alpha0: [0.6, 0.9]}')
    before = (out / 'runs.jsonl').read_bytes()
    assert 'holds run 0 with other options than this spec gives it' in refused(
        capsys, str(spec), '--out', str(out))
    assert (out / 'runs.jsonl').read_bytes() == before


def test_a_resume_with_every_run_done_runs_nothing_and_starts_no_cluster(tmp_path, capsys,
                                                                         no_cluster):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('base: {duration: 5, dt: 0.05}\ngrid: {alpha0: [0.5, -1, 0.9]}')
    out = tmp_path / 'out'
    out.mkdir()
    checked = check(load_spec(spec, refusing_parser()).runs())
    runs = RunsFile(out)
    runs.append(checked.refused)
    for task in checked.tasks(threads=1):
        runs.append(run_task(task))
    before = (out / 'runs.jsonl').read_bytes()
    assert command.main([str(spec), '--out', str(out)]) == 0
    text = capsys.readouterr().out
    assert '3 already in' in text and 'nothing to run' in text
    assert 'auv-sweep: 3 of 3 runs' in text and '(2 done, 1 failed)' in text
    assert (out / 'runs.jsonl').read_bytes() == before
    assert (out / 'results.csv').read_text().count('\n') == 4
    assert (out / 'report.md').read_text().startswith('# Sweep spec.yaml')


def test_a_scheduler_that_cannot_be_reached_is_a_clear_error(tmp_path, capsys):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('base: {duration: 1}')
    assert command.main([str(spec), '--out', str(tmp_path / 'out'), '--scheduler',
                         'no-port-here']) == 2
    err = capsys.readouterr().err
    assert err.startswith('auv-sweep: error: cannot reach the scheduler at no-port-here')
    assert 'Traceback' not in err and not (tmp_path / 'out' / 'runs.jsonl').exists()
