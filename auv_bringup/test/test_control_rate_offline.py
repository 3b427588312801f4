"""The offline general engine with the controller at its own rate (control_rate): the
command from the newest sample predicted to each control step."""
import numpy as np
import pytest

from auv_bringup.batch import unsupported
from auv_bringup.cli import main
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig
from auv_common.core.metrics import summarize

SLOW = dict(scenario='paper-circle', law='slotine-li', start='origin', plant='body6',
            odom_rate=5.0, odom_delay=0.1, gains='auto')


@pytest.mark.slow
def test_5hz_odometry_100ms_late_converges_at_20hz_with_prediction():
    # Case 1's first 200 s on the 6-DOF plant, slotine-li with the rule at 20 Hz
    cfg = SimConfig(**SLOW, control_rate=20.0, duration=200.0)
    assert cfg.cores()[2].control_rate == 20.0
    got = summarize(run_offline(cfg, engine='general'))['rms_error_after_50s']
    assert max(got['x'], got['y'], got['z']) < 0.01 and got['psi'] < 0.01
    assert all(np.isfinite(v) for v in got.values())


def test_commands_change_every_control_period_from_the_first_sample_on():
    cfg = SimConfig(**SLOW, control_rate=20.0, duration=2.0)
    tau = run_offline(cfg, engine='general').tau_body
    assert np.all(tau[:10] == 0.0)                  # nothing before the first arrival
    changes = np.nonzero(np.any(np.diff(tau, axis=0) != 0.0, axis=1))[0] + 1
    # every 5 steps (20 Hz at dt 10 ms), from step 10 on (the first sample's arrival)
    assert set(changes) <= set(range(10, 201, 5)) and len(changes) >= 30


def test_the_estimate_adapts_on_the_samples_only():
    """With a control rate the estimate is the same as without: each sample once, at
    its stamp (only the commands, hence the trajectory, differ; here the first
    sample's own update, before any command of either differs)."""
    base = dict(SLOW, duration=0.3)
    event = run_offline(SimConfig(**base), engine='general')
    rate = run_offline(SimConfig(**base, control_rate=20.0), engine='general')
    # the first sample arrives at step 10: both estimators took it, the same number
    np.testing.assert_array_equal(event.theta_hat[10], rate.theta_hat[10])


def test_control_rate_is_checked_and_kept_where_it_is_simulated():
    with pytest.raises(ValueError, match='whole number of plant steps'):
        SimConfig(**SLOW, control_rate=30.0)
    with pytest.raises(ValueError, match='control_rate'):
        SimConfig(**SLOW, control_rate=-1.0)
    cfg = SimConfig(**SLOW, control_rate=20.0)
    assert cfg.node_parameters()['controller']['control_rate'] == 20.0
    assert 'control_rate' in cfg.vehicle_options and 'control_rate' in unsupported([cfg])
    assert cfg.offline_only == ['control_rate']                 # lockstep: offline only
    assert SimConfig(**SLOW, control_rate=20.0, clock='realtime').offline_only == []
    assert 'control_rate' not in SimConfig(**SLOW).node_parameters()['controller']


def test_command_line(tmp_path, capsys):
    out = tmp_path / 's.json'
    assert main(['--law', 'slotine-li', '--plant', 'body6', '--odom-rate', '5',
                 '--odom-delay', '0.1', '--control-rate', '20', '--gains', 'auto',
                 '--duration', '5', '--quiet', '--summary', str(out)]) == 0
    assert '"control_rate": 20.0' in out.read_text()
    with pytest.raises(SystemExit):
        main(['--control-rate', '20', '--transport', 'dds', '--quiet'])   # lockstep
    assert '--control-rate: offline only' in capsys.readouterr().err
