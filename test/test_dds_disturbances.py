"""System test: with every disturbance on (Gauss-Markov current, measurement noise, model
mismatch) the lockstep run of the real node processes over DDS still equals the offline
run of the same configuration to 1e-9: the plant draws the same numbers in the same order
in both, and a lockstep resend repeats a measurement instead of drawing a new one.
"""

import numpy as np
import pytest

from auv_bringup.dds_run import run_dds
from auv_bringup.offline import run_offline
from auv_bringup.scenario import SimConfig

pytestmark = pytest.mark.dds


def assert_same_run(dds, offline, tol=1e-9):
    np.testing.assert_array_equal(dds.t_ns, offline.t_ns)
    for name in ('eta', 'eta_d', 'tau_body', 'theta_hat'):
        a, b = getattr(dds, name), getattr(offline, name)
        assert np.max(np.abs(a - b)) <= tol * max(1.0, np.max(np.abs(b))), name


# (2 cm of pose noise makes the unmodified 12-parameter gradient law drift and diverge
# within seconds (Lambda = 50 turns it into 1 m/s of noise on s): 2 mm for that one)
CASES = {
    'body-slotine-li-excite': (SimConfig(
        scenario='excite', plant='body', law='slotine-li', start='reference', duration=8.0,
        current=(0.1, -0.05, 0.0), current_gm_time_constant=20.0, current_gm_sigma=0.05,
        mismatch=tuple(1.0 + 0.03 * i for i in range(12)), seed=5,
        noise_pose_std=(0.002, 0.002, 0.002, 0.0002),
        noise_twist_std=(0.001, 0.001, 0.001, 0.0001)), 0.002),
    'paper-lawnmower-saturated': (SimConfig(
        scenario='lawnmower', plant='paper', law='paper', gamma='recommended', duration=8.0,
        mismatch=(1.2,) * 12, seed=6, noise_pose_std=(0.02, 0.02, 0.02, 0.002),
        noise_twist_std=(0.01, 0.01, 0.01, 0.001),
        overrides={'controller': {'saturation': [200.0, 200.0, 300.0, 50.0],
                                  'adaptation': 'projection'}}), 0.02),
}


@pytest.mark.parametrize('name', CASES)
def test_lockstep_dds_run_with_disturbances_equals_offline(tmp_path, domain_id,
                                                           name):
    cfg, pose_std = CASES[name]
    result = run_dds(cfg, tmp_path / 'bag', domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)
    offline = run_offline(cfg)
    assert len(result.log.t_ns) == int(round(cfg.duration / cfg.dt)) + 1   # none lost
    assert_same_run(result.log, offline)
    np.testing.assert_allclose(result.log.theta_true, offline.theta_true)   # the true plant
    # the disturbances are really there: the logged (measured) pose is noisy
    assert np.all(np.isfinite(offline.eta))
    assert np.std(np.diff(offline.eta[:, 0], 2)) > 2.0 * pose_std   # sqrt(6) std if white
