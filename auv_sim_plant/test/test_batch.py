"""The batch simulator (and the lean one-run engine it gives run_offline) computes what
the general engine, the ControllerCore as the node runs it, computes."""
import numpy as np
import pytest

from auv_common.core.metrics import max_abs_difference, summarize
from auv_sim_plant.batch import run_batch, unsupported
from auv_sim_plant.cli import main as auv_sim
from auv_sim_plant.offline import SimulationDiverged, run_offline
from auv_sim_plant.scenario import SimConfig

NOISE = dict(noise_pose_std=(0.01, 0.01, 0.01, 0.002), noise_twist_std=(0.01, 0.01, 0.01, 0.002))
ONE_RUN = {
    'paper circle': SimConfig(duration=30.0),
    'paper spiral, recommended gamma, from the reference': SimConfig(
        scenario='paper-spiral', duration=30.0, gamma='recommended', start='reference'),
    'body plant, mismatch, noise, Gauss-Markov current': SimConfig(
        plant='body', duration=30.0, current=(0.1, -0.05, 0.02), current_gm_time_constant=20.0,
        current_gm_sigma=0.05, mismatch=(1.3,) * 4 + (0.8,) * 8, seed=11, alpha0=0.7, **NOISE),
    'helix, dt 0.05, no rotation to the body frame': SimConfig(
        scenario='helix', duration=30.0, dt=0.05,
        overrides={'controller': {'inertial_to_body': False}}),
}
LOG_FIELDS = ('t_ns', 'eta', 'eta_d', 'tau_body', 'theta_hat', 'eta_dot', 'eta_d_dot',
              'eta_d_ddot')


def _summary(config: SimConfig) -> dict:
    s = summarize(run_offline(config, engine='general'))
    s.pop('run')
    return s


@pytest.mark.parametrize('name', ONE_RUN)
def test_one_run_is_bit_identical_to_the_general_engine(name):
    config = ONE_RUN[name]
    general = run_offline(config, engine='general')
    lean = run_offline(config, engine='lean')
    for f in LOG_FIELDS:
        np.testing.assert_array_equal(getattr(lean, f), getattr(general, f), err_msg=f)
    assert (lean.names, list(lean.theta_true), lean.law_frame) == (
        general.names, list(general.theta_true), general.law_frame)
    assert lean.info['engine'] == 'lean' and general.info['engine'] == 'general'
    assert run_offline(config).info['engine'] == 'lean'         # auto picks it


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


def test_monte_carlo_over_seeds_draws_each_run_its_own_noise_and_current():
    configs = [SimConfig(plant='body', duration=40.0, current=(0.1, 0.0, 0.0),
                         current_gm_time_constant=30.0, current_gm_sigma=0.05, seed=seed,
                         **NOISE) for seed in (1, 2, 3)]
    result = run_batch(configs)
    for config, got in zip(configs, result.summaries):
        assert max_abs_difference(got, _summary(config)) < 1e-9
    rms = [s['final_abs_error']['x'] for s in result.summaries]
    assert len(set(rms)) == 3


def test_a_diverging_run_is_reported_and_the_others_are_kept():
    stable = SimConfig(duration=20.0, dt=0.1)
    wild = SimConfig(duration=20.0, dt=0.1, overrides={'controller': {
        'k_d': [1e5] * 4, 'saturation': [1e6] * 4}})
    with pytest.raises(SimulationDiverged, match='non-finite at t = 0.30 s'):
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
    ([], 'at least one'),
])
def test_what_the_batch_does_not_simulate_is_refused_with_the_reason(configs, match):
    with pytest.raises(ValueError, match=match):
        run_batch(configs)
    if configs:
        assert match in unsupported(configs)


def test_saturation_is_simulated_as_the_controller_core_does():
    """Limits that bite (adaptation stops on the clipped axes): the batch, one run and
    many, gives the general engine's numbers."""
    limited = SimConfig(duration=20.0, overrides={'controller': {
        'saturation': [50.0, 50.0, 50.0, 10.0]}})
    other = SimConfig(duration=20.0, alpha0=0.8, overrides={'controller': {
        'saturation': [80.0, 40.0, 60.0, 5.0]}})
    general = [_summary(c) for c in (limited, other)]
    peak = np.abs(run_offline(limited, engine='general').tau_body).max(axis=0)
    assert peak.tolist() == [50.0, 50.0, 50.0, 10.0]        # the limits bite
    for result in (run_batch([limited]), run_batch([limited, other])):
        for got, expected in zip(result.summaries, general):
            assert max_abs_difference(got, expected) < 1e-9


def test_the_general_engine_is_used_where_the_lean_one_does_not_apply():
    config = SimConfig(law='slotine-li', plant='body', duration=2.0)
    assert run_offline(config).info['engine'] == 'general'
    with pytest.raises(ValueError, match='lean engine does not simulate'):
        run_offline(config, engine='lean')
    with pytest.raises(ValueError, match='engine must be one of'):
        run_offline(config, engine='fast')
    with pytest.raises(ValueError, match='keep_log is for a batch of one'):
        run_batch([SimConfig(duration=1.0)] * 2, keep_log=True)


def test_auv_sim_engine_flag(tmp_path, capsys):
    out = tmp_path / 's.json'
    assert auv_sim(['--duration', '5', '--engine', 'lean', '--quiet', '--summary', str(out)]) == 0
    assert '"engine": "lean"' in out.read_text()
    with pytest.raises(SystemExit) as exc:
        auv_sim(['--law', 'slotine-li', '--plant', 'body', '--duration', '5', '--engine', 'lean'])
    assert exc.value.code == 2
    assert 'lean engine does not simulate' in capsys.readouterr().err
