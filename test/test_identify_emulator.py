"""auv-bag identify on a dive of a vehicle written like a third-party driver, over DDS: the
emulator (vehicle_emulator.py: ENU odometry at 10 Hz stamped on the wall clock and sent
50 ms late, its own model of the Table-1 vehicle, whose axes do not couple), the
trajectory node flying the excite scenario within the limits around where the vehicle
is, the controller (gains for 10 Hz) and the recorder as processes on the wall clock.
The bag holds what a vehicle's would: the identification finds the emulator's model,
sees that its axes do not couple, and finds the command delay. ROS_DOMAIN_ID from the
domain_id fixture; every process is ended by its pid."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from process_waits import wait_until
from safety_harness import WAIT_S, Nodes, lasting
from vehicle_emulator import (
    LINEAR_DAMPING,
    MASS,
    QUADRATIC_DAMPING,
    VehicleEmulator,
    VehicleState,
)

from auv_bag.cli import main as bag_main
from auv_bringup.identification.model import PARAMETERS

pytestmark = [pytest.mark.dds, pytest.mark.slow]

TRUTH = dict(zip(PARAMETERS, (*MASS, *LINEAR_DAMPING, *QUADRATIC_DAMPING)))
START = (3.0, -2.0, 6.0, 0.4)          # NED pose of the vehicle when the dive starts
RATE_HZ, DELAY_S = 10.0, 0.05
DIVE_S = 150.0


def test_a_drivers_dive_is_identified(tmp_path: Path, domain_id: int, capsys) -> None:
    nodes = Nodes(tmp_path, domain_id)
    bag = tmp_path / 'dive'
    vehicle = None
    try:
        nodes.start('recorder', {'bag_dir': str(bag)})
        nodes.start('trajectory', {'scenario': 'excite', 'excite_within_limits': True,
                                   'excite_center': list(START), 'blend_time': 0.0})
        nodes.start('controller', {'law': 'slotine-li', 'gain_preset': 'auto',
                                   'expected_odom_rate': RATE_HZ,
                                   'expected_odom_delay': DELAY_S})
        vehicle = VehicleEmulator(domain_id, rate_hz=RATE_HZ, physics_hz=100.0,
                                  delay_s=DELAY_S, frames='enu',
                                  initial=VehicleState(eta=list(START)))
        wait_until(lambda: any(any(c.wrench) for c in vehicle.commands()), WAIT_S,
                   'the controller commanding the vehicle', nodes.procs)
        lasting(DIVE_S)                        # the dive the bag must hold
    finally:
        for name in ('controller', 'trajectory', 'recorder'):     # the recorder last
            nodes.stop(name)
        if vehicle is not None:
            vehicle.close()
    summary, profile = tmp_path / 'identified.json', tmp_path / 'identified.yaml'
    assert bag_main(['identify', str(bag), '--quiet', '--summary', str(summary),
                     '--profile', str(profile)]) == 0
    out = capsys.readouterr().out
    doc = json.loads(summary.read_text())
    assert doc['segments']['source'] == 'diagnostics'
    assert doc['coriolis'] == 'none' and 'do not couple' in out
    for name, p in doc['parameters'].items():
        if name.startswith(('mass', 'inertia', 'quadratic')):
            assert abs(p['value'] / TRUTH[name] - 1.0) < 0.05, (name, p)
    assert min(doc['fit']['velocity_nrmse_percent'].values()) >= 90.0
    # the emulator applies the newest command every 10 ms; it answers a sample sent
    # DELAY_S after the state it measures
    assert DELAY_S - 0.01 <= doc['command_delay_s'] <= DELAY_S + 0.05, doc['command_delay_s']
    assert math.isfinite(doc['condition_number'])

    # what-if on the identified profile: the recorded controller as it tracked, a detuned
    # one worse
    predictions = {}
    for label, extra in (('recorded', []),
                         ('detuned', ['--param', 'controller.gain_preset="default"',
                                      '--param', 'controller.k_d=[1.0, 1.0, 1.0, 0.2]',
                                      '--param', 'controller.lambda=[0.3, 0.3, 0.3, 0.3]'])):
        out = tmp_path / f'{label}.json'
        assert bag_main(['whatif', str(bag), '--profile', str(profile), '--quiet',
                         '--summary', str(out), *extra]) == 0
        predictions[label] = json.loads(out.read_text())
    assert predictions['recorded']['sensor']['odom_rate_hz'] == pytest.approx(RATE_HZ, rel=0.01)
    recorded = predictions['recorded']['recorded']['rms_error_after_50s']
    as_recorded = predictions['recorded']['predicted']['rms_error_after_50s']
    detuned = predictions['detuned']['predicted']['rms_error_after_50s']
    for axis in ('x', 'y', 'z', 'psi'):
        assert as_recorded[axis] <= 2.0 * recorded[axis] + 2e-3, axis
        assert detuned[axis] > 3.0 * as_recorded[axis], axis
