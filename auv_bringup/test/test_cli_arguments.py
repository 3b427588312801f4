"""auv-sim refuses every argument it cannot run with before any work: one line on stderr
naming the flag, exit status 2, no traceback, no run started, nothing written."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from auv_bringup import cli, dds_run, offline, run_size
from auv_bringup.arguments import UsageError, with_flag
from auv_bringup.run_size import MAX_STEPS, run_size_problem

ROOT_USER = hasattr(os, 'geteuid') and os.geteuid() == 0

# (arguments, the flag the refusal must name); every case runs offline and over DDS
BAD_VALUES = [
    (['--dt', '1e-9'], '--dt'), (['--dt', '0'], '--dt'), (['--dt', '-0.01'], '--dt'),
    (['--dt', 'nan'], '--dt'), (['--dt', 'inf'], '--dt'), (['--dt', '2'], '--dt'),
    (['--dt', 'x'], '--dt'),
    (['--duration', '1e308'], '--duration'), (['--duration', '0'], '--duration'),
    (['--duration', '-1'], '--duration'), (['--duration', 'nan'], '--duration'),
    (['--duration', '0.001'], '--duration'),                 # not a whole number of steps
    (['--dt', '0.0001', '--duration', '1000'], '--duration'),     # more steps than allowed
    (['--timeout', '-1'], '--timeout'), (['--timeout', '0'], '--timeout'),
    (['--timeout', 'inf'], '--timeout'),
    (['--alpha0', '-1'], '--alpha0'), (['--alpha0', 'inf'], '--alpha0'),
    (['--alpha0', '101'], '--alpha0'),
    (['--blend-time', '-1'], '--blend-time'), (['--blend-time', 'nan'], '--blend-time'),
    (['--seed', '-1'], '--seed'), (['--seed', '1.5'], '--seed'),
    (['--seed', str(2 ** 31)], '--seed'),
    (['--odom-rate', '-5'], '--odom-rate'), (['--odom-rate', '1000'], '--odom-rate'),
    (['--odom-rate', '7'], '--odom-rate'),            # 1/7 s is no whole number of steps
    (['--odom-delay', '-0.1'], '--odom-delay'), (['--odom-delay', '11'], '--odom-delay'),
    (['--odom-delay', '0.005'], '--odom-delay'),
    (['--control-rate', '-1'], '--control-rate'), (['--control-rate', '2000'], '--control-rate'),
    (['--plant', 'body', '--current', '1e400,0,0'], '--current'),
    (['--plant', 'body', '--current-gm', '-1,0.1'], '--current-gm'),
    (['--plant', 'body', '--current-gm', '10,11'], '--current-gm'),
    (['--noise', '-1,0'], '--noise'), (['--noise-pose', '0,0,0,nan'], '--noise-pose'),
    (['--noise-twist', '0,0,-1,0'], '--noise-twist'),
    (['--mismatch', '0'], '--mismatch'), (['--mismatch', '-1'], '--mismatch'),
    (['--mismatch', 'inf'], '--mismatch'),
    (['--saturation', '1,2,3,0'], '--saturation'), (['--saturation', '1,2,3,1e7'], '--saturation'),
    (['--param', 'controller.k_d=[1,2]'], '--param controller.k_d'),
    (['--param', 'plant.nope=1'], '--param plant.nope'),
    (['--param', 'plant'], '--param'),
    (['--vehicle', 'bluerov2-heavy'], '--vehicle'),           # needs --plant body6
    (['--law', 'lqr'], '--law'), (['--scenario', 'nowhere'], '--scenario'),
    (['--unknown-flag'], '--unknown-flag'),
]
DDS_ONLY = [
    (['--domain-id', '-1'], '--domain-id'), (['--domain-id', '233'], '--domain-id'),
    (['--rt-priority', '500'], '--rt-priority'),
    (['--cpu-affinity', 'plant=999'], '--cpu-affinity'),
    (['--control-rate', '20'], '--control-rate'),             # lockstep: offline only
]


def _paths(tmp_path: Path) -> dict[str, str]:
    (tmp_path / 'a-file').write_text('x')
    (tmp_path / 'full').mkdir()
    (tmp_path / 'full' / 'x').write_text('x')
    return {'FILE': str(tmp_path / 'a-file'), 'DIR': str(tmp_path / 'full'),
            'MISSING': str(tmp_path / 'missing' / 'x')}


BAD_PATHS = [
    (['--summary', 'DIR'], '--summary'), (['--summary', 'MISSING'], '--summary'),
    (['--bag', 'FILE'], '--bag'), (['--bag', 'DIR'], '--bag'), (['--bag', 'MISSING'], '--bag'),
    (['--bag', 'NEW', '--no-bag'], '--bag'),
]


@pytest.fixture
def no_run(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """Any run started fails the test; the working directory is a scratch one."""
    def started(*_args, **_kwargs):
        raise AssertionError('a run was started')
    monkeypatch.setattr(offline, 'run_offline', started)
    monkeypatch.setattr(dds_run, 'run_dds', started)
    work = tmp_path / 'work'
    work.mkdir()
    monkeypatch.chdir(work)
    return work


def _refused(argv: list[str], flag: str, capsys: pytest.CaptureFixture[str],
             work: Path) -> str:
    assert _exit_code(argv) == 2
    out, err = capsys.readouterr()
    assert out == ''
    assert err.endswith('\n') and err.count('\n') == 1, err
    assert err.startswith('auv-sim: error: ') and flag in err, err
    assert 'Traceback' not in err
    assert list(work.iterdir()) == [], 'the refusal wrote something'
    return err


def _exit_code(argv: list[str]) -> int:
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.mark.parametrize('transport', ['offline', 'dds'])
@pytest.mark.parametrize('argv,flag', BAD_VALUES)
def test_a_value_it_cannot_run_with_is_refused_in_one_line(argv, flag, transport, no_run,
                                                           capsys):
    _refused([*argv, '--transport', transport], flag, capsys, no_run)


@pytest.mark.parametrize('argv,flag', DDS_ONLY)
def test_a_dds_setting_it_cannot_run_with_is_refused_in_one_line(argv, flag, no_run, capsys):
    _refused([*argv, '--transport', 'dds'], flag, capsys, no_run)


@pytest.mark.parametrize('transport', ['offline', 'dds'])
@pytest.mark.parametrize('argv,flag', BAD_PATHS)
def test_an_output_path_that_cannot_be_written_is_refused(argv, flag, transport, tmp_path,
                                                          no_run, capsys):
    paths = {**_paths(tmp_path), 'NEW': str(tmp_path / 'new')}
    _refused([*(paths.get(a, a) for a in argv), '--transport', transport], flag, capsys,
             no_run)
    assert (tmp_path / 'a-file').read_text() == 'x'
    assert sorted(p.name for p in (tmp_path / 'full').iterdir()) == ['x']


@pytest.mark.skipif(ROOT_USER, reason='root may write anywhere')
def test_an_output_in_a_read_only_directory_is_refused(tmp_path, no_run, capsys):
    locked = tmp_path / 'locked'
    locked.mkdir(mode=0o555)
    for argv, flag in ((['--summary', str(locked / 's.json')], '--summary'),
                       (['--bag', str(locked / 'bag')], '--bag')):
        err = _refused(argv, flag, capsys, no_run)
        assert 'not writable' in err


def test_a_run_is_bounded_by_steps_memory_and_disk(tmp_path):
    assert run_size_problem(700.0, 0.01) is None
    steps = run_size_problem(1e5, 1e-4)
    assert steps is not None and f'{MAX_STEPS:,}' in steps and '--dt' in steps
    memory = run_size_problem(1000.0, 0.001, memory=10**9)      # 1e6 steps in 1 GB
    assert memory is not None and 'memory' in memory and '1.0 GB is available' in memory
    assert run_size_problem(1000.0, 0.001, memory=10**11) is None
    disk = run_size_problem(1000.0, 0.001, tmp_path / 'bag', memory=10**11)
    free = run_size.shutil.disk_usage(tmp_path).free
    assert (disk is None) == (free > 1e6 * run_size.BAG_BYTES_PER_STEP)


def test_too_little_memory_is_refused_before_the_run(monkeypatch, no_run, capsys):
    monkeypatch.setattr(run_size, 'available_memory', lambda: 10**8)
    err = _refused(['--duration', '700'], '--duration', capsys, no_run)
    assert 'of memory' in err


def test_a_process_refuses_a_tiny_dt_at_once_and_without_a_traceback(tmp_path):
    """As a user meets it: a refusal from the process itself, before it grows."""
    for argv, flag in ((['--dt', '1e-9'], '--dt'), (['--duration', '1e308'], '--duration'),
                       (['--summary', str(tmp_path)], '--summary')):
        done = subprocess.run([sys.executable, '-m', 'auv_bringup.cli', *argv],
                              capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert done.returncode == 2 and done.stdout == ''
        assert done.stderr.count('\n') == 1 and flag in done.stderr, done.stderr
        assert 'Traceback' not in done.stderr


def test_config_from_argv_gives_the_config_or_the_refusal():
    config = cli.config_from_argv(['--duration', '20', '--seed', '3'])
    assert (config.duration, config.seed) == (20.0, 3)
    with pytest.raises(UsageError, match='argument --dt: expected a number in'):
        cli.config_from_argv(['--dt', '0'])
    with pytest.raises(UsageError, match='^--duration: duration .* whole number'):
        cli.config_from_argv(['--duration', '0.001'])


def test_a_refusal_names_the_flag_of_the_first_value_it_names():
    assert with_flag('odom_rate must be <= 100.0, got 200.0') == \
        '--odom-rate: odom_rate must be <= 100.0, got 200.0'
    assert with_flag('k_d[0] must be > 0', [('controller', 'k_d', [0, 1, 1, 1])]) == \
        '--param controller.k_d: k_d[0] must be > 0'
    assert with_flag('something else went wrong') == 'something else went wrong'
