"""auv-bag analyze and rerun-controller on the bag of a real run: a 5 s paper-circle run
over DDS in lockstep (``run_dds``, a test domain of its own, localhost-only discovery, every process
ended by pid), compared with the offline run of the same configuration. Figure tests are
skipped without matplotlib (an optional extra); the fallback without it is tested either way.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)   # ament index finds share/<pkg>
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import numpy as np
import pytest

from auv_bag.analysis import run_data_from_bag, run_log_from_bag
from auv_bag.cli import main as cli_main
from auv_bringup.dds_run import run_dds
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig
from auv_common import testing
from auv_common.core.metrics import max_abs_difference, summarize

PAPER_FIGURES = ['estimates.png', 'fig03_path.png', 'fig04_positions.png',
                 'fig05_velocities.png', 'fig06_position_errors.png',
                 'fig07_velocity_errors.png', 'fig08_forces.png']


@pytest.fixture(scope='module')
def lockstep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """A 5 s paper-circle run over DDS in lockstep, recorded: (SimConfig, bag dir)."""
    cfg = SimConfig(scenario='paper-circle', duration=5.0)
    bag = tmp_path_factory.mktemp('lockstep') / 'bag'
    result = run_dds(cfg, bag, domain_id=testing.next_domain())
    assert result.ok, (result.status, result.exit_codes, result.logs)
    return cfg, bag


@pytest.fixture(scope='module')
def offline_summary(lockstep: tuple[Any, Path]) -> dict[str, Any]:
    summary = summarize(run_offline(lockstep[0]))
    summary.pop('run')
    return summary


# --- analyze --------------------------------------------------------------------------------
@pytest.mark.dds
def test_analyze_equals_the_offline_summary(lockstep: tuple[Any, Path],
                                            offline_summary: dict[str, Any], tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    cfg, bag = lockstep
    assert max_abs_difference(summarize(run_log_from_bag(bag)), offline_summary) <= 1e-9

    out = tmp_path / 'summary.json'
    assert cli_main(['analyze', str(bag), '--summary', str(out), '--quiet']) == 0
    printed = capsys.readouterr().out
    assert 'settle time (s)' in printed and 'pip install' in printed   # no --plots: the hint
    assert 'x (mm)' in printed and 'X (N)' in printed and 'ACTIVE' in printed
    summary = json.loads(out.read_text())
    assert summary.pop('config') == {**json.loads(json.dumps(cfg.as_dict())), 'transport': 'dds'}
    assert summary.pop('run') == {'bag': str(bag)}
    # the controller commanded throughout (WAITING before its first command, if the
    # recorder heard that status): every sample measured, as the comparison shows
    states = [s['state'] for s in summary.pop('segments')]
    assert states[-1] == 'ACTIVE' and set(states) <= {'WAITING', 'ACTIVE'}, states
    report = summary.pop('bag')          # what the analysis used and left out: nothing
    assert report['skipped']['malformed'] == {} and report['unknown'] == []
    assert not any(report['unmatched'].values())
    assert summary['samples'] == 501
    assert max_abs_difference(summary, offline_summary) <= 1e-9

    assert cli_main(['analyze', str(bag), '--json', '--quiet']) == 0
    as_json = json.loads(capsys.readouterr().out)
    as_json.pop('config'), as_json.pop('run'), as_json.pop('bag'), as_json.pop('segments')
    assert max_abs_difference(as_json, offline_summary) == 0.0


@pytest.mark.dds
def test_info_gives_the_simulated_duration_and_rates_in_sim_time(
        lockstep: tuple[Any, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """The recorder ran with use_sim_time: a 5 s run lasts 5 s in its bag, however long
    it took on the wall clock, and odometry comes at the plant's 100 Hz of sim time."""
    cfg, bag = lockstep
    assert cli_main(['info', str(bag), '--quiet']) == 0
    out = capsys.readouterr().out
    duration = next(line for line in out.splitlines() if line.startswith('Duration:'))
    assert float(duration.split()[1]) == pytest.approx(cfg.duration, abs=0.05), duration
    assert 'sim time' in duration
    odom = next(line for line in out.splitlines() if line.strip().startswith('/auv/odom'))
    assert float(odom.split()[-1]) == pytest.approx(1.0 / cfg.dt, rel=0.02), odom
    # nothing of the loop lost (a lifecycle event sent before the recorder found the
    # controller's transition_event topic may be, and is counted)
    recording = out[out.index('Recording:'):out.index('Run:')]
    assert not any(t in recording for t in ('/auv/odom', '/auv/cmd_wrench', '/auv/alpha_hat',
                                            '/auv/reference:', '/clock')), recording
    assert 'Roles:     the topics of /auv/controller\n  odometry   /auv/odom\n' \
        '  reference  /auv/reference\n  command    /auv/cmd_wrench\n' \
        '  estimate   /auv/alpha_hat\n' in out
    params = out[out.index('Parameters:'):]
    assert params.count('/auv/controller (') == 1       # each node once, one per line
    assert max(len(line) for line in params.splitlines()) < 200


@pytest.mark.dds
def test_run_data_has_the_same_log_and_the_rates(lockstep: tuple[Any, Path]) -> None:
    _, bag = lockstep
    data, log = run_data_from_bag(bag), run_log_from_bag(bag)
    for name in ('t_ns', 'eta', 'eta_d', 'tau_body', 'theta_hat'):
        np.testing.assert_array_equal(getattr(data.log, name), getattr(log, name))
    assert data.eta_dot.shape == data.eta_d_dot.shape == (501, 4)
    assert data.scenario == 'paper-circle'
    np.testing.assert_array_equal(data.eta_dot[0], np.zeros(4))         # starts at rest
    # the desired rate is the derivative of the desired pose (here 1 / dt differences)
    np.testing.assert_allclose(np.diff(data.log.eta_d[:, 0]) / 0.01,
                               data.eta_d_dot[:-1, 0], rtol=1e-3, atol=1e-3)


@pytest.mark.dds
def test_analyze_writes_the_paper_figures(lockstep: tuple[Any, Path], tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip('matplotlib')
    plots = tmp_path / 'plots'
    assert cli_main(['analyze', str(lockstep[1]), '--plots', str(plots), '--quiet']) == 0
    assert sorted(p.name for p in plots.iterdir()) == PAPER_FIGURES
    for png in plots.iterdir():
        head = png.read_bytes()[:8]
        assert head == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 10_000, png
    assert '7 PNG files' in capsys.readouterr().out


@pytest.mark.dds
def test_analyze_without_matplotlib_prints_numbers_and_the_hint(
        lockstep: tuple[Any, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    for name in [m for m in sys.modules if m == 'matplotlib' or m.startswith('matplotlib.')]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, 'matplotlib', None)      # import matplotlib fails
    plots = tmp_path / 'plots'
    assert cli_main(['analyze', str(lockstep[1]), '--plots', str(plots), '--quiet']) == 0
    out, err = capsys.readouterr()
    assert 'final |error|' in out
    assert "pip install 'auv_bag[plots]'" in err
    assert not plots.exists() or not any(plots.iterdir())


# --- rerun-controller -----------------------------------------------------------------------
@pytest.mark.dds
def test_rerun_with_the_recorded_parameters_reproduces_the_commands(
        lockstep: tuple[Any, Path], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'rerun.json'
    assert cli_main(['rerun-controller', str(lockstep[1]), '--summary', str(out),
                     '--quiet']) == 0
    assert 'parameters: as recorded' in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc['samples_compared'] == doc['steps'] == 501
    assert doc['overrides'] == {} and doc['ignored_recorded_parameters'] == []
    for stat in ('max_abs', 'rms'):
        assert set(doc['difference'][stat]) == {'x', 'y', 'z', 'psi'}
        assert max(doc['difference'][stat].values()) <= 1e-9, doc['difference']


@pytest.mark.dds
def test_rerun_with_a_new_gain_differs(lockstep: tuple[Any, Path], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'rerun.json'
    args = ['rerun-controller', str(lockstep[1]), '--param', 'k_d=[20.0,20.0,50.0,10.0]',
            '--summary', str(out), '--quiet']
    try:
        import matplotlib  # noqa: F401
        args += ['--plot', str(tmp_path / 'rerun.png')]
    except ImportError:
        pass
    assert cli_main(args) == 0
    assert 'k_d=[20.0, 20.0, 50.0, 10.0]' in capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc['overrides'] == {'k_d': [20.0, 20.0, 50.0, 10.0]}
    diff = doc['difference']
    assert diff['max_abs']['x'] > 0.0 and diff['rms']['x'] > 0.0      # K_D x changed
    assert diff['max_abs']['z'] <= 1e-9                               # z gains the same
    if '--plot' in args:
        assert (tmp_path / 'rerun.png').read_bytes()[:4] == b'\x89PNG'


@pytest.mark.dds
@pytest.mark.parametrize('param, reason', [
    ('k_d=[-20.0,20.0,50.0,10.0]', 'k_d[0] must be > 0'),
    ('no_such_gain=1.0', "unknown parameter 'no_such_gain'"),
    ('k_d', 'NAME=VALUE'),
    ('k_d="fast"', 'k_d must be a list of numbers'),
])
def test_rerun_refuses_invalid_parameters(lockstep: tuple[Any, Path], param: str, reason: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(['rerun-controller', str(lockstep[1]), '--param', param, '--quiet']) == 2
    err = capsys.readouterr().err
    assert reason in err and len(err.strip().splitlines()) == 1, err
