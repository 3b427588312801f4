"""The batch simulator computes what the offline run computes: a batch of one run is the
offline run itself, and run i of a batch of N is the offline run of configuration i."""
import numpy as np
import pytest

from auv_bringup.batch import run_batch, unsupported
from auv_bringup.cli import main as auv_sim
from auv_bringup.offline import SimulationDiverged, run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import max_abs_difference, summarize

NOISE = dict(noise_pose_std=(0.01, 0.01, 0.01, 0.002), noise_twist_std=(0.01, 0.01, 0.01, 0.002))
LOG_FIELDS = ('t_ns', 'eta', 'eta_d', 'tau_body', 'theta_hat', 'eta_dot', 'eta_d_dot',
              'eta_d_ddot')


def _summary(config: SimConfig) -> dict:
    s = summarize(run_offline(config))
    s.pop('run')
    return s


def test_a_batch_of_one_is_the_offline_run():
    config = SimConfig(plant='body', duration=20.0, current=(0.1, -0.05, 0.02),
                       current_gm_time_constant=20.0, current_gm_sigma=0.05,
                       mismatch=(1.3,) * 4 + (0.8,) * 8, seed=11, alpha0=0.7, **NOISE)
    result = run_batch([config], keep_log=True)
    log = run_offline(config)
    for f in LOG_FIELDS:
        np.testing.assert_array_equal(getattr(result.log, f), getattr(log, f), err_msg=f)
    assert result.summaries == [_summary(config)] and result.steps == 2000


def test_every_engine_name_runs_the_one_loop():
    config = SimConfig(law='slotine-li', plant='body', duration=2.0)
    logs = [run_offline(config, engine=e) for e in ('auto', 'general', 'lean')]
    for log in logs[1:]:
        for f in LOG_FIELDS:
            np.testing.assert_array_equal(getattr(log, f), getattr(logs[0], f), err_msg=f)
    assert logs[0].info['engine'] == 'offline'
    with pytest.raises(ValueError, match='engine must be one of'):
        run_offline(config, engine='fast')


def test_a_sweep_gives_each_run_its_own_offline_summary():
    configs = [SimConfig(duration=60.0, alpha0=a, gamma=g, mismatch=(m,) * 12)
               for a, g, m in ((0.2, 'paper', 1.0), (0.5, 'recommended', 1.2),
                               (1.0, 'default', 0.8), (1.5, 'recommended', 1.0))]
    result = run_batch(configs)
    assert result.runs == 4 and result.steps == 6000 and not result.diverged.any()
    for config, got in zip(configs, result.summaries):
        assert max_abs_difference(got, _summary(config)) < 1e-9
    # the runs really differ: the sweep is not one run four times
    finals = [s['alpha_hat_final']['m11'] for s in result.summaries]
    assert len({round(v, 6) for v in finals}) == 4


@pytest.mark.parametrize('configs', [
    [SimConfig(plant='body', duration=40.0, current=(0.1, 0.0, 0.0),
               current_gm_time_constant=30.0, current_gm_sigma=0.05, seed=seed, **NOISE)
     for seed in (1, 2, 3)],
    [SimConfig(scenario='helix', duration=30.0, dt=0.05, alpha0=a,
               overrides={'controller': {'inertial_to_body': False}}) for a in (0.5, 0.9)],
    [SimConfig(scenario='paper-spiral', duration=30.0, gamma='recommended', start='reference',
               alpha0=a) for a in (0.5, 1.2)],
], ids=['monte carlo over seeds (noise, Gauss-Markov current)', 'helix, body-frame force',
        'spiral from the reference'])
def test_each_run_of_a_batch_is_its_offline_run(configs):
    result = run_batch(configs)
    for config, got in zip(configs, result.summaries):
        assert max_abs_difference(got, _summary(config)) < 1e-9
    assert len({s['final_abs_error']['x'] for s in result.summaries}) == len(configs)


def test_a_diverging_run_is_reported_and_the_others_are_kept():
    stable = SimConfig(duration=20.0, dt=0.1)
    wild = SimConfig(duration=20.0, dt=0.1, overrides={'controller': {
        'k_d': [1e5] * 4, 'saturation': [1e6] * 4}})
    with pytest.raises(SimulationDiverged, match=r'at t = 0\.\d\d s \(paper law\)'):
        run_batch([wild])
    result = run_batch([stable, wild])
    assert result.diverged.tolist() == [False, True]
    assert max_abs_difference(result.summaries[0], _summary(stable)) < 1e-9


@pytest.mark.parametrize('configs,match', [
    ([SimConfig(law='slotine-li', plant='body')], 'paper law only'),
    ([SimConfig(overrides={'controller': {'adaptation': 'projection'}})], 'unmodified'),
    ([SimConfig(), SimConfig(scenario='paper-spiral')], 'trajectory'),
    ([SimConfig(), SimConfig(dt=0.02)], 'dt'),
    ([SimConfig(plant='body'), SimConfig(plant='body', **NOISE)], 'noise on/off'),
    ([SimConfig(odom_rate=10.0)], 'does not simulate odom_rate'),
    ([], 'at least one'),
])
def test_what_the_batch_does_not_simulate_is_refused_with_the_reason(configs, match):
    with pytest.raises(ValueError, match=match):
        run_batch(configs)
    if configs:
        assert match in unsupported(configs)
    with pytest.raises(ValueError, match='keep_log is for a batch of one'):
        run_batch([SimConfig(duration=1.0)] * 2, keep_log=True)


def test_saturation_is_simulated_as_the_controller_core_does():
    """Limits that bite (adaptation stops on the clipped axes): the batch gives the
    offline run's numbers."""
    limited = SimConfig(duration=20.0, overrides={'controller': {
        'saturation': [50.0, 50.0, 50.0, 10.0]}})
    other = SimConfig(duration=20.0, alpha0=0.8, overrides={'controller': {
        'saturation': [80.0, 40.0, 60.0, 5.0]}})
    offline = [_summary(c) for c in (limited, other)]
    peak = np.abs(run_offline(limited).tau_body).max(axis=0)
    assert peak.tolist() == [50.0, 50.0, 50.0, 10.0]        # the limits bite
    result = run_batch([limited, other])
    for got, expected in zip(result.summaries, offline):
        assert max_abs_difference(got, expected) < 1e-9


def test_auv_sim_engine_flag(tmp_path):
    out = tmp_path / 's.json'
    assert auv_sim(['--law', 'slotine-li', '--plant', 'body', '--duration', '5', '--engine',
                    'lean', '--quiet', '--summary', str(out)]) == 0
    assert '"engine": "offline"' in out.read_text()


def test_the_offline_run_and_its_loop_do_not_import_the_batch():
    """batch.py builds on offline.py and loop.py, never the other way round."""
    import ast
    import importlib
    from pathlib import Path

    for name in ('auv_bringup.offline', 'auv_sim_plant.loop'):
        tree = ast.parse(Path(importlib.import_module(name).__file__).read_text())
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        assert not {m for m in imported if m and m.split('.')[-1] == 'batch'}, name
