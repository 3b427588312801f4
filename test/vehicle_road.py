"""What the vehicle-road tests share: a third-party-like driver (vehicle_emulator.py as its
own process, with its own topic names, ENU, a low rate, starting away from the origin),
the project started as a vehicle user starts it without ROS's tools (``auv-vehicle``),
operated with ``auv-ctl`` only, and an observer that keeps what the driver sends and
receives, the reference windows and /diagnostics.

Only public interfaces: topics, the installed commands and their exit codes and output.
"""
from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from process_waits import wait_until
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64
from trajectory_msgs.msg import MultiDOFJointTrajectory
from vehicle_emulator import THRUSTERS_HEARD

from auv_bringup.processes import NodeProcess, start_process
from auv_common.core.frames import wrap_angle
from auv_common.core.thrusters import layout
from auv_common.ros.messages import odometry_state, reference_window, wrench_fields
from auv_common.testing import Capture, SpunNode

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.prefix) / 'bin'
ODOM = '/mavros/local_position/odom'           # as MAVROS names it (ENU, world frame map)
CMD = '/bluerov2/cmd_wrench'
GAZEBO_THRUSTERS = '/model/bluerov2_heavy/joint/thruster{number}_joint/cmd_thrust'
# where the driver starts: ENU x east, y north, z up, yaw from east (NED: 3, -2, 1.5, 0.7)
START_ENU = (-2.0, 3.0, -1.5, math.pi / 2 - 0.7)
WAIT_S = 60.0                  # every wait is bounded; generous, a loaded machine is slow
DEEP = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                  reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
ANY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                 reliability=ReliabilityPolicy.BEST_EFFORT,
                 durability=DurabilityPolicy.VOLATILE)


def user_environment(domain: int) -> dict[str, str]:
    """A vehicle user's shell: their ROS_DOMAIN_ID, discovery on this host, the venv's
    commands on PATH."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1', PATH=os.pathsep.join([str(BIN), env.get('PATH', '')]))
    return env


def driver_command(domain: int, *, rate: float = 10.0, model: str = 'bluerov2',
                   thrusters: bool = False, disturbance: Sequence[float] = (0, 0, 0, 0),
                   start: Sequence[float] = START_ENU) -> list[str]:
    """The emulator as a MAVROS-like driver: ENU odometry in ``map``, sensor QoS (best
    effort, depth 5), its own topics; with ``thrusters`` it takes one force per BlueROV2
    Heavy thruster on Gazebo-style topics instead of the wrench."""
    cmd = [sys.executable, str(REPO / 'test' / 'vehicle_emulator.py'), '--domain-id',
           str(domain), '--namespace', '/', '--frames', 'enu', '--world-frame', 'map',
           '--odom-topic', ODOM, '--cmd-topic', CMD, '--rate', str(rate), '--physics-rate',
           '100', '--model', model, '--start=' + ','.join(map(str, start)),
           '--reliability', 'best_effort', '--depth', '5',
           '--disturbance=' + ','.join(map(str, disturbance))]
    if thrusters:
        names = layout('bluerov2-heavy').names
        topics = [GAZEBO_THRUSTERS.format(number=i + 1) for i in range(len(names))]
        matrix = thruster_matrix().tolist()
        cmd += ['--thrust-topics', ','.join(topics), '--thrust-matrix', json.dumps(matrix)]
    return cmd


def thruster_matrix() -> np.ndarray:
    """X, Y, Z, N (FRD) of a newton of each BlueROV2 Heavy thruster: the driver's own."""
    return layout('bluerov2-heavy').full_matrix[[0, 1, 2, 5]]


@dataclass
class CtlResult:
    code: int
    out: str
    err: str


def auv_ctl(env: dict[str, str], *args: str) -> CtlResult:
    done = subprocess.run([str(BIN / 'auv-ctl'), *args], env=env, capture_output=True,
                          text=True, timeout=120)
    return CtlResult(done.returncode, done.stdout, done.stderr)


class Observer(SpunNode):
    """Beside the driver: its odometry, the commands it gets, the reference windows and
    the controller's /diagnostics (and each thruster's force when asked)."""

    def __init__(self, domain: int, thruster_topics: Sequence[str] = ()) -> None:
        super().__init__('road_observer', domain)
        self.odometry = self.capture(Odometry, ODOM, ANY)
        self.commands = self.capture(WrenchStamped, CMD, DEEP)
        self.windows = Capture()
        self.node.create_subscription(MultiDOFJointTrajectory, 'reference', self.windows.add,
                                      DEEP, raw=True)
        self.diagnostics = self.capture(DiagnosticArray, '/diagnostics', DEEP)
        self.thrust = [self.capture(Float64, t, DEEP) for t in thruster_topics]
        self.start()

    def poses(self, since: float = 0.0) -> list[tuple[float, np.ndarray]]:
        """(receive time, NED pose) of every odometry sample received after ``since``."""
        return [(received, odometry_state(msg)[1]) for msg, _, received in self.odometry.timed
                if received > since]

    def pose(self) -> np.ndarray:
        return odometry_state(self.odometry.messages[-1])[1]

    def status(self) -> dict[str, str]:
        for msg in reversed(self.diagnostics.messages):
            for s in msg.status:
                if s.name.endswith('/controller: adaptive control'):
                    return {kv.key: kv.value for kv in s.values}
        return {}

    def references(self, since: float = 0.0) -> list[Any]:
        """The reference windows received after ``since`` (receive time, s)."""
        return [reference_window(m) for m, _, received in self.windows.timed
                if received > since]


def reference_at(windows: Sequence[Any], t_ns: int) -> Any | None:
    """The sample a controller uses at ``t_ns``: from the newest window covering it."""
    for w in reversed(windows):
        if w.covers(t_ns):
            return w.sample_at(t_ns)
    return None


# the share of odometry samples a reference window must cover (a trajectory node starved
# of its CPU for longer than a window on a loaded machine leaves a gap, as on a vehicle)
COVERED = 0.95


def tracking_errors(observer: Observer, since: float, until: float) -> np.ndarray:
    """Pose minus reference (x, y, z in m, yaw in rad) of the odometry samples received
    in [since, until], at their stamps; fails on no samples, or on too few covered by a
    reference window."""
    windows = observer.references()
    samples = [odometry_state(msg) for msg, _, received in observer.odometry.timed
               if since <= received <= until]
    assert samples, 'no odometry in the interval'
    out = []
    for t_ns, eta, _ in samples:
        ref = reference_at(windows, t_ns)
        if ref is not None:
            e = eta - ref.eta
            e[3] = wrap_angle(e[3])
            out.append(e)
    assert len(out) >= COVERED * len(samples), (
        f'a reference covers only {len(out)} of {len(samples)} odometry samples')
    return np.array(out)


def command_values(observer: Observer, since: float = 0.0) -> list[tuple[float, list]]:
    """(publish time, FRD [X, Y, Z, N]) of every command the driver got after ``since``."""
    return [(sent, wrench_fields(msg)[2]) for msg, sent, _ in observer.commands.timed
            if sent > since]


@dataclass
class Road:
    """The driver, auv-vehicle and the observer of one test."""

    domain: int
    tmp: Path
    env: dict[str, str]
    observer: Observer
    procs: dict[str, NodeProcess] = field(default_factory=dict)
    thrusters: bool = False            # the driver takes one force per thruster

    def ctl(self, *args: str) -> CtlResult:
        return auv_ctl(self.env, *args)

    def wait(self, predicate, what: str, timeout: float = WAIT_S) -> None:
        wait_until(predicate, timeout, what, self.procs)

    def node_pids(self) -> dict[str, int]:
        """The node processes auv-vehicle says it started."""
        log = self.procs['vehicle'].log_path.read_text(errors='replace')
        line = next(x for x in log.splitlines() if x.startswith('auv-vehicle: started'))
        return {name: int(pid) for name, pid in re.findall(r'(\w+) \((\d+)\)', line)}

    def ready(self) -> None:
        """Until the controller answers auv-ctl and reports the driver's odometry, the
        trajectory references the vehicle's pose (it has heard it: a start can be placed)
        and, with thrusters, the driver has heard a force on each of its thrust topics (an
        operator activates once the driver says it is wired)."""
        self.wait(lambda: len(self.observer.odometry) > 0, 'the driver publishing')
        self.wait(lambda: len(self.observer.windows) > 0, 'a reference window')
        if self.thrusters:
            self.wait(lambda: THRUSTERS_HEARD in self.procs['driver'].log_path.read_text(
                errors='replace'), 'the driver hearing every thruster topic')
        self.wait(lambda: self.ctl('status').code == 0
                  and self.observer.status().get('odom_rate_hz', '') != '',
                  'the controller answering auv-ctl status and measuring the odometry')

    def close(self) -> None:
        try:
            for name in ('vehicle', 'driver'):
                if name in self.procs:
                    self.procs[name].stop(grace=30.0)
        finally:
            self.observer.close()


def start_road(domain: int, tmp: Path, arguments: dict[str, str], *,
               params: str = '', driver: dict | None = None,
               thruster_topics: Sequence[str] = ()) -> Road:
    """The driver, then ``auv-vehicle`` with ``arguments`` (and a params file holding
    ``params`` when given), then the observer."""
    env = user_environment(domain)
    road = Road(domain, tmp, env, Observer(domain, thruster_topics),
                thrusters=bool((driver or {}).get('thrusters')))
    try:
        road.procs['driver'] = start_process('driver', driver_command(domain, **(driver or {})),
                                             env, tmp / 'logs')
        args = dict(arguments)
        if params:
            (tmp / 'params.yaml').write_text(params)
            args['params_file'] = str(tmp / 'params.yaml')
        road.procs['vehicle'] = start_process(
            'vehicle', [str(BIN / 'auv-vehicle'), *(f'{k}:={v}' for k, v in args.items())],
            env, tmp / 'logs')
    except BaseException:
        road.close()
        raise
    return road


# what a MAVROS user puts in params_file: its world frame is map (ENU); the odometry rate
# for gain_preset auto
MAVROS_PARAMS = """/**/controller:
  ros__parameters:
    odom_frame_ids: ['map']
    expected_odom_rate: {rate}
"""
