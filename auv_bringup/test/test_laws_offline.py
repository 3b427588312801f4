"""What the body-frame law must show (offline, the paper's full durations)."""
import numpy as np
import pytest

from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import summarize

# each test simulates hundreds to thousands of seconds
pytestmark = pytest.mark.slow


@pytest.mark.parametrize('scenario,duration', [('paper-circle', 700.0), ('paper-spiral', 1500.0)])
def test_slotine_li_on_the_body_plant_stays_within_a_centimetre(scenario, duration):
    log = run_offline(SimConfig(scenario=scenario, plant='body', law='slotine-li',
                                start='reference', alpha0=0.5, duration=duration))
    s = summarize(log)
    err = np.abs(log.errors())
    assert err[:, 0].max() < 0.01 and err[:, 1].max() < 0.01     # x, y never reach 1 cm
    if scenario == 'paper-spiral':
        assert s['settle_time_s']['0.01']['z'] is not None
        assert s['settle_time_s']['0.01']['z'] < 10.0            # z below 1 cm within 10 s
    else:
        assert err[:, 2].max() < 0.01
    assert all(s['rms_error_after_50s'][a] < 0.002 for a in ('x', 'y', 'z'))
    assert list(s['alpha_hat_final']) == ['m11', 'm22', 'm33', 'm44', 'Xu', 'Yv', 'Zw', 'Nr',
                                          'Xuu', 'Yvv', 'Zww', 'Nrr']


def test_projection_keeps_estimates_in_bounds_and_saturation_holds_under_noise_and_current():
    limits = [200.0, 200.0, 300.0, 50.0]
    cfg = SimConfig(scenario='paper-circle', plant='body', law='slotine-li', start='reference',
                    duration=600.0, current=(0.1, 0.0, 0.0), seed=1,
                    noise_pose_std=(0.01, 0.01, 0.01, 0.001),
                    noise_twist_std=(0.01, 0.01, 0.01, 0.001),
                    overrides={'controller': {'adaptation': 'projection', 'saturation': limits}})
    log = run_offline(cfg)
    from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
    a = CONTROLLER_PARAMETERS.build_from(cfg.node_parameters()['controller']).adaptation
    assert np.all(log.theta_hat >= np.array(a.low)) and np.all(log.theta_hat <= np.array(a.high))
    assert np.all(np.abs(log.tau_body) <= np.array(limits) + 1e-9)
    assert np.sqrt(np.mean(np.sum(log.errors()[log.t_ns >= 50e9, :3] ** 2, axis=1))) < 0.1


def test_on_excite_slotine_li_identifies_every_parameter_within_5_percent():
    """Noise-free, persistently exciting path, 5x the recommended Gamma (bench/matrix.py's
    identification row): every estimate ends within 5 % of the truth; Yv, whose truth is
    0, within 5 % of the mean of the other linear damping terms (Xu, Zw, Nr)."""
    from auv_adaptive_control.laws.slotine_li import SLOTINE_LI_GAMMA_RECOMMENDED
    gamma = [5.0 * g for g in SLOTINE_LI_GAMMA_RECOMMENDED]
    log = run_offline(SimConfig(scenario='excite', plant='body', law='slotine-li',
                                start='reference', duration=3000.0,
                                overrides={'controller': {'gamma_preset': 'custom',
                                                          'gamma': gamma}}))
    true, est = np.array(log.theta_true), log.theta_hat[-1]
    linear = [abs(t) for n, t in zip(log.names, true) if n in ('Xu', 'Zw', 'Nr')]
    for name, t, e in zip(log.names, true, est):
        bound = 0.05 * (abs(t) if t else float(np.mean(linear)))
        assert abs(e - t) <= bound, (name, e, t)
