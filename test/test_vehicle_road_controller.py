"""The vehicle road's checks that rest on the controller's side of the bring-up: gains that
follow the measured odometry rate (gain_preset auto with no rate given, so a 5 Hz driver
converges with the profile's defaults) and volatile commands (no subscriber, whatever QoS
it asks for, is handed a command older than a second). Same driver and road as
test_vehicle_road.py (a MAVROS-like process, ``auv-vehicle``, ``auv-ctl``), with no
parameters file: only the launch arguments, as a user starts it."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from vehicle_road import CMD, ODOM, start_road, tracking_errors

from auv_bringup.vehicle_plan import vehicle_plan
from auv_common.ros.messages import wrench_fields
from auv_common.testing import Capture

STALE_S = 1.0


def test_a_vehicle_profile_needs_no_odometry_rate() -> None:
    for vehicle in ('bluerov2-heavy', 'paper'):
        vehicle_plan({'vehicle': vehicle})


@pytest.mark.dds
@pytest.mark.slow
def test_a_5_hz_driver_converges_with_the_profiles_defaults(tmp_path: Path,
                                                            domain_id: int) -> None:
    road = start_road(domain_id, tmp_path, {
        'vehicle': 'paper', 'odom_topic': ODOM, 'cmd_wrench_topic': CMD},
        driver={'rate': 5.0, 'model': 'paper'})
    try:
        road.ready()
        assert road.ctl('activate').code == 0
        assert road.ctl('start').code == 0
        started = time.time()
        time.sleep(60.0)
        errors = tracking_errors(road.observer, started + 30.0, started + 60.0)
        rms = np.sqrt(np.mean(errors ** 2, axis=0))
        assert np.all(rms[:3] < 0.01), rms
    finally:
        road.close()


@pytest.mark.dds
@pytest.mark.slow
def test_no_stale_command_reaches_a_transient_local_subscriber(tmp_path: Path,
                                                               domain_id: int) -> None:
    road = start_road(domain_id, tmp_path, {
        'vehicle': 'bluerov2-heavy', 'odom_topic': ODOM, 'cmd_wrench_topic': CMD,
        'thrusters': 'none'})
    try:
        road.ready()
        assert road.ctl('activate').code == 0
        assert road.ctl('start').code == 0
        time.sleep(5.0)                       # commands in the writer's history
        assert road.ctl('estop').code == 0
        time.sleep(3.0)                       # what was commanded before is stale now
        late = road.observer.node
        latched, fresh = Capture(), Capture()
        late.create_subscription(WrenchStamped, CMD, latched.add, QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=5000,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        late.create_subscription(WrenchStamped, CMD, fresh.add, 10)
        time.sleep(5.0)
        assert len(fresh) > 0                 # the subscription that must hear commands
        for capture in (latched, fresh):
            for msg, _, received in capture.timed:
                age = received - wrench_fields(msg)[0] / 1e9
                assert age <= STALE_S, f'a command {age:.1f} s old'
        status = road.observer.status()
        assert len(latched) > 0 or int(status.get('qos_incompatible', '0')) > 0, status
    finally:
        road.close()
