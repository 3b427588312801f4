"""Fault injection over DDS: the real node processes, a REALTIME plant, faults injected
by pid, observed from this process by an rclpy node (cmd_wrench, odom, /diagnostics).

- plant killed mid-run: no state-derived command leaves the controller once odometry has
  stopped for stale_timeout; a fresh plant (its time restarts at 0): commands resume; the
  recorder records throughout and the bag shows both runs with the gap in between;
- trajectory stopped: commands from a covering reference stop, the watchdog trips (zero
  wrench, ERROR on /diagnostics); restarted: commands resume without a jump;
- invalid parameters at start: each node process exits with status 2 and names the
  parameter (at run time: the nodes' in-process tests).
(SIGKILL of the recorder + repair: test_bag_stops.py.) Each test on its own ROS domain
(the domain_id fixture), localhost discovery, every process ended by its pid in
``finally``.
"""
from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from process_waits import wait_until

from auv_bag import BagReader
from auv_bag.reader import decode
from auv_bringup.dds_run import run_metadata
from auv_bringup.processes import NodeProcess, parameters_yaml, ros_environment, start_node
from auv_bringup.scenario import SimConfig
from auv_common.core import frames
from auv_common.core.timebase import stamp_to_ns
from auv_common.ros import qos
from auv_common.ros.messages import wrench_vector
from auv_common.testing import SpunNode
from auv_trajectory.trajectories import make_trajectory, sample

pytestmark = pytest.mark.dds

REPO = Path(__file__).resolve().parents[1]
SOURCES = [REPO / 'auv_common', REPO / 'auv_adaptive_control', REPO / 'auv_sim_plant',
           REPO / 'auv_trajectory']
STALE_S = 0.5               # the controller's stale_timeout (default)
DELIVERY_S = 0.3            # DDS delivery and scheduling margin at the observer
SIM_TIME = ('-p', 'use_sim_time:=true')


class Observer(SpunNode):
    """An rclpy node in this process, spun on a thread: what the loop publishes, each
    message with its receive time (s, system clock)."""

    def __init__(self, domain: int) -> None:
        super().__init__('fault_observer', domain)
        self._cmds = self.capture(WrenchStamped, 'cmd_wrench', qos.COMMAND)
        self._odoms = self.capture(Odometry, 'odom', qos.STATE)
        self._diags = self.capture(DiagnosticArray, '/diagnostics', 10)
        self._poses = self.capture(PoseStamped, 'reference/pose', qos.REFERENCE)
        self.start()

    def snapshot(self) -> tuple[list, list, list]:
        """(receive time, stamp, wrench) of every command, (receive time, stamp) of every
        odometry sample, (receive time, status) of the controller's statuses."""
        cmds = [(t, *wrench_vector(m)) for m, _, t in self._cmds.timed]
        odoms = [(t, stamp_to_ns(m.header.stamp)) for m, _, t in self._odoms.timed]
        diags = [(t, s) for m, _, t in self._diags.timed for s in m.status
                 if 'adaptive control' in s.name]
        return cmds, odoms, diags

    def poses(self) -> list[tuple[float, int, np.ndarray]]:
        """(receive time, stamp, [x, y, z, psi]) of every reference pose."""
        out = []
        for msg, _, t in self._poses.timed:
            p, q = msg.pose.position, msg.pose.orientation
            out.append((t, stamp_to_ns(msg.header.stamp),
                        np.array([p.x, p.y, p.z, frames.quaternion_to_yaw(q.x, q.y, q.z,
                                                                          q.w)])))
        return out


class Loop:
    """recorder + controller + trajectory + a realtime plant that runs until stopped."""

    def __init__(self, tmp: Path, domain: int) -> None:
        cfg = SimConfig(scenario='paper-circle', start='reference', duration=1.0,
                        clock='realtime')
        params = cfg.node_parameters()
        # forever; wait for controller, recorder and the test's observer on odom
        params['plant'].update(duration=0.0, min_odom_subscribers=3)
        self.bag = tmp / 'bag'
        self.params_file = tmp / 'params.yaml'
        self.params_file.write_text(parameters_yaml({**params, 'recorder': {
            'bag_dir': str(self.bag), 'run_metadata': json.dumps(run_metadata(cfg, params))}}))
        self.env = ros_environment(domain, 'LOCALHOST')
        self.env['PYTHONPATH'] = os.pathsep.join(
            [*map(str, SOURCES), *filter(None, [os.environ.get('PYTHONPATH')])])
        self.tmp = tmp
        self.procs: dict[str, NodeProcess] = {}
        self.old: list[NodeProcess] = []
        self._runs = 0

    def start(self, name: str) -> NodeProcess:
        if name in self.procs:
            self.old.append(self.procs.pop(name))
        self._runs += 1
        proc = start_node(name, self.params_file, self.env, self.tmp / f'logs{self._runs}',
                          'auv', () if name == 'plant' else SIM_TIME)
        self.procs[name] = proc
        return proc

    def start_all(self) -> None:
        for name in ('recorder', 'controller', 'trajectory', 'plant'):
            self.start(name)
        wait_until(lambda: 'starting:' in self.procs['plant'].log_path.read_text(), 45,
                   'the plant to start stepping', self.procs)

    def stop_all(self) -> None:
        for name in ('plant', 'trajectory', 'controller', 'recorder'):
            if name in self.procs:
                self.procs[name].stop(grace=10.0)
        for p in self.old:
            p.stop(grace=5.0)


def nonzero(cmds):
    return [c for c in cmds if np.any(c[2] != 0.0)]


@pytest.fixture
def loop(tmp_path: Path, domain_id: int):
    """The loop on the test's domain, not started, and its observer."""
    obs = Observer(domain_id)
    made = Loop(tmp_path, domain_id)
    try:
        yield made, obs
    finally:
        try:
            made.stop_all()
        finally:
            obs.close()


def bag_odom_stamps(bag: Path) -> list[int]:
    """In the order received: the log times are sim time, which the restart sets back."""
    with BagReader(bag) as r:
        return [stamp_to_ns(decode(m.type_name, m.data).header.stamp)
                for m in r.messages(['/auv/odom'], log_time_order=False)]


# --- plant killed and restarted -----------------------------------------------------------
def test_plant_killed_then_restarted_loop_stops_and_recovers_recorder_records(loop):
    loop, obs = loop
    loop.start_all()
    wait_until(lambda: len(nonzero(obs.snapshot()[0])) >= 300, 20,
               '3 s of commands', loop.procs)
    cmds, odoms, _ = obs.snapshot()
    last_stamp_run1 = odoms[-1][1]
    plant = loop.procs.pop('plant')
    os.kill(plant.pid, signal.SIGKILL)                      # mid-run, no clean stop
    assert plant.popen.wait(timeout=10) == -signal.SIGKILL
    loop.old.append(plant)
    # the rule, over every command of the span: none that is not zero once the odometry
    # is older than stale_timeout (the span: that, delivery, and as long again)
    time.sleep(2 * (STALE_S + DELIVERY_S))
    cmds, odoms, _ = obs.snapshot()
    last_odom_wall = odoms[-1][0]
    late = [c for c in nonzero(cmds) if c[0] > last_odom_wall + STALE_S + DELIVERY_S]
    assert late == [], f'{len(late)} commands after odometry stopped: {late[:3]}'
    assert loop.procs['controller'].poll() is None and loop.procs['recorder'].poll() is None
    run1_end = max(o[1] for o in odoms)

    # a fresh plant: its time restarts at 0
    loop.start('plant')
    t_restart = time.time()
    wait_until(lambda: any(o[0] > t_restart and o[1] < run1_end for o in obs.snapshot()[1]),
               20, 'odometry of the new run', loop.procs)
    wait_until(lambda: len([c for c in nonzero(obs.snapshot()[0])
                            if c[0] > t_restart and c[1] < last_stamp_run1]) >= 10, 20,
               'commands answering the new run', loop.procs)
    wait_until(lambda: len([o for o in obs.snapshot()[1] if o[0] > t_restart]) >= 60, 20,
               'more than half a second of the new run', loop.procs)
    assert all(p.poll() is None for p in loop.procs.values())

    # the recorder recorded throughout: both runs, a gap (time went back) in between
    rec = loop.procs['recorder']
    rec.popen.send_signal(signal.SIGINT)
    assert rec.popen.wait(timeout=30) == 0, rec.log_tail()
    stamps = bag_odom_stamps(loop.bag)
    back = [i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1]]
    assert len(back) == 1, back                       # exactly one restart of time
    before, after = stamps[:back[0]], stamps[back[0]:]
    assert len(before) >= 250 and max(before) >= run1_end - 10**8
    assert len(after) >= 50 and after[0] < 10**9


# --- trajectory stopped and restarted ------------------------------------------------------
def test_trajectory_stopped_watchdog_acts_restarted_resumes_smoothly(loop):
    loop, obs = loop
    loop.start_all()
    wait_until(lambda: len(nonzero(obs.snapshot()[0])) >= 300, 20,
               '3 s of commands', loop.procs)
    t_stop = time.time()
    # (its exit status is not the point here: see the report on rclpy EventsExecutor)
    assert loop.procs['trajectory'].stop(grace=10.0) is not None
    loop.old.append(loop.procs.pop('trajectory'))
    t_stopped = time.time()
    after_stale = t_stopped + STALE_S + DELIVERY_S

    def watchdog_reported() -> bool:
        cmds, _, diags = obs.snapshot()
        zeros = [c for c in cmds if c[0] > after_stale and not np.any(c[2])]
        return len(zeros) >= 5 and any(      # zero wrench at 10 Hz, ERROR on /diagnostics
            w > t_stopped and s.level == DiagnosticStatus.ERROR
            and s.message.startswith('STALE') and 'reference' in s.message
            for w, s in diags)
    wait_until(watchdog_reported, 10, 'the watchdog to trip on the missing reference',
               loop.procs)
    # the rule, over every command until now: nothing that is not zero without a
    # reference; it holds on for a while (five more safe-output periods)
    time.sleep(0.5)
    cmds, _, _ = obs.snapshot()
    before = [c for c in nonzero(cmds) if c[0] <= t_stop + 0.05]
    late = [c for c in nonzero(cmds) if c[0] > after_stale]
    assert late == [], f'{len(late)} non-zero commands without a reference: {late[:3]}'
    assert loop.procs['controller'].poll() is None

    t_restart = time.time()
    loop.start('trajectory')
    wait_until(lambda: len([c for c in nonzero(obs.snapshot()[0]) if c[0] > t_restart]) >= 50,
               20, 'commands after the trajectory restarted', loop.procs)
    wait_until(lambda: any(w > t_restart and s.level != DiagnosticStatus.ERROR
                           and s.message.startswith('ACTIVE')
                           for w, s in obs.snapshot()[2]), 10,
               'the watchdog to clear on /diagnostics', loop.procs)

    wait_until(lambda: any(w > t_restart for w, _, _ in obs.poses()), 10,
               'a reference pose from the restarted node', loop.procs)
    cmds, _, diags = obs.snapshot()
    after = [c for c in nonzero(cmds) if c[0] > t_restart]
    # smooth resumption. The reference: trajectory time is ROS time, so the restarted
    # node goes on along the same path, no jump (every pose, before and after, on it).
    path = make_trajectory()                         # paper-circle, the run's scenario
    poses = obs.poses()
    assert any(w < t_stop for w, _, _ in poses) and any(w > t_restart for w, _, _ in poses)
    for _, t_ns, eta in poses:
        np.testing.assert_allclose(eta, sample(path, t_ns / 1e9).eta, atol=1e-9)
    # The wrench: the vehicle drifted without thrust for ~3 s, so the first command
    # answers that error (measured: about 70 N); it stays moderate (under the 200 N scale
    # of the Table-1 vehicle) and then changes without steps (measured: < 2 N per sample).
    assert np.all(np.abs(after[0][2]) <= 150.0), (before[-1][2], after[0][2])
    seq = np.array([c[2] for c in after[:100]])
    steps = np.max(np.abs(np.diff(seq, axis=0)), axis=0)
    assert np.all(steps <= 10.0), steps
    assert all(np.all(np.isfinite(c[2])) for c in cmds)


# --- invalid parameters --------------------------------------------------------------------
BAD_START = [
    ('plant', {'mass': [-1.0, 109.0, 125.0, 28.8]}, 'mass'),
    ('trajectory', {'waypoints': [0.0, 1.0, 2.0]}, 'waypoints'),
    ('trajectory', {'radius': -5.0}, 'radius'),
    ('controller', {'k_d': [1.0, -2.0, 3.0, 4.0]}, 'k_d'),
    ('recorder', {'bag_dir': ''}, 'bag_dir'),
]


@pytest.mark.parametrize('name, values, words', BAD_START)
def test_invalid_start_parameter_exits_with_status_2_naming_it(tmp_path, domain_id, name,
                                                               values, words):
    params = tmp_path / 'params.yaml'
    params.write_text(parameters_yaml({name: values}))
    env = ros_environment(domain_id, 'LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join(
        [*map(str, SOURCES), *filter(None, [os.environ.get('PYTHONPATH')])])
    proc = start_node(name, params, env, tmp_path / 'logs')
    try:
        code = proc.popen.wait(timeout=30)
    finally:
        proc.stop(grace=5.0)
    log = proc.log_path.read_text()
    assert code == 2, log
    assert words in log and 'Traceback' not in log, log
