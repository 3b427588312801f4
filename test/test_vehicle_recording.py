"""Recording beside a vehicle: no simulation, no /clock, a driver's own topic names, a
stalled recorder, an e-stop.

Trajectory and controller run as processes on the wall clock (``use_sim_time:=false``);
test/vehicle_emulator.py, a driver written as a third party would write it, publishes
odometry at 50 Hz with depth-10 reliable QoS on its own topics (namespace
/mavros/local_position: odometry and commands outside the controller's namespace, the
controller remapped to them as a launch file remaps it); the recorder is started as
``ros2 run`` starts it (the installed executable with ``--ros-args``, namespace /auv,
told nothing of the remapping). Midway the recorder is stopped with SIGSTOP for 1 s,
then an e-stop is pressed from a default-QoS publisher. An observer subscribed alongside
sees what was sent. The bag must hold every command from the first one the recorder
matched (those before counted as lost), every odometry sample outside the
stall (what was lost in it is counted), the remapped topics and their roles, the e-stop,
/diagnostics and the nodes' parameters; analysis measures the ACTIVE time only and
lists the e-stop; two independent readers open it. The test's own ROS domain (the
domain_id fixture); every process is ended by its pid.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest
from bag_readers import counts_mcap, counts_rosbags
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from process_waits import wait_until
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from trajectory_msgs.msg import MultiDOFJointTrajectory

from auv_adaptive_control import __version__
from auv_bag import BagReader, decode
from auv_bag.cli import main as bag_cli
from auv_bringup.processes import NodeProcess, parameters_yaml, ros_environment, start_node
from auv_bringup.scenario import SimConfig
from auv_common.testing import SpunNode

pytestmark = pytest.mark.dds

REPO = Path(__file__).resolve().parents[1]
SOURCES = [REPO / 'auv_common', REPO / 'auv_adaptive_control', REPO / 'auv_sim_plant',
           REPO / 'auv_trajectory']
RECORDER = Path(sys.prefix) / 'lib' / 'auv_bag' / 'recorder_node'
STALL_S = 1.0
DRIVER_NS = '/mavros/local_position'            # the driver's topics: not the controller's
ODOM = f'{DRIVER_NS}/odom'
CMD = f'{DRIVER_NS}/cmd_wrench'
REMAP = ('-r', f'odom:={ODOM}', '-r', f'cmd_wrench:={CMD}')
# odometry received by the observer this close to the stall may be lost with it
STALL_MARGIN_S = 0.2


class Observer(SpunNode):
    """Subscribed beside the recorder: every command and odometry sample as bytes, with
    its arrival time, and /diagnostics; also the e-stop button."""

    def __init__(self, domain: int) -> None:
        super().__init__('observer', domain)
        deep = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
        self._lock = threading.Lock()
        self.commands: list[bytes] = []
        self.odometry: list[tuple[float, bytes]] = []
        self.node.create_subscription(WrenchStamped, CMD, self._heard_command, deep, raw=True)
        self.node.create_subscription(Odometry, ODOM, self._heard_odometry, deep, raw=True)
        self.references = 0
        self.node.create_subscription(MultiDOFJointTrajectory, 'reference',
                                      self._heard_reference, deep, raw=True)
        self.estop = self.node.create_publisher(Bool, 'estop', 10)    # default QoS
        self.diagnostics = self.capture(DiagnosticArray, '/diagnostics', 10)
        self.start()

    def says_estop(self) -> bool:
        """Whether the controller has said ESTOP on /diagnostics."""
        return any(s.message.startswith('ESTOP') for m in self.diagnostics.messages
                   for s in m.status)

    def _heard_command(self, data: bytes) -> None:
        with self._lock:
            self.commands.append(data)

    def _heard_reference(self, _data: bytes) -> None:
        self.references += 1

    def _heard_odometry(self, data: bytes) -> None:
        with self._lock:
            self.odometry.append((time.monotonic(), data))

    def snapshot(self) -> tuple[list[bytes], list[tuple[float, bytes]]]:
        with self._lock:
            return list(self.commands), list(self.odometry)


class Process:
    """A process the test starts itself (vehicle, recorder), output to a log file."""

    def __init__(self, name: str, cmd: list[str], env: dict[str, str], logs: Path) -> None:
        logs.mkdir(parents=True, exist_ok=True)
        self.name = name
        self.log_path = logs / f'{name}.log'
        self._log = self.log_path.open('wb')
        self.popen = subprocess.Popen(cmd, env=env, stdout=self._log,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self.pid = self.popen.pid

    def poll(self) -> int | None:
        return self.popen.poll()

    def log_tail(self, lines: int = 30) -> str:
        return '\n'.join(self.log_path.read_text(errors='replace').splitlines()[-lines:])

    def stop(self, grace: float = 15.0) -> int:
        if self.popen.poll() is None:
            os.kill(self.pid, signal.SIGCONT)       # a stopped process cannot act on SIGINT
            os.kill(self.pid, signal.SIGINT)
            try:
                self.popen.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                os.kill(self.pid, signal.SIGKILL)
                self.popen.wait(timeout=10)
        self._log.close()
        return self.popen.returncode


def user_environment(domain: int) -> dict[str, str]:
    """What a user's shell has after sourcing the install: the venv's bin on PATH."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1',
               PATH=os.pathsep.join([str(Path(sys.prefix) / 'bin'), env.get('PATH', '')]))
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    return env


@pytest.fixture
def vehicle_run(tmp_path: Path, domain_id: int) -> Iterator[dict]:
    procs: dict[str, Process | NodeProcess] = {}
    observer: Observer | None = None
    try:
        cfg = SimConfig(scenario='paper-circle', start='reference', clock='realtime')
        params = cfg.node_parameters()
        params_file = tmp_path / 'params.yaml'
        params_file.write_text(parameters_yaml({n: params[n]
                                                for n in ('controller', 'trajectory')}))
        logs = tmp_path / 'logs'
        bag = tmp_path / 'vehicle-run'
        env = user_environment(domain_id)
        procs['recorder'] = Process('recorder', [str(RECORDER), '--ros-args', '-r',
                                                 '__ns:=/auv', '-p', f'bag_dir:={bag}'],
                                    env, logs)
        wait_until(lambda: 'recorder ready' in procs['recorder'].log_path.read_text(), 60,
                   'the recorder to start', procs)
        observer = Observer(domain_id)
        node_env = ros_environment(domain_id, 'LOCALHOST')
        node_env['PYTHONPATH'] = os.pathsep.join(
            [*map(str, SOURCES), *filter(None, [os.environ.get('PYTHONPATH')])])
        wall = ('-p', 'use_sim_time:=false')
        procs['trajectory'] = start_node('trajectory', params_file, node_env, logs, 'auv', wall)
        procs['controller'] = start_node('controller', params_file, node_env, logs, 'auv',
                                         (*wall, '-p', 'autostart:=true', *REMAP))
        # the vehicle once the reference has flowed for a second (4 windows), so the
        # recorder has it too: every odometry sample has a reference to track
        wait_until(lambda: observer.references >= 4, 60, 'the trajectory publishing', procs)
        procs['vehicle'] = Process('vehicle', [
            sys.executable, str(REPO / 'test' / 'vehicle_emulator.py'), '--domain-id',
            str(domain_id), '--namespace', DRIVER_NS, '--rate', '50', '--reliability',
            'reliable', '--depth', '10'],
            env, logs)
        yield {'procs': procs, 'observer': observer, 'bag': bag, 'params': params}
    finally:
        for name in ('vehicle', 'controller', 'trajectory', 'recorder'):
            if name in procs:
                procs[name].stop(grace=15.0)
        if observer is not None:
            observer.close()


def bag_messages(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with BagReader(bag) as r:
        for m in r.messages():
            out.setdefault(m.topic, []).append(bytes(m.data))
    return out


def test_vehicle_run_stalled_recorder_and_estop_are_all_in_the_bag(vehicle_run: dict) -> None:
    procs, observer, bag = vehicle_run['procs'], vehicle_run['observer'], vehicle_run['bag']
    recorder = procs['recorder']
    # 6 s of the loop before the stall from the moment the recorder has found the
    # remapped command topic in the graph (it may take a few seconds on a loaded machine,
    # and a moment more to match): enough commands in the bag to compare below
    wait_until(lambda: f'recording {CMD} [' in recorder.log_path.read_text(), 90,
               'the recorder subscribing the remapped command topic', procs)
    seen = len(observer.snapshot()[0])
    wait_until(lambda: len(observer.snapshot()[0]) >= seen + 300, 90,
               'the controller answering the vehicle', procs)
    os.kill(recorder.pid, signal.SIGSTOP)
    t_stop = time.monotonic()
    time.sleep(STALL_S)         # the stall: what is lost in it, and only then, is counted
    t_cont = time.monotonic()
    os.kill(recorder.pid, signal.SIGCONT)
    # the e-stop from a default-QoS publisher, once the controller (best effort) and the
    # recorder (reliable, so the acknowledgement below is its) have matched it
    wait_until(lambda: 'recording /auv/estop' in recorder.log_path.read_text() and
               observer.estop.get_subscription_count() >= 2, 30,
               'the recorder subscribing estop', procs)
    observer.estop.publish(Bool(data=True))
    assert observer.estop.wait_for_all_acked(Duration(seconds=10))
    wait_until(observer.says_estop, 30, 'the controller saying ESTOP on /diagnostics', procs)
    for name in ('vehicle', 'controller', 'trajectory'):
        procs[name].stop(grace=15.0)
    os.kill(recorder.pid, signal.SIGINT)
    assert recorder.popen.wait(timeout=60) == 0, recorder.log_tail()

    got = bag_messages(bag)
    # the observer has had every command the bag has (the controller's last one included)
    wait_until(lambda: observer.snapshot()[0][-1:] == got[CMD][-1:], 30,
               'the observer to have the last command', {})
    commands, odometry = observer.snapshot()
    # every command from the first one the recorder got, in order: it learns the remapped
    # command topic from the graph, so it may match the controller a moment after the
    # observer or before it; what it missed before that is counted, nothing after
    assert len(commands) >= 250
    assert '/auv/odom' not in got and '/auv/cmd_wrench' not in got
    both = min(len(got[CMD]), len(commands))
    assert both >= 250 and got[CMD][-both:] == commands[-both:]
    # every odometry sample outside the stall, from the first one both got (the driver's
    # publisher is volatile: what it sent before discovery matched it with the recorder
    # or the observer, one a moment after the other, was never meant for that reader);
    # what is missing was lost in the stall, and said
    recorded = set(got[ODOM])
    first = next(i for i, (_t, data) in enumerate(odometry) if data in recorded)
    assert odometry[first][0] < t_stop - 1.0
    missing = [t for t, data in odometry[first:] if data not in recorded]
    assert all(t_stop - STALL_MARGIN_S <= t <= t_cont + STALL_MARGIN_S for t in missing), (
        [round(t - t_stop, 3) for t in missing], STALL_S)
    with BagReader(bag) as r:
        meta = r.metadata()
    loss = {t: json.loads(v) for t, v in meta['auv_recording'].items()}
    # no command lost once the recorder matched the controller, the stall included
    cmd_loss = loss[CMD]
    assert cmd_loss['lost'] == cmd_loss['lost_before_match'], cmd_loss
    assert cmd_loss['written'] == cmd_loss['received'] == len(got[CMD])
    # the controller's one publisher: its sequence numbers count every command it sent
    assert len(commands) <= cmd_loss['received'] + cmd_loss['lost_before_match']
    assert loss[ODOM]['lost'] >= len(missing)
    assert loss[ODOM]['written'] == len(got[ODOM])
    if missing:
        assert f'lost {ODOM}' in recorder.log_path.read_text()
    # which recorded topic is what, found by the recorder in the graph
    assert meta['auv_topic_roles'] == {'controller': '/auv/controller', 'odometry': ODOM,
                                       'reference': '/auv/reference', 'command': CMD,
                                       'estimate': '/auv/alpha_hat'}
    # the e-stop, and the controller saying so
    assert [decode('std_msgs/msg/Bool', m).data for m in got['/auv/estop']] == [True]
    diagnostics = [decode('diagnostic_msgs/msg/DiagnosticArray', m)
                   for m in got['/diagnostics']]
    assert any(s.message.startswith('ESTOP') for d in diagnostics for s in d.status)
    # the nodes' parameters, the run's facts, all from the recorder itself
    run = meta['auv_run']
    assert run['clock_mode'] == 'wall' and run['package_version'] == __version__
    assert run['host'] == socket.gethostname()
    params = meta['auv_node_parameters']
    for node in ('controller', 'trajectory'):
        values = json.loads(params[node])
        for name, value in vehicle_run['params'][node].items():
            assert values[name] == pytest.approx(value), (node, name)
    assert '/auv/controller' in meta['auv_node_parameters_fqn']
    assert '/clock' not in got
    # the tools and two independent readers
    own = {t: len(v) for t, v in got.items()}
    assert counts_mcap(bag / f'{bag.name}_0.mcap') == own
    assert counts_rosbags(bag) == own
    assert bag_cli(['info', str(bag)]) == 0
    summary_path = bag.parent / 'summary.json'
    assert bag_cli(['analyze', str(bag), '--summary', str(summary_path)]) == 0
    # measured over ACTIVE time: the e-stop is a segment of its own, after every sample
    summary = json.loads(summary_path.read_text())
    assert summary['bag']['topics'] == {'odom': ODOM, 'reference': '/auv/reference',
                                        'cmd_wrench': CMD, 'alpha_hat': '/auv/alpha_hat'}
    states = [s['state'] for s in summary['segments']]
    assert 'ACTIVE' in states and states[-1] == 'ESTOP', summary['segments']
    estop = summary['segments'][-1]
    assert 'e-stop' in estop['reason'] or 'estop' in estop['reason'], estop
    # (odometry lost in the stall leaves its commands without a sample)
    assert summary['samples'] >= 100 and summary['duration_s'] <= estop['start_s']
