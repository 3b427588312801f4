"""auv-bag play on hand-made bags, and bad input to every tool (analyze and
rerun-controller on the bag of a real run: test/test_bag_tools_on_a_run.py).

Playback goes over DDS to a subscriber in this process, on the test's own ROS domain (the
domain_id fixture) with localhost-only discovery; every process started is ended by pid.
"""
from __future__ import annotations

import io
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any, Iterator

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)   # ament index finds share/<pkg>
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from mcap.writer import Writer as McapWriter
from nav_msgs.msg import Odometry
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from auv_bag import BagWriter, qos_profile_map
from auv_bag.cli import Progress
from auv_bag.cli import main as cli_main
from auv_common.core.timebase import stamp_to_ns
from auv_common.ros import qos
from auv_common.testing import SpunNode, wait_until

PACKAGE_ROOT = Path(__file__).resolve().parents[1]          # .../auv_bag
TOOLS = ('analyze', 'play', 'rerun-controller')


# --- bags ---------------------------------------------------------------------------------
def _profile() -> list[dict[str, Any]]:
    return [qos_profile_map(qos.LOOP)]


def _odom(i: int) -> Odometry:
    m = Odometry()
    m.header.stamp = Time(sec=i // 10, nanosec=(i % 10) * 100_000_000)
    m.pose.pose.position.x = float(i)
    m.pose.pose.orientation.w = 1.0
    return m


PLAY_N = 30
PLAY_SPACING_NS = 100_000_000          # recorded: one round of messages every 100 ms
PLAY_T0_NS = 1_700_000_000_000_000_000


def write_play_bag(bag: Path) -> dict[str, list[bytes]]:
    """A bag of 3 project topics and one foreign one, PLAY_N rounds 100 ms apart."""
    data: dict[str, list[bytes]] = {'/auv/odom': [], '/auv/cmd_wrench': [], '/clock': [],
                                    '/chatter': []}
    with BagWriter(bag) as w:
        ids = {'/auv/odom': w.add_topic('/auv/odom', 'nav_msgs/msg/Odometry', _profile()),
               '/auv/cmd_wrench': w.add_topic('/auv/cmd_wrench',
                                              'geometry_msgs/msg/WrenchStamped', _profile()),
               '/clock': w.add_topic('/clock', 'rosgraph_msgs/msg/Clock', _profile()),
               '/chatter': w.add_topic('/chatter', 'std_msgs/msg/String', _profile())}
        for i in range(PLAY_N):
            t = PLAY_T0_NS + i * PLAY_SPACING_NS
            wrench = WrenchStamped()
            wrench.header.stamp = _odom(i).header.stamp
            wrench.wrench.force.y = -float(i)
            msgs = {'/clock': Clock(clock=_odom(i).header.stamp), '/auv/odom': _odom(i),
                    '/auv/cmd_wrench': wrench, '/chatter': String(data=f'hello {i}')}
            for k, (topic, msg) in enumerate(msgs.items()):
                raw = serialize_message(msg)
                data[topic].append(raw)
                w.write(ids[topic], raw, t + k * 1000, t + k * 1000)
    return data


def write_foreign_bag(bag: Path) -> None:
    """A valid rosbag2 bag with none of the project's topics."""
    with BagWriter(bag) as w:
        cid = w.add_topic('/chatter', 'std_msgs/msg/String', _profile())
        for i in range(5):
            w.write(cid, serialize_message(String(data=str(i))), 10 + i, 10 + i)


def write_non_ros_mcap(path: Path) -> None:
    """An MCAP file, but not a ROS 2 one (profile '', JSON messages)."""
    with path.open('wb') as f:
        w = McapWriter(f)
        w.start(profile='', library='test')
        sid = w.register_schema('x', 'jsonschema', b'{}')
        cid = w.register_channel('/x', 'json', sid)
        w.add_message(cid, 1, b'{}', 1)
        w.finish()


# --- play --------------------------------------------------------------------------------
class Listener(SpunNode):
    """Raw subscriptions in this process (own context, spun on a thread): the bytes of
    every message on ``names`` with its receive time (s)."""

    def __init__(self, domain: int, names: dict[str, type]) -> None:
        super().__init__('play_listener', domain, namespace='/')
        profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE)
        self._captures = {name: self.capture(cls, name, profile, raw=True)
                          for name, cls in names.items()}
        self.start()

    @property
    def got(self) -> dict[str, list[tuple[float, bytes]]]:
        return {name: [(received, raw) for raw, _, received in c.timed]
                for name, c in self._captures.items()}

    def wait_for(self, done: Any, what: str) -> None:
        """Until ``done()`` (play acknowledges every message before it exits: once it has,
        what it sent is here or on its way to the callbacks)."""
        wait_until(done, 60, what)


PLAY_TYPES = {'/auv/odom': Odometry, '/auv/cmd_wrench': WrenchStamped, '/clock': Clock,
              '/chatter': String}


def same_cdr(received: bytes, sent: bytes) -> bool:
    """The same CDR bytes, but for the up to 3 zero bytes DDS pads a payload with."""
    pad = received[len(sent):]
    return received[:len(sent)] == sent and len(pad) < 4 and not any(pad)


def start_play(bag: Path, log: Path, domain: int, *args: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1',
               PYTHONPATH=os.pathsep.join(filter(None, [str(PACKAGE_ROOT),
                                                        os.environ.get('PYTHONPATH')])))
    with log.open('w') as out:      # the child keeps its own copy of the descriptor
        return subprocess.Popen([sys.executable, '-m', 'auv_bag.cli',
                                 'play', str(bag), '--wait-for-subscribers', '1', *args],
                                env=env, stdout=out, stderr=subprocess.STDOUT)


@pytest.fixture
def listener(localhost: None, domain_id: int) -> Iterator[Listener]:
    ls = Listener(domain_id, PLAY_TYPES)
    try:
        yield ls
    finally:
        ls.close()


@pytest.fixture
def localhost(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture
def processes() -> Iterator[list[subprocess.Popen]]:
    started: list[subprocess.Popen] = []
    try:
        yield started
    finally:
        for p in started:
            if p.poll() is None:
                os.kill(p.pid, signal.SIGKILL)
            p.wait(timeout=10)


@pytest.mark.dds
def test_play_republishes_every_message_with_its_timing(
        tmp_path: Path, listener: Listener, processes: list[subprocess.Popen],
        domain_id: int) -> None:
    recorded = write_play_bag(tmp_path / 'bag')
    log = tmp_path / 'play.log'
    proc = start_play(tmp_path / 'bag', log, domain_id, '--rate', '10')
    processes.append(proc)
    assert proc.wait(timeout=60) == 0, log.read_text()
    total = sum(len(v) for v in recorded.values())
    listener.wait_for(lambda: sum(len(v) for v in listener.got.values()) >= total,
                      'every message played')
    for topic, raws in recorded.items():             # every message, in order, byte for byte
        got = [raw for _, raw in listener.got[topic]]
        assert len(got) == len(raws), topic
        assert all(same_cdr(a, b) for a, b in zip(got, raws)), topic
    assert 'played 120 messages on 4 topics' in log.read_text()
    # recorded span 2.9 s; at --rate 10 about 0.29 s (machines are noisy: a factor of 3)
    times = [t for t, _ in listener.got['/auv/odom']]
    expected = (PLAY_N - 1) * PLAY_SPACING_NS / 1e9 / 10
    assert expected / 3 <= times[-1] - times[0] <= expected * 3, times[-1] - times[0]


@pytest.mark.dds
def test_play_selected_topics_with_a_clock_from_the_log_times(
        tmp_path: Path, listener: Listener, processes: list[subprocess.Popen],
        domain_id: int) -> None:
    write_play_bag(tmp_path / 'bag')
    log = tmp_path / 'play.log'
    proc = start_play(tmp_path / 'bag', log, domain_id, '--rate', '20', '--topics',
                      '/auv/odom', '--clock', 'log-time')
    processes.append(proc)
    assert proc.wait(timeout=60) == 0, log.read_text()
    listener.wait_for(lambda: len(listener.got['/auv/odom']) >= PLAY_N and
                      len(listener.got['/clock']) >= PLAY_N, 'the odometry and the clock')
    assert len(listener.got['/auv/odom']) == PLAY_N
    assert listener.got['/auv/cmd_wrench'] == [] and listener.got['/chatter'] == []
    clocks = [stamp_to_ns(deserialize_message(raw, Clock).clock)
              for _, raw in listener.got['/clock']]
    # odom is the 2nd message of each round: logged 1 us after the round's start
    assert clocks == [PLAY_T0_NS + i * PLAY_SPACING_NS + 1000 for i in range(PLAY_N)]


@pytest.mark.dds
def test_play_loop_repeats_until_sigint(tmp_path: Path, listener: Listener,
                                        processes: list[subprocess.Popen],
                                        domain_id: int) -> None:
    write_play_bag(tmp_path / 'bag')
    log = tmp_path / 'play.log'
    proc = start_play(tmp_path / 'bag', log, domain_id, '--rate', '20', '--loop', '--topics',
                      '/auv/cmd_wrench')
    processes.append(proc)
    listener.wait_for(lambda: len(listener.got['/auv/cmd_wrench']) > 2 * PLAY_N or
                      proc.poll() is not None, 'two rounds of the loop')
    assert proc.poll() is None, log.read_text()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 0, log.read_text()
    assert 'stopped by SIGINT' in log.read_text()
    values = [deserialize_message(raw, WrenchStamped).wrench.force.y
              for _, raw in listener.got['/auv/cmd_wrench']]
    assert values[:2 * PLAY_N] == [-float(i % PLAY_N) for i in range(2 * PLAY_N)]


# --- bad input, every tool ---------------------------------------------------------------
@pytest.fixture(scope='module')
def bad_inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Inputs every tool must refuse with one line and exit status 2."""
    root = tmp_path_factory.mktemp('bad')
    good = root / 'good'
    write_play_bag(good)
    text = root / 'notes.txt'
    text.write_text('not a bag\n')
    cut = root / 'cut'
    shutil.copytree(good, cut)
    mcap = cut / 'good_0.mcap'
    mcap.write_bytes(mcap.read_bytes()[:mcap.stat().st_size // 2])
    lone_cut = root / 'lone_cut.mcap'
    shutil.copy(mcap, lone_cut)
    foreign = root / 'foreign'
    write_foreign_bag(foreign)
    non_ros = root / 'json.mcap'
    write_non_ros_mcap(non_ros)
    no_meta = root / 'no_meta'
    no_meta.mkdir()
    shutil.copy(good / 'good_0.mcap', no_meta / 'no_meta_0.mcap')
    return {'missing': root / 'does-not-exist', 'text file': text, 'truncated bag': cut,
            'truncated .mcap': lone_cut, 'no project topics': foreign,
            'non-ROS MCAP': non_ros, 'no metadata.yaml': no_meta, 'not a bag dir': root,
            'good': good}


BAD_CASES = ['missing', 'text file', 'truncated bag', 'truncated .mcap', 'no project topics',
             'non-ROS MCAP', 'no metadata.yaml', 'not a bag dir']
EXPECTED = {'missing': 'no such bag', 'text file': 'not an MCAP file',
            'truncated bag': 'truncated', 'truncated .mcap': 'truncated',
            'no project topics': 'topic', 'non-ROS MCAP': 'not a ROS 2 bag',
            'no metadata.yaml': 'repair', 'not a bag dir': 'no metadata.yaml'}


@pytest.mark.parametrize('tool', TOOLS)
@pytest.mark.parametrize('case', BAD_CASES)
def test_every_tool_refuses_bad_input_in_one_line(bad_inputs: dict[str, Path], tool: str,
                                                  case: str,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main([tool, str(bad_inputs[case]), '--quiet']) == 2
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'auv-bag {tool}: error: '), err
    assert EXPECTED[case] in lines[0], lines[0]
    assert 'Traceback' not in out + err


@pytest.mark.parametrize('args, reason', [
    (['--rate', '0'], '--rate must be a positive number'),
    (['--rate', 'nan'], '--rate must be a positive number'),
    (['--topics', '/auv/nothing'], '/auv/nothing not in the bag'),
    (['--topics', '/clock', '--clock', 'none'], 'nothing to play'),
])
def test_play_refuses_bad_options(bad_inputs: dict[str, Path], args: list[str], reason: str,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    good = bad_inputs['good']
    assert cli_main(['play', str(good), *args, '--quiet']) == 2
    err = capsys.readouterr().err
    assert reason in err and len(err.strip().splitlines()) == 1, err


def test_analyze_and_rerun_refuse_a_bag_without_a_run(bad_inputs: dict[str, Path],
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    """The play bag has odom and commands but no reference or estimates: not a run."""
    good = bad_inputs['good']
    assert cli_main(['analyze', str(good), '--quiet']) == 2
    assert 'not a run of this project: no reference, alpha_hat topic' in \
        capsys.readouterr().err
    assert cli_main(['rerun-controller', str(good), '--quiet']) == 2
    assert 'no reference topic' in capsys.readouterr().err


def test_play_of_a_foreign_bag_needs_its_topics_named(bad_inputs: dict[str, Path],
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    assert cli_main(['play', str(bad_inputs['no project topics']), '--quiet']) == 2
    assert 'name the topics to play with --topics' in capsys.readouterr().err


# --- progress --------------------------------------------------------------------------------
def test_progress_every_ten_percent_and_quiet() -> None:
    out = io.StringIO()
    p = Progress('auv-bag analyze', stream=out, min_total=100)
    for i in range(1, 1001):
        p.update(i, 1000)
    p.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == 'auv-bag analyze: 0% (1/1000 messages)'
    assert lines[-1] == 'auv-bag analyze: 100% (1000/1000 messages)'
    assert len(lines) == 11
    quiet, small = io.StringIO(), io.StringIO()
    for stream, kwargs in ((quiet, {'quiet': True}), (small, {})):
        q = Progress('x', stream=stream, min_total=100, **kwargs)
        for i in range(1, 51):
            q.update(i, 50 if stream is small else 1000)
    assert quiet.getvalue() == '' and small.getvalue() == ''
