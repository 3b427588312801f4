"""Fault injection over DDS: the real node processes, a REALTIME plant, faults injected
by pid, observed from this process by an rclpy node (cmd_wrench, odom, /diagnostics).

- plant killed mid-run: no state-derived command leaves the controller once odometry has
  stopped for stale_timeout; a fresh plant (its time restarts at 0): commands resume; the
  recorder records throughout and the bag shows both runs with the gap in between;
- trajectory stopped: commands from a covering reference stop, the watchdog trips (zero
  wrench, ERROR on /diagnostics); restarted: commands resume without a jump;
- invalid parameters at start: each node process exits with status 2 and names the
  parameter; at run time (in-process): refused with the reason, the old value kept, the
  node goes on working.
(SIGKILL of the recorder + repair: test_bag_stops.py.) ROS_DOMAIN_ID 110-119, localhost
discovery, every process ended by its pid in ``finally``; each test bounded in time.
"""
from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from process_waits import wait_until
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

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
    """An rclpy node in this process, spun on a thread; keeps (wall time, message)."""

    def __init__(self, domain: int) -> None:
        super().__init__('fault_observer', domain)
        self.cmds: list[tuple[float, int, np.ndarray]] = []
        self.odoms: list[tuple[float, int]] = []
        self.diags: list[tuple[float, DiagnosticStatus]] = []
        self.ref_poses: list[tuple[float, int, np.ndarray]] = []
        self.node.create_subscription(PoseStamped, 'reference/pose', self._on_ref_pose,
                                      qos.REFERENCE)
        self._lock = threading.Lock()
        self.node.create_subscription(WrenchStamped, 'cmd_wrench', self._on_cmd, qos.COMMAND)
        self.node.create_subscription(Odometry, 'odom', self._on_odom, qos.STATE)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.start()

    def _on_cmd(self, msg: WrenchStamped) -> None:
        t_ns, tau = wrench_vector(msg)
        with self._lock:
            self.cmds.append((time.monotonic(), t_ns, tau))

    def _on_odom(self, msg: Odometry) -> None:
        with self._lock:
            self.odoms.append((time.monotonic(), stamp_to_ns(msg.header.stamp)))

    def _on_ref_pose(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        eta = np.array([p.x, p.y, p.z, frames.quaternion_to_yaw(q.x, q.y, q.z, q.w)])
        with self._lock:
            self.ref_poses.append((time.monotonic(), stamp_to_ns(msg.header.stamp), eta))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        with self._lock:
            for s in msg.status:
                if 'adaptive control' in s.name:
                    self.diags.append((time.monotonic(), s))

    def snapshot(self):
        with self._lock:
            return list(self.cmds), list(self.odoms), list(self.diags)


class Loop:
    """recorder + controller + trajectory + a realtime plant that runs until stopped."""

    def __init__(self, tmp: Path, domain: int) -> None:
        assert 110 <= domain <= 119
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
def loop_on(tmp_path: Path):
    made: list[tuple[Loop, Observer]] = []

    def make(domain: int) -> tuple[Loop, Observer]:
        obs = Observer(domain)
        loop = Loop(tmp_path, domain)
        made.append((loop, obs))
        return loop, obs
    try:
        yield make
    finally:
        for loop, obs in made:
            try:
                loop.stop_all()
            finally:
                obs.close()


def bag_odom_stamps(bag: Path) -> list[int]:
    """In the order received: the log times are sim time, which the restart sets back."""
    with BagReader(bag) as r:
        return [stamp_to_ns(decode(m.type_name, m.data).header.stamp)
                for m in r.messages(['/auv/odom'], log_time_order=False)]


# --- plant killed and restarted -----------------------------------------------------------
def test_plant_killed_then_restarted_loop_stops_and_recovers_recorder_records(loop_on):
    loop, obs = loop_on(110)
    t_begin = time.monotonic()
    loop.start_all()
    wait_until(lambda: len(nonzero(obs.snapshot()[0])) >= 300, 20,
               '3 s of commands', loop.procs)
    cmds, odoms, _ = obs.snapshot()
    last_stamp_run1 = odoms[-1][1]
    plant = loop.procs.pop('plant')
    os.kill(plant.pid, signal.SIGKILL)                      # mid-run, no clean stop
    assert plant.popen.wait(timeout=10) == -signal.SIGKILL
    loop.old.append(plant)
    time.sleep(2.0)
    cmds, odoms, _ = obs.snapshot()
    last_odom_wall = odoms[-1][0]
    late = [c for c in nonzero(cmds) if c[0] > last_odom_wall + STALE_S + DELIVERY_S]
    assert late == [], f'{len(late)} commands after odometry stopped: {late[:3]}'
    assert loop.procs['controller'].poll() is None and loop.procs['recorder'].poll() is None
    run1_end = max(o[1] for o in odoms)

    # a fresh plant: its time restarts at 0
    loop.start('plant')
    t_restart = time.monotonic()
    wait_until(lambda: any(o[0] > t_restart and o[1] < run1_end for o in obs.snapshot()[1]),
               20, 'odometry of the new run', loop.procs)
    first_new_odom = min(o[0] for o in obs.snapshot()[1] if o[0] > t_restart)
    deadline = first_new_odom + 3.0
    resumed = False
    while time.monotonic() < deadline:
        new = [c for c in nonzero(obs.snapshot()[0])
               if c[0] > t_restart and c[1] < last_stamp_run1]
        if len(new) >= 10:
            resumed = True
            break
        time.sleep(0.05)
    time.sleep(1.0)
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
    assert time.monotonic() - t_begin < 60
    assert resumed, 'commands did not resume after the plant restarted'


# --- trajectory stopped and restarted ------------------------------------------------------
def test_trajectory_stopped_watchdog_acts_restarted_resumes_smoothly(loop_on):
    loop, obs = loop_on(111)
    t_begin = time.monotonic()
    loop.start_all()
    wait_until(lambda: len(nonzero(obs.snapshot()[0])) >= 300, 20,
               '3 s of commands', loop.procs)
    t_stop = time.monotonic()
    # (its exit status is not the point here: see the report on rclpy EventsExecutor)
    assert loop.procs['trajectory'].stop(grace=10.0) is not None
    loop.old.append(loop.procs.pop('trajectory'))
    t_stopped = time.monotonic()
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
    time.sleep(0.5)
    cmds, _, _ = obs.snapshot()
    before = [c for c in nonzero(cmds) if c[0] <= t_stop + 0.05]
    late = [c for c in nonzero(cmds) if c[0] > after_stale]
    assert late == [], f'{len(late)} non-zero commands without a reference: {late[:3]}'
    assert loop.procs['controller'].poll() is None

    t_restart = time.monotonic()
    loop.start('trajectory')
    wait_until(lambda: len([c for c in nonzero(obs.snapshot()[0]) if c[0] > t_restart]) >= 50,
               20, 'commands after the trajectory restarted', loop.procs)
    wait_until(lambda: any(w > t_restart and s.level != DiagnosticStatus.ERROR
                           and s.message.startswith('ACTIVE')
                           for w, s in obs.snapshot()[2]), 10,
               'the watchdog to clear on /diagnostics', loop.procs)

    def pose_after_restart() -> bool:       # the observer's own discovery can lag
        with obs._lock:
            return any(w > t_restart for w, _, _ in obs.ref_poses)
    wait_until(pose_after_restart, 10, 'a reference pose from the restarted node', loop.procs)
    cmds, _, diags = obs.snapshot()
    after = [c for c in nonzero(cmds) if c[0] > t_restart]
    # smooth resumption. The reference: trajectory time is ROS time, so the restarted
    # node goes on along the same path, no jump (every pose, before and after, on it).
    path = make_trajectory()                         # paper-circle, the run's scenario
    with obs._lock:
        poses = list(obs.ref_poses)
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
    assert time.monotonic() - t_begin < 60


# --- invalid parameters --------------------------------------------------------------------
BAD_START = [
    ('plant', {'mass': [-1.0, 109.0, 125.0, 28.8]}, 'mass'),
    ('trajectory', {'waypoints': [0.0, 1.0, 2.0]}, 'waypoints'),
    ('trajectory', {'radius': -5.0}, 'radius'),
    ('controller', {'k_d': [1.0, -2.0, 3.0, 4.0]}, 'k_d'),
    ('recorder', {'bag_dir': ''}, 'bag_dir'),
]


@pytest.mark.parametrize('name, values, words', BAD_START)
def test_invalid_start_parameter_exits_with_status_2_naming_it(tmp_path, name, values, words):
    params = tmp_path / 'params.yaml'
    params.write_text(parameters_yaml({name: values}))
    env = ros_environment(112, 'LOCALHOST')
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


@pytest.fixture
def ctx118():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=118)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_plant_refuses_invalid_parameters_at_run_time_and_goes_on(ctx118):
    from auv_sim_plant.plant_node import PlantNode
    node = PlantNode(context=ctx118)
    try:
        node._odom_pub = node._clock_pub = type('P', (), {'publish': lambda s, m: None})()
        old = node.config
        for name, value, words in (('mass', [-1.0, 1.0, 1.0, 1.0], 'mass'),
                                   ('max_wrench', -1.0, 'max_wrench'),
                                   ('mismatch', [1.0] * 11, 'mismatch'),
                                   ('dt', 0.02, 'read-only')):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful, name
            assert words in result.reason, result.reason
            assert node.config == old
        node._started = True
        node._step()                                      # still steps
        assert node.t_ns == old.dt_ns
        assert node.set_parameters([Parameter('max_wrench', value=500.0)])[0].successful
        assert node.config.max_wrench == 500.0
    finally:
        node.destroy_node()


@pytest.mark.parametrize('force, frame, refused', [
    ((float('nan'), 0.0, 0.0), 'base_link_frd', True),
    ((2e5, 0.0, 0.0), 'base_link_frd', True),            # > max_wrench 1e5
    ((0.0, 0.0, -1e300), 'base_link', True),
    ((10.0, 0.0, 0.0), '', True),                         # no frame: FRD or FLU unknown
    ((10.0, 5.0, 0.0), 'base_link', False),               # FLU: converted
    ((10.0, 5.0, 0.0), 'some_vehicle_frd', False),
])
@pytest.mark.parametrize('as_bytes', [True, False], ids=['raw', 'message'])
def test_plant_refuses_malformed_commands_with_zero_wrench(ctx118, force, frame, refused,
                                                           as_bytes):
    from auv_sim_plant.plant_node import PlantNode
    node = PlantNode(context=ctx118, parameter_overrides=[
        Parameter('clock_mode', value='realtime')])
    try:
        msg = WrenchStamped()
        msg.header.frame_id = frame
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = force
        node._on_cmd(serialize_message(msg) if as_bytes else msg)   # raw: what DDS hands it
        assert node.rejected_commands == int(refused)
        expect = np.zeros(4) if refused else wrench_vector(msg)[1]
        np.testing.assert_array_equal(node._tau, expect)
        assert np.all(np.isfinite(node._tau))
    finally:
        node.destroy_node()


def test_plant_refuses_bytes_that_are_no_wrench_and_keeps_its_command(ctx118):
    from auv_sim_plant.plant_node import PlantNode
    node = PlantNode(context=ctx118, parameter_overrides=[
        Parameter('clock_mode', value='realtime')])
    try:
        good = WrenchStamped()
        good.header.frame_id = 'base_link_frd'
        good.wrench.force.x = 7.0
        node._on_cmd(serialize_message(good))
        data = serialize_message(good)
        for bad in (data[:-9], b'\x00\x00' + data[2:], data + bytes(8), b''):
            node._on_cmd(bad)
        assert node.rejected_commands == 4
        assert list(node._tau) == [7.0, 0.0, 0.0, 0.0]     # the last good one stands
    finally:
        node.destroy_node()


class _Sent:
    """A publisher stand-in that counts subscribers as matched and keeps what is sent."""

    def __init__(self) -> None:
        self.sent: list = []

    def publish(self, msg) -> None:
        self.sent.append(msg)

    def get_subscription_count(self) -> int:
        return 2


def test_realtime_plant_starts_its_clock_with_the_first_command(ctx118):
    """In real time the plant sends t = 0, again after resend_period, and starts stepping
    on its wall timer once a first command has come, whatever its stamp (another
    controller may stamp its commands with its own clock)."""
    from auv_common.ros.messages import wrench_bytes
    from auv_sim_plant.plant_node import PlantNode
    node = PlantNode(context=ctx118, parameter_overrides=[
        Parameter('clock_mode', value='realtime'), Parameter('dt', value=0.01)])
    executor = SingleThreadedExecutor(context=ctx118)
    executor.add_node(node)
    try:
        node._odom_pub, node._clock_pub = _Sent(), _Sent()
        node._cmd_sub_publisher_count = lambda: 1
        node._try_start()                               # subscribers there: t = 0 out
        assert len(node._odom_pub.sent) == 1 and node._step_timer is None
        node._last_sent_wall -= node.config.resend_period + 1.0
        node._try_start()                               # no answer yet: t = 0 again
        assert len(node._odom_pub.sent) == 2 and node._step_timer is None
        node._on_cmd(wrench_bytes(123_456_789, np.ones(4), 'base_link_frd'))
        assert node._step_timer is not None and node._k == 0
        deadline = time.monotonic() + 2.0
        while node._k < 3 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert node._k >= 3                             # the wall timer steps
    finally:
        executor.shutdown()
        node.destroy_node()


def test_controller_and_recorder_refuse_invalid_run_time_values(ctx118, tmp_path):
    from auv_adaptive_control.controller_node import ControllerNode
    from auv_bag.recorder_node import RecorderNode
    ctrl = ControllerNode(context=ctx118)
    try:
        old = ctrl.config
        for name, value in (('k_d', [1.0, -2.0, 3.0, 4.0]), ('saturation', [1.0, 1.0]),
                            ('watchdog_action', 'panic'), ('odom_frame_ids', [''])):
            result = ctrl.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and result.reason, name
            assert ctrl.config == old
    finally:
        ctrl.destroy_node()
    rec = RecorderNode(context=ctx118, parameter_overrides=[
        Parameter('bag_dir', value=str(tmp_path / 'bag'))])
    try:
        result = rec.set_parameters([Parameter('bag_dir', value='')])[0]
        assert not result.successful and 'read-only' in result.reason
    finally:
        rec.close()
        rec.destroy_node()


def test_plant_and_recorder_subscriptions_follow_loop_reliability(ctx118, tmp_path):
    from rclpy.qos import ReliabilityPolicy

    from auv_bag.recorder_node import RecorderNode
    from auv_sim_plant.plant_node import PlantNode
    best_effort = Parameter('loop_reliability', value='best_effort')
    plant = PlantNode(context=ctx118, parameter_overrides=[best_effort])
    try:
        assert plant._cmd_sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        assert plant._odom_pub.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    finally:
        plant.destroy_node()
    rec = RecorderNode(context=ctx118, parameter_overrides=[
        best_effort, Parameter('bag_dir', value=str(tmp_path / 'bag'))])
    try:
        subs = [s.subscription for s in rec._topics.values() if s.subscription is not None]
        assert subs and all(s.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                            for s in subs)
    finally:
        rec.close()
        rec.destroy_node()
