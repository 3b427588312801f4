"""The offline run: the paper's Case 1 converges; bad configurations are refused."""
import numpy as np
import pytest

from auv_bringup.cli import main as auv_sim
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import summarize
from auv_common.core.vehicle_parameters import DAMPING_QUADRATIC


def test_paper_case_1_from_origin_converges_within_about_10_s():
    s = summarize(run_offline(SimConfig(duration=60.0)))
    settle = s['settle_time_s']['0.1']
    assert settle['x'] < 12.0 and settle['y'] < 12.0 and settle['z'] < 12.0
    assert all(abs(v) < 0.02 for v in s['final_abs_error'].values())
    # forces do not vanish: the circle needs damping force (docs/control.md 2.4)
    assert abs(s['tau_final']['x']) > 0.1


def test_spiral_with_printed_gamma_keeps_heave_error_recommended_removes_it():
    paper = summarize(run_offline(SimConfig(scenario='paper-spiral', duration=120.0,
                                            start='reference', gamma='paper')))
    rec = summarize(run_offline(SimConfig(scenario='paper-spiral', duration=120.0,
                                          start='reference', gamma='recommended')))
    # d33 never adapts under the printed Gamma
    assert paper['alpha_hat_final']['d33'] == pytest.approx(0.5 * DAMPING_QUADRATIC[2])
    assert paper['final_abs_error']['z'] > 10 * rec['final_abs_error']['z']


def test_start_at_reference_has_zero_initial_error():
    log = run_offline(SimConfig(duration=1.0, start='reference'))
    np.testing.assert_allclose(log.eta[0], log.eta_d[0], atol=1e-12)


@pytest.mark.parametrize('kwargs,match', [
    (dict(duration=1.005, dt=0.01), 'whole number of steps'),
    (dict(alpha0=-1.0), 'alpha0 must be >= 0'),
    (dict(overrides={'plant': {'mass': [1.0, 2.0]}}), 'mass must have 4'),
    (dict(overrides={'plant': {'nonsense': 1.0}}), 'unknown parameter'),
    (dict(overrides={'controller': {'k_d': 'fast'}}), 'must be a list of numbers'),
])
def test_invalid_configurations_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SimConfig(**kwargs)


def test_cli_refuses_bad_flags_with_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        auv_sim(['--duration', '-5'])
    assert exc.value.code == 2
    assert 'argument --duration: expected a number in (0, ' in capsys.readouterr().err


def test_cli_offline_writes_summary(tmp_path):
    out = tmp_path / 's.json'
    assert auv_sim(['--duration', '2', '--summary', str(out), '--quiet']) == 0
    import json
    s = json.loads(out.read_text())
    for key in ('settle_time_s', 'rms_error_after_50s', 'peak_abs_tau', 'tau_at_20s',
                'tau_final', 'alpha_hat_final', 'alpha_true'):
        assert key in s
    assert set(s['settle_time_s']) == {'0.1', '0.01'}


def test_body_frame_law_starting_away_blends_the_reference_in_by_default():
    from auv_bringup.scenario import DEFAULT_BLEND_TIME
    away = SimConfig(law='slotine-li', plant='body', start='origin', duration=40.0)
    assert away.node_parameters()['trajectory']['blend_time'] == DEFAULT_BLEND_TIME
    log = run_offline(away)
    # starts at the vehicle
    np.testing.assert_allclose(log.eta_d[0], [0.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert np.max(np.abs(log.tau_body[:, :3])) < 300.0       # no 10 kN start transient
    assert SimConfig(law='slotine-li', start='reference').node_parameters()['trajectory'][
        'blend_time'] == 0.0
    assert SimConfig(law='paper').node_parameters()['trajectory']['blend_time'] == 0.0
    assert SimConfig(law='slotine-li', start='origin', blend_time=0.0).node_parameters()[
        'trajectory']['blend_time'] == 0.0


def test_a_lockstep_bag_missing_a_sample_is_reported_incomplete():
    from dataclasses import replace

    from auv_bringup.dds_run import incomplete_lockstep_bag
    config = SimConfig(duration=1.0, clock='lockstep')
    log = run_offline(config)                   # what a complete lockstep bag gives
    assert len(log.t_ns) == 101 and incomplete_lockstep_bag(config, log) is None
    short = replace(log, t_ns=log.t_ns[:-1])
    assert incomplete_lockstep_bag(config, short) == \
        '100 of 101 samples (odometry with its command) in the bag'
    # in real time a late controller skips samples by design: not a loss
    assert incomplete_lockstep_bag(replace(config, clock='realtime'), short) is None


def test_loop_reliability_auto_is_best_effort_in_lockstep_only():
    from auv_bringup.cli import build_parser, config_from_args, loop_reliability
    assert loop_reliability('auto', 'lockstep') == 'best_effort'
    assert loop_reliability('auto', 'realtime') == 'reliable'
    assert loop_reliability('reliable', 'lockstep') == 'reliable'
    args = build_parser().parse_args(['--transport', 'dds', '--clock', 'lockstep'])
    assert config_from_args(args).loop_reliability == 'best_effort'
    args = build_parser().parse_args(['--transport', 'dds', '--clock', 'realtime'])
    assert config_from_args(args).loop_reliability == 'reliable'


@pytest.mark.parametrize('scenario', ['paper-circle', 'paper-spiral', 'helix'])
def test_the_reference_computed_at_once_is_the_reference_step_by_step(scenario):
    from auv_bringup.offline import reference_of
    traj, plant_cfg, _ = SimConfig(scenario=scenario, duration=30.0).cores()
    steps, dt_ns = plant_cfg.steps, plant_cfg.dt_ns
    at_once = reference_of(traj.trajectory, dt_ns, steps)
    each = reference_of(traj.trajectory, dt_ns)
    for k in (0, 1, 17, steps // 2, steps):
        np.testing.assert_allclose(np.array(at_once(k)), np.array(each(k)), rtol=1e-14,
                                   atol=1e-14)


@pytest.mark.parametrize('scenario', ['paper-circle', 'helix'])
def test_the_log_holds_the_reference_the_controller_received_at_every_step(scenario):
    from auv_bringup.offline import reference_of
    config = SimConfig(scenario=scenario, duration=5.0)
    traj, plant_cfg, _ = config.cores()
    log = run_offline(config)
    reference = reference_of(traj.trajectory, plant_cfg.dt_ns)       # sampled step by step
    rows = [reference(k) for k in range(plant_cfg.steps + 1)]
    for i, logged in enumerate((log.eta_d, log.eta_d_dot, log.eta_d_ddot)):
        np.testing.assert_allclose(logged, np.array([row[i] for row in rows]), rtol=1e-14,
                                   atol=1e-14)
