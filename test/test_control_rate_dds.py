"""A third-party-style vehicle (vehicle_emulator.py) whose odometry comes at 5 Hz, 100 ms
late, and the controller on the wall clock with gain_preset auto and no rate given: it
measures the odometry's rate and delay, takes the gain rule's gains for them before its
first command (reported on /diagnostics) and converges, at its own rate (control_rate
20 Hz, commanding between samples) or answering each sample; every wrench over the
whole run is finite and within the limits (safety_harness.check_run: no silence,
/diagnostics right). Each run on its own ROS domain (the domain_id fixture)."""
import math
import time

import numpy as np
import pytest
from process_waits import wait_until
from safety_harness import (
    START_POSE,
    WAIT_S,
    ReferenceSource,
    lasting,
    limits_of,
    reference_point,
    running,
    safe_run,
)
from vehicle_emulator import VehicleEmulator, VehicleState

pytestmark = [pytest.mark.dds, pytest.mark.slow]

RUN_S = 40.0
SETTLED_S = 25.0               # errors are measured after this long
SAMPLE_S = 0.1                 # the vehicle's error is sampled this often
CONTROLLER = {'law': 'slotine-li', 'gain_preset': 'auto'}


@pytest.mark.parametrize('control_rate', [20.0, 0.0])
def test_slow_late_odometry_is_tracked_with_gains_for_its_measured_rate(tmp_path, domain_id,
                                                                        control_rate):
    with running(tmp_path, domain_id) as (nodes, observer):
        x0, y0, z0, psi0 = START_POSE
        start = VehicleState(eta=[x0 - 0.5, y0 + 0.3, z0 - 0.2, psi0 + 0.2])
        vehicle = VehicleEmulator(domain_id, rate_hz=5.0, physics_hz=100.0, delay_s=0.1,
                                  initial=start)
        try:
            nodes.start('controller', {**CONTROLLER, 'control_rate': control_rate})
            source = ReferenceSource(observer)
            limits = limits_of(observer)
            wait_until(lambda: any(not c.is_zero for c in observer.commands()), WAIT_S,
                       'the first command from the law', nodes.procs)
            t0 = time.time()
            errors, sent0 = [], vehicle.sent
            with safe_run(observer, limits, nodes.procs, since=t0) as result:
                while time.time() - t0 < RUN_S:     # the run: its rules over every message
                    lasting(SAMPLE_S)
                    t, eta = time.time(), list(vehicle.state.eta)
                    want = reference_point(t - source.t0)
                    wx, wy, wz = want['translation']
                    errors.append((t - t0, eta[0] - wx, eta[1] - wy, eta[2] - wz,
                                   math.remainder(eta[3] - psi0, 2 * math.pi)))
            run = result()
            sent = vehicle.sent - sent0
            source.close()
        finally:
            vehicle.close()
    errors = np.array(errors)
    late = errors[errors[:, 0] > SETTLED_S]
    rms = np.sqrt(np.mean(late[:, 1:] ** 2, axis=0))
    assert np.all(rms[:3] < 0.02) and rms[3] < 0.02, rms          # from 0.5 m, 0.2 rad
    assert np.max(np.abs(late[:, 1:4])) < 0.05, np.max(np.abs(late[:, 1:4]))
    law = run.nonzero()
    assert len({c.stamp_ns for c in law}) == len(law)
    if control_rate:     # the law's commands carry their own time, between the samples
        assert len(law) > 2.5 * sent, (len(law), sent)
    else:                # one command per sample (one may be in flight at the start)
        assert len(law) <= sent + 1, (len(law), sent)
    assert run.states() == {'ACTIVE'}, [s.message for s in run.statuses if s.state != 'ACTIVE'][:5]
    final = [s for s in run.statuses if s.state == 'ACTIVE'][-1]
    assert final.values['rate_warning'] == '', final.values['rate_warning']
    assert float(final.values['odom_rate_hz']) == pytest.approx(5.0, rel=0.2)
    assert float(final.values['odom_delay_s']) == pytest.approx(0.1, abs=0.05)
    assert final.values['gains'].startswith('gain rule for measured odometry at'), \
        final.values['gains']
