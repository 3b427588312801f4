"""The road from a clone to a vehicle, over DDS: a MAVROS-like driver as its own process
(vehicle_emulator.py: its own topic names, ENU odometry in ``map`` at 10 Hz with sensor
QoS, a BlueROV2-like model, starting away from the origin, a current pushing it), the
project started with ``auv-vehicle`` (the pip path: no ros2 launch, no ros2 CLI) and
operated with ``auv-ctl`` only.

- after ``activate`` the controller holds the pose the vehicle had then, against the
  current; nothing moves toward the path's start;
- ``start`` places the path at the vehicle's pose and heading and starts it from rest
  within the limits (a params_file value over the profile's), tracking follows; ``hold``
  brings it to rest; every force within the profile's saturation;
- every ``auv-ctl`` command, a clear failure when no controller answers;
- the allocator on a vehicle, each thruster's force on its own topic driving the vehicle;
- Ctrl-C ends every node; the bag holds the remapped topics and the parameters in force.
"""
from __future__ import annotations

import json
import math
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest
from vehicle_road import (
    CMD,
    GAZEBO_THRUSTERS,
    MAVROS_PARAMS,
    ODOM,
    auv_ctl,
    command_values,
    start_road,
    thruster_matrix,
    tracking_errors,
    user_environment,
)

from auv_bag import BagReader
from auv_bringup.profiles import load_profile
from auv_common.core.thrusters import layout
from auv_trajectory.trajectories import make_trajectory

pytestmark = [pytest.mark.dds, pytest.mark.slow]

PROFILE = load_profile('bluerov2-heavy')
HOLD_S = 8.0                 # how long the hold is watched after activation
HOLD_TOLERANCE_M = 0.02
CURRENT = (1.0, 0.5, 0.0, 0.0)          # N: the driver's body-frame current
MAX_ACCELERATION = 0.1                  # m/s^2, the params_file's, under the profile's 0.2
PARAMS = MAVROS_PARAMS.format(rate=10.0) + f"""/**/trajectory:
  ros__parameters:
    max_acceleration: {MAX_ACCELERATION}
"""


def test_hold_then_a_relative_start_then_hold_and_the_bag(tmp_path: Path, domain_id: int):
    bag = tmp_path / 'dive1'
    road = start_road(domain_id, tmp_path, {
        'vehicle': 'bluerov2-heavy', 'odom_topic': ODOM, 'cmd_wrench_topic': CMD,
        'record': 'true', 'bag_dir': str(bag)}, params=PARAMS,
        driver={'disturbance': CURRENT})
    try:
        road.ready()
        obs = road.observer
        status = road.ctl('status')
        assert status.code == 0 and 'lifecycle unconfigured' in status.out, status
        # inactive: only zero wrenches, while the current moves the vehicle
        drift_from = obs.pose()
        road.wait(lambda: np.linalg.norm(obs.pose()[:2] - drift_from[:2]) > 0.05,
                  'the current moving the uncontrolled vehicle')
        assert all(not any(v) for _, v in command_values(obs))
        answer = road.ctl('activate')
        activated = time.time()
        at_activation = obs.pose()
        assert answer.code == 0 and 'active' in answer.out, answer
        # the hold: the vehicle stays where it was, against the current
        time.sleep(HOLD_S)
        held = [p for t, p in obs.poses(activated)]
        assert len(held) >= HOLD_S * 10 * 0.8
        offsets = [np.linalg.norm(p[:3] - at_activation[:3]) for p in held]
        assert max(offsets) < HOLD_TOLERANCE_M, max(offsets)
        assert max(abs(math.remainder(p[3] - at_activation[3], math.tau)) for p in held) < 0.05
        for w in obs.references(activated + 0.5):
            for s in w.samples:
                assert np.linalg.norm(s.eta[:3] - at_activation[:3]) < HOLD_TOLERANCE_M
                assert not s.eta_dot.any() and not s.eta_ddot.any()
        # the start: the path placed at the vehicle, from rest, within the limits
        at_start = obs.pose()
        answer = road.ctl('start')
        started = time.time()
        assert answer.code == 0 and answer.out.startswith('tracking paper-circle from'), answer
        road.wait(lambda: any(s.eta_dot.any() for w in obs.references(started)
                              for s in w.samples), 'the reference moving')
        time.sleep(30.0)
        windows = obs.references(started)
        _assert_on_the_placed_circle(windows, at_start)
        _assert_within(windows, PROFILE.trajectory.max_speed, MAX_ACCELERATION)
        errors = tracking_errors(obs, started + 15.0, started + 30.0)
        rms = np.sqrt(np.mean(errors ** 2, axis=0))
        assert np.linalg.norm(rms[:3]) < 0.02, rms
        # hold: to rest along the path, then still
        answer = road.ctl('hold')
        assert answer.code == 0 and 'stopping paper-circle' in answer.out, answer
        stopped = time.time()
        road.wait(lambda: any(not any(s.eta_dot.any() for s in w.samples)
                              for w in obs.references(stopped)), 'the reference at rest')
        forces = [v for _, v in command_values(obs)]
        assert forces
        assert np.all(np.abs(forces) <= np.array(PROFILE.saturation) + 1e-9)
    finally:
        road.close()
    assert road.procs['vehicle'].poll() == 0, road.procs['vehicle'].log_tail()
    with BagReader(bag) as reader:
        counts = {t: 0 for t in (ODOM, CMD)}
        for m in reader.messages():
            if m.topic in counts:
                counts[m.topic] += 1
        params = reader.metadata()['auv_node_parameters']
    assert all(counts.values()), counts
    assert json.loads(params['trajectory'])['max_acceleration'] == MAX_ACCELERATION
    assert json.loads(params['controller'])['saturation'] == list(PROFILE.saturation)
    assert json.loads(params['controller'])['odom_frame_ids'] == ['map']


def _assert_on_the_placed_circle(windows, at_start: np.ndarray) -> None:
    """Every sample on the paper's circle moved to the vehicle: radius R about the centre
    placed as the path's start was, at the vehicle's depth; never near the circle's own
    start 10 m from the origin."""
    path = make_trajectory('paper-circle').path
    p0 = path.sample(0.0).eta
    turn = at_start[3] - p0[3]
    c, s = math.cos(turn), math.sin(turn)
    d = -p0[:2]                                 # start -> centre (the origin), path frame
    centre = at_start[:2] + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])
    for w in windows:
        for smp in w.samples:
            assert abs(np.linalg.norm(smp.eta[:2] - centre) - path.radius) < 1e-6
            assert smp.eta[2] == pytest.approx(at_start[2], abs=0.02)
            assert np.linalg.norm(smp.eta[:3] - p0[:3]) > 5.0


def _assert_within(windows, max_speed: float, max_acceleration: float) -> None:
    for w in windows:
        for s in w.samples:
            assert np.linalg.norm(s.eta_dot[:3]) <= max_speed + 1e-9
            assert np.linalg.norm(s.eta_ddot[:3]) <= max_acceleration + 1e-9


def test_every_auv_ctl_command_and_ctrl_c_ends_every_node(tmp_path: Path, domain_id: int):
    road = start_road(domain_id, tmp_path, {
        'vehicle': 'bluerov2-heavy', 'odom_topic': ODOM, 'cmd_wrench_topic': CMD,
        'thrusters': 'none'}, params=MAVROS_PARAMS.format(rate=10.0))
    try:
        road.ready()
        obs = road.observer
        refused = road.ctl('start')
        assert refused.code == 1 and 'activate it first' in refused.err, refused
        assert len(refused.err.strip().splitlines()) == 1
        assert road.ctl('activate').code == 0
        again = road.ctl('activate')
        assert again.code == 0 and 'already active' in again.out
        assert road.ctl('start').code == 0
        status = road.ctl('status')
        assert status.code == 0, status
        for words in ('lifecycle active', 'supervisor: ACTIVE', 'e-stop: released'):
            assert words in status.out, status.out
        assert re.search(r'odometry: [\d.]+ Hz, [\d.e-]+ s late', status.out), status.out
        answer = road.ctl('estop')
        latched = time.time()
        assert answer.code == 0 and 'e-stop latched' in answer.out, answer
        time.sleep(1.0)
        assert all(not any(v) for t, v in command_values(obs, latched + 0.2))
        status = road.ctl('status')
        assert 'e-stop: latched' in status.out and 'supervisor: ESTOP' in status.out, status
        answer = road.ctl('release')
        assert answer.code == 0 and 'released' in answer.out, answer
        assert road.ctl('activate').code == 0
        assert road.ctl('hold').code == 0
        answer = road.ctl('deactivate')
        inactive = time.time()
        assert answer.code == 0 and 'inactive' in answer.out, answer
        time.sleep(1.0)
        assert all(not any(v) for t, v in command_values(obs, inactive + 0.2))
        assert 'lifecycle inactive' in road.ctl('status').out
        pids = road.node_pids()
        assert set(pids) == {'trajectory', 'controller'}
    finally:
        road.close()
    assert road.procs['vehicle'].poll() == 0, road.procs['vehicle'].log_tail()
    for name, pid in pids.items():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_auv_ctl_says_so_when_no_controller_answers(domain_id: int) -> None:
    env = user_environment(domain_id)
    for command, words in (('status', 'no controller answers at /auv/controller/get_state'),
                           ('activate', 'no controller answers'),
                           ('release', 'no subscriber of /auv/estop'),
                           ('estop', 'no subscriber of /auv/estop'),
                           ('start', 'no trajectory answers at /auv/trajectory/start')):
        result = auv_ctl(env, command, '--timeout', '2')
        assert result.code == 1 and words in result.err, (command, result)
        assert len(result.err.strip().splitlines()) == 1 and 'Traceback' not in result.err


def test_the_allocator_drives_a_vehicle_through_each_thruster_topic(tmp_path: Path,
                                                                    domain_id: int) -> None:
    thrusters = layout('bluerov2-heavy')
    topics = [GAZEBO_THRUSTERS.format(number=i + 1) for i in range(len(thrusters.names))]
    road = start_road(domain_id, tmp_path, {
        'vehicle': 'bluerov2-heavy', 'odom_topic': ODOM, 'cmd_wrench_topic': CMD,
        'thruster_topic_pattern': GAZEBO_THRUSTERS}, params=MAVROS_PARAMS.format(rate=10.0),
        driver={'thrusters': True, 'disturbance': CURRENT}, thruster_topics=topics)
    try:
        road.ready()
        obs = road.observer
        assert road.ctl('activate').code == 0
        activated = time.time()
        at_activation = obs.pose()
        time.sleep(HOLD_S)
        offsets = [np.linalg.norm(p[:3] - at_activation[:3]) for _, p in obs.poses(activated)]
        assert offsets and max(offsets) < HOLD_TOLERANCE_M, max(offsets)
        assert road.ctl('start').code == 0
        started = time.time()
        time.sleep(20.0)
        errors = tracking_errors(obs, started + 10.0, started + 20.0)
        assert np.linalg.norm(np.sqrt(np.mean(errors ** 2, axis=0))[:3]) < 0.03
        # every thruster got forces within what it can give, and they made the vehicle move
        low, high = -np.array(thrusters.max_reverse), np.array(thrusters.max_forward)
        for capture, lo, hi in zip(obs.thrust, low, high):
            values = [m.data for m in capture.messages]
            assert values and all(lo - 1e-9 <= v <= hi + 1e-9 for v in values)
        assert any(any(m.data for m in c.messages) for c in obs.thrust)
        assert thruster_matrix().shape == (4, len(topics))
    finally:
        road.close()
