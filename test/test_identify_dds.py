"""auv-bag identify and whatif on a dive recorded over DDS: ``auv-sim --transport dds
--clock realtime`` (run_dds, the test's own ROS_DOMAIN_ID, localhost-only discovery,
every process ended by pid) of the excite scenario on the body plant with 1 mm / 1 mm/s
odometry noise, the recorder writing the controller's supervisor states: the Table-1
vehicle is found from ACTIVE time, and the identified profile predicts the recorded
tracking and ranks a detuned controller below it."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from auv_bag.cli import main as bag_main
from auv_bringup.dds_run import run_dds
from auv_bringup.identification.model import PARAMETERS
from auv_bringup.scenario import SimConfig
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS

TRUTH = dict(zip(PARAMETERS, (*MASS, *DAMPING_LINEAR, *DAMPING_QUADRATIC)))
NOISE = 1e-3


@pytest.mark.dds
@pytest.mark.slow
def test_a_dive_recorded_over_dds_is_identified_and_predicted(tmp_path: Path,
                                                              domain_id: int) -> None:
    config = SimConfig(scenario='excite', plant='body', law='slotine-li', start='reference',
                       duration=100.0, clock='realtime',
                       noise_pose_std=(NOISE,) * 3 + (NOISE / 10,),
                       noise_twist_std=(NOISE,) * 3 + (NOISE / 10,), seed=3)
    bag = tmp_path / 'bag'
    result = run_dds(config, bag, domain_id=domain_id)
    assert result.ok, (result.status, result.exit_codes, result.logs)

    summary, profile = tmp_path / 'identified.json', tmp_path / 'identified.yaml'
    assert bag_main(['identify', str(bag), '--quiet', '--summary', str(summary),
                     '--profile', str(profile)]) == 0
    doc = json.loads(summary.read_text())
    assert doc['segments']['source'] == 'diagnostics'
    assert [s['state'] for s in doc['segments']['supervisor']].count('ACTIVE') >= 1
    for name, p in doc['parameters'].items():
        assert doc['excitation'][name]['status'] == 'good', (name, doc['excitation'][name])
        if TRUTH[name] and name.startswith(('mass', 'inertia', 'quadratic')):
            assert abs(p['value'] / TRUTH[name] - 1.0) < 0.05, (name, p)
    assert min(doc['fit']['velocity_nrmse_percent'].values()) >= 90.0
    assert doc['command_delay_s'] < 0.02        # the plant applies each command at once

    predictions = {}
    for label, extra in (('recorded', []),
                         ('detuned', ['--param', 'controller.k_d=[1.0, 1.0, 1.0, 0.2]',
                                      '--param', 'controller.lambda=[0.5, 0.5, 0.5, 0.5]'])):
        out = tmp_path / f'{label}.json'
        assert bag_main(['whatif', str(bag), '--profile', str(profile), '--quiet',
                         '--summary', str(out), *extra]) == 0
        predictions[label] = json.loads(out.read_text())
    recorded = predictions['recorded']['recorded']['rms_error_after_50s']
    as_recorded = predictions['recorded']['predicted']['rms_error_after_50s']
    detuned = predictions['detuned']['predicted']['rms_error_after_50s']
    for axis in ('x', 'y', 'z', 'psi'):
        assert as_recorded[axis] <= recorded[axis] + 2e-3, axis
        assert detuned[axis] > 3.0 * as_recorded[axis], axis
