"""The recorder as a real process over DDS: no start gate, late and restarted publishers,
QoS matching, loss accounting (what a late recorder missed, lifecycle events included),
metadata, its status on /diagnostics, a file size limit reached mid-run, the
controller's remapped topics and their roles, SIGINT/SIGTERM, SIGKILL + repair.

Each test has its own ROS domain (the domain_id fixture) and localhost-only discovery;
every recorder process is ended by pid in a finally block.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterator

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)   # ament index finds share/<pkg>

import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, Transform, WrenchStamped
from mcap.reader import make_reader
from mcap.records import Message, Metadata
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.duration import Duration as RclDuration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, Float64MultiArray, String, UInt64
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from auv_bag import BagError, BagReader, __version__, decode, qos_profile_map, repair, type_hash
from auv_bag.cli import main as cli_main
from auv_common import testing
from auv_common.ros import qos, topics
from auv_common.testing import SpunNode

pytestmark = pytest.mark.dds      # every test here starts a recorder process

PACKAGE_ROOT = Path(__file__).resolve().parents[1]      # .../auv_bag
NS = '/auv'
N = 100
RUN_META = {'run': {'scenario': 'test', 'seed': '3'}, 'plant': {'dt': '0.001'}}
PROFILES = {topics.ODOM: qos.STATE, topics.CMD_WRENCH: qos.COMMAND,
            topics.REFERENCE: qos.REFERENCE, topics.REFERENCE_POSE: qos.REFERENCE,
            topics.ALPHA_HAT: qos.ESTIMATE, topics.CLOCK: qos.CLOCK}
CLASSES = {topics.ODOM: Odometry, topics.CMD_WRENCH: WrenchStamped,
           topics.REFERENCE: MultiDOFJointTrajectory, topics.REFERENCE_POSE: PoseStamped,
           topics.ALPHA_HAT: Float64MultiArray, topics.CLOCK: Clock}


def make_message(topic: str, i: int) -> Any:
    """A message whose content identifies ``i``; value() reads it back."""
    m = CLASSES[topic]()
    f = float(i)
    if topic == topics.ODOM:
        m.header.stamp = Time(sec=i, nanosec=1)
        m.pose.pose.position.x = f
    elif topic == topics.CMD_WRENCH:
        m.header.stamp = Time(sec=i, nanosec=2)
        m.wrench.force.x = f
    elif topic == topics.REFERENCE:
        p = MultiDOFJointTrajectoryPoint()
        p.transforms = [Transform()]
        p.transforms[0].translation.x = f
        m.joint_names, m.points = ['base'], [p]
    elif topic == topics.REFERENCE_POSE:
        m.pose.position.y = f
    elif topic == topics.ALPHA_HAT:
        m.data = [f, -f, 0.5]
    else:
        m.clock = Time(sec=i, nanosec=3)
    return m


VALUE: dict[str, Callable[[Any], Any]] = {
    topics.ODOM: lambda m: (int(m.header.stamp.sec), m.pose.pose.position.x),
    topics.CMD_WRENCH: lambda m: (int(m.header.stamp.sec), m.wrench.force.x),
    topics.REFERENCE: lambda m: (list(m.joint_names), m.points[0].transforms[0].translation.x),
    topics.REFERENCE_POSE: lambda m: m.pose.position.y,
    topics.ALPHA_HAT: lambda m: [float(v) for v in m.data],
    topics.CLOCK: lambda m: (int(m.clock.sec), int(m.clock.nanosec)),
}


def abs_name(topic: str) -> str:
    return topics.resolve(topic, NS)


def rel_name(name: str) -> str | None:
    return next((t for t in topics.TYPES if abs_name(t) == name), None)


def value_of(topic: str, msg: Any) -> Any:
    """VALUE of a loop topic's message; other topics (/parameter_events) only decode."""
    read = VALUE.get(rel_name(topic) or '')
    return read(msg) if read is not None else type(msg).__name__


def expected_values(topic: str, indices: range) -> list[Any]:
    return [VALUE[topic](make_message(topic, i)) for i in indices]


# --- processes and the test's own ROS node --------------------------------------------
def wait_until(predicate: Callable[[], bool], timeout: float, what: str,
               rec: Recorder | None = None) -> None:
    """Poll ``predicate``; fail with the recorder's log on timeout or if it exited."""
    def tail() -> str:
        return rec.output()[-3000:] if rec is not None else ''

    def ready() -> bool:
        if rec is not None and rec.proc.poll() is not None:
            raise AssertionError(f'the recorder exited waiting for {what}\n{tail()}')
        return predicate()
    testing.wait_until(ready, timeout, what, detail=tail)


def run_metadata_param(meta: dict[str, dict[str, str]]) -> str:
    """-p value of run_metadata: JSON text, quoted so ROS's YAML parser keeps a string."""
    return "run_metadata:='" + json.dumps(meta).replace("'", "''") + "'"


# runs the command after it with a file size limit (ulimit -f) of argv[1] bytes
WITH_FILE_SIZE_LIMIT = ('import os, resource, sys; n = int(sys.argv[1]); '
                        'resource.setrlimit(resource.RLIMIT_FSIZE, (n, n)); '
                        'os.execv(sys.argv[2], sys.argv[2:])')


class Recorder:
    """The recorder subprocess; its output goes to a file (no pipe to fill up)."""

    def __init__(self, bag_dir: Path, domain: int, log: Path, *params: str,
                 file_size_limit: int | None = None) -> None:
        env = dict(os.environ)
        env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   PYTHONUNBUFFERED='1',
                   PYTHONPATH=os.pathsep.join(filter(None, [str(PACKAGE_ROOT),
                                                            env.get('PYTHONPATH')])))
        env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
        cmd = [sys.executable, '-m', 'auv_bag.recorder_node', '--ros-args',
               '-p', f'bag_dir:={bag_dir}', '-r', f'__ns:={NS}']
        for p in params:
            cmd += ['-p', p]
        if file_size_limit is not None:
            cmd = [sys.executable, '-c', WITH_FILE_SIZE_LIMIT, str(file_size_limit), *cmd]
        self.log = log
        self._log_file = log.open('wb')
        self.proc = subprocess.Popen(cmd, env=env, stdout=self._log_file,
                                     stderr=subprocess.STDOUT)

    def output(self) -> str:
        return self.log.read_text()

    def signal(self, sig: int) -> None:
        os.kill(self.proc.pid, sig)

    def wait(self, timeout: float = 30.0) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'recorder did not exit in {timeout} s\n'
                                 f'{self.output()[-3000:]}') from None

    def cleanup(self) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)
        self._log_file.close()


class Peer(SpunNode):
    """An rclpy node of the test process on its own context, spun on a thread, playing
    the plant and controller."""

    def __init__(self, domain: int) -> None:
        super().__init__('test_peer', domain, namespace=NS)
        self.pubs: dict[str, Any] = {}
        self.start()

    def publisher(self, topic: str) -> Any:
        self.pubs[topic] = self.node.create_publisher(CLASSES[topic], topic, PROFILES[topic])
        return self.pubs[topic]

    def subscribers(self, topic: str) -> int:
        return self.node.count_subscribers(abs_name(topic))

    def publish_rounds(self, indices: range) -> None:
        for i in indices:
            for topic, pub in self.pubs.items():
                pub.publish(make_message(topic, i))

    def wait_acked(self) -> None:
        for topic, pub in self.pubs.items():
            assert pub.wait_for_all_acked(RclDuration(seconds=10)), topic


@pytest.fixture
def localhost(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture
def session(tmp_path: Path, localhost: None, domain_id: int
            ) -> Iterator[Callable[..., tuple[Recorder, Peer]]]:
    """Starts a recorder and a peer on the test's domain; always ends both."""
    started: list[Any] = []

    def start(*params: str, bag: str = 'run', peer: Peer | None = None,
              file_size_limit: int | None = None) -> tuple[Recorder, Peer]:
        """A recorder, and a peer (``peer``: one started before it)."""
        if peer is None:
            peer = Peer(domain_id)
            started.append(peer)
        rec = Recorder(tmp_path / bag, domain_id, tmp_path / f'{bag}.log', *params,
                       file_size_limit=file_size_limit)
        started.append(rec)
        return rec, peer

    try:
        yield start
    finally:
        for thing in reversed(started):
            if isinstance(thing, Recorder):
                thing.cleanup()
            else:
                thing.close()


def _publish_loop_topics(rec: Recorder, peer: Peer) -> None:
    """The loop topics are subscribed before any publisher exists (a plant waiting for
    the recorder's odom subscription can start); then every publisher is matched."""
    wait_until(lambda: all(peer.subscribers(t) >= 1 for t in topics.TYPES), 30,
               'the recorder subscribing every loop topic before any publisher', rec)
    for topic in topics.TYPES:
        peer.publisher(topic)
    wait_until(lambda: all(p.get_subscription_count() >= 1 for p in peer.pubs.values()), 30,
               'every publisher matched', rec)


# --- checks on the bag ----------------------------------------------------------------
def on_disk(mcap_path: Path) -> tuple[int, dict[str, dict[str, str]]]:
    """What an MCAP file being written holds so far, up to the first record not complete
    yet (mcap's stream reader, CRCs checked): the messages of its complete chunks, and
    its metadata records (the last of each name)."""
    messages, metadata = 0, {}
    if mcap_path.exists():
        with mcap_path.open('rb') as f:
            try:
                for record in StreamReader(f, validate_crcs=True).records:
                    if isinstance(record, Message):
                        messages += 1
                    elif isinstance(record, Metadata):
                        metadata[record.name] = dict(record.metadata)
            except Exception:       # noqa: BLE001 - the record being written: stop there
                pass
    return messages, metadata


def values_by_topic_mcap(mcap_path: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    with mcap_path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append(value_of(channel.topic, decoded))
    return out


def values_by_topic_rosbags(bag: Path) -> dict[str, list[Any]]:
    store = get_typestore(Stores.EMPTY)
    out: dict[str, list[Any]] = {}
    with RosbagsReader(bag) as reader:
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, _stamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out.setdefault(conn.topic, []).append(value_of(conn.topic, msg))
    return out


def values_by_topic_own(bag: Path, sim_time: bool = False) -> dict[str, list[Any]]:
    """Values per topic by the project's reader; the log times checked: the receive time
    (after the send time), or with sim time the recorder's sim clock (the peer's /clock
    stamps are 0..N s: 0 before the first one arrived)."""
    out: dict[str, list[Any]] = {}
    with BagReader(bag) as r:
        for m in r.messages():
            assert m.publish_time_ns > 0
            if sim_time:
                assert 0 <= m.log_time_ns <= N * 10**9
            else:
                assert m.log_time_ns > 0
                assert m.publish_time_ns <= m.log_time_ns + 1_000_000     # sent, then received
            out.setdefault(m.topic, []).append(value_of(m.topic, decode(m.type_name, m.data)))
    return out


LOOP_TOPICS = {abs_name(t) for t in topics.TYPES}


def loop_only(values: dict[str, list[Any]]) -> dict[str, list[Any]]:
    """The loop topics of a bag (the peer's node also publishes /parameter_events, the
    recorder its own status on /diagnostics)."""
    assert set(values) <= LOOP_TOPICS | {'/parameter_events', '/diagnostics'}, sorted(values)
    return {t: v for t, v in values.items() if t in LOOP_TOPICS}


def check_run_metadata(bag: Path, clock_mode: str) -> dict[str, dict[str, str]]:
    """What the caller passed is there unchanged, beside what the recorder adds."""
    with BagReader(bag) as r:
        meta = r.metadata()
    for name, record in RUN_META.items():
        assert meta[name] == record
    run = meta['auv_run']
    assert run['package_version'] == __version__ and run['host'] == socket.gethostname()
    assert run['clock_mode'] == clock_mode
    return meta


def recording_counts(bag: Path) -> dict[str, dict[str, int]]:
    with BagReader(bag) as r:
        record = r.metadata()['auv_recording']
    return {topic: json.loads(text) for topic, text in record.items()}


def check_complete_bag(bag: Path, indices: range, clock_mode: str = 'sim',
                       sim_time: bool = False) -> None:
    """Every published message is in the bag, per topic in order, for all readers."""
    expected = {abs_name(t): expected_values(t, indices) for t in topics.TYPES}
    own = values_by_topic_own(bag, sim_time)
    assert loop_only(own) == expected
    assert loop_only(values_by_topic_mcap(bag / f'{bag.name}_0.mcap')) == expected
    assert loop_only(values_by_topic_rosbags(bag)) == expected
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == sum(len(v) for v in own.values())
    for entry in info['topics_with_message_count']:
        tm = entry['topic_metadata']
        if tm['name'] not in LOOP_TOPICS:
            continue
        assert entry['message_count'] == len(indices)
        assert tm['type_description_hash'] == type_hash(tm['type'])
        profiles = tm['offered_qos_profiles']
        assert len(profiles) == 1                       # the one publisher of the test
        offered = qos_profile_map(PROFILES[rel_name(tm['name'])])
        assert profiles[0]['reliability'] == offered['reliability'] == 'reliable'
        assert profiles[0]['durability'] == offered['durability']   # commands: volatile
    check_run_metadata(bag, clock_mode)
    counts = recording_counts(bag)
    for name in LOOP_TOPICS:
        assert counts[name] == {'received': len(indices), 'written': len(indices), 'lost': 0,
                                'lost_dds': 0, 'lost_sequence': 0, 'lost_before_match': 0,
                                'lost_queue_full': 0, 'lost_write': 0,
                                'several_publishers': False}
    with BagReader(bag) as r:
        chan = r.channel_metadata()
    for entry in info['topics_with_message_count']:
        tm = entry['topic_metadata']
        assert yaml.safe_load(chan[tm['name']]['offered_qos_profiles']) == \
            tm['offered_qos_profiles']


# --- tests ----------------------------------------------------------------------------
# The SIGTERM case also runs with use_sim_time, as the simulation does: nothing may wait
# for /clock (the plant publishes it only once it steps).
@pytest.mark.parametrize('sig, sim_time', [(signal.SIGINT, 'false'), (signal.SIGTERM, 'true')],
                         ids=['SIGINT', 'SIGTERM-sim-time'])
def test_records_everything_and_stops_cleanly(session: Callable[..., tuple[Recorder, Peer]],
                                              tmp_path: Path, sig: int, sim_time: str) -> None:
    rec, peer = session(run_metadata_param(RUN_META), f'use_sim_time:={sim_time}')
    _publish_loop_topics(rec, peer)
    # logged once every subscription is made; the log can reach its reader after them
    wait_until(lambda: 'recorder ready' in rec.output(), 30, 'the ready log line', rec)
    peer.publish_rounds(range(N))
    peer.wait_acked()               # delivered: the recorder takes them before it stops
    rec.signal(sig)
    assert rec.wait() == 0, rec.output()[-3000:]
    check_complete_bag(tmp_path / 'run', range(N), sim_time=sim_time == 'true')
    with BagReader(tmp_path / 'run') as r:
        assert r.metadata()['auv_run']['log_time'] == ('sim' if sim_time == 'true'
                                                       else 'receive')


def test_sigkill_then_repair(session: Callable[..., tuple[Recorder, Peer]],
                             tmp_path: Path) -> None:
    rec, peer = session(run_metadata_param(RUN_META))
    _publish_loop_topics(rec, peer)
    peer.publish_rounds(range(N))
    peer.wait_acked()
    mcap = tmp_path / 'run' / 'run_0.mcap'

    def flushed() -> bool:                  # the messages, and the run with its /clock
        messages, metadata = on_disk(mcap)
        return (messages >= N * len(topics.TYPES)
                and metadata.get('auv_run', {}).get('clock_mode') == 'sim')
    wait_until(flushed, 30, 'the recorder to flush them to disk', rec)
    peer.publish_rounds(range(N, N + 20))   # mid-stream when the kill comes
    rec.signal(signal.SIGKILL)
    assert rec.wait() == -signal.SIGKILL
    bag = tmp_path / 'run'
    assert not (bag / 'metadata.yaml').exists()
    with pytest.raises(BagError, match='repair'):
        BagReader(bag)
    assert cli_main(['info', str(bag)]) == 2

    report = repair(bag)
    assert report.was_truncated and report.backup_path is not None
    # the caller's records, auv_run, and perhaps the peer's parameters
    assert report.backup_path.exists() and report.metadata_records >= len(RUN_META) + 1
    for reader in (values_by_topic_own, values_by_topic_rosbags):
        got = reader(bag)
        for topic in topics.TYPES:
            values = got[abs_name(topic)]
            # every flushed message is back, in order; the rest are a prefix of the tail
            assert values[:N] == expected_values(topic, range(N))
            assert values[N:] == expected_values(topic, range(N, N + len(values) - N))
    assert values_by_topic_mcap(bag / 'run_0.mcap') == values_by_topic_own(bag)
    check_run_metadata(bag, 'sim')


def test_refuses_bad_bag_dir(session: Callable[..., tuple[Recorder, Peer]],
                             tmp_path: Path) -> None:
    used = tmp_path / 'used'
    used.mkdir()
    (used / 'precious.txt').write_text('keep me')
    rec, _peer = session(bag='used')
    assert rec.wait() == 2
    assert 'not empty' in rec.output()
    assert sorted(p.name for p in used.iterdir()) == ['precious.txt']
    rec2, _ = session('run_metadata:=not-json', bag='other')
    assert rec2.wait() == 2
    assert 'run_metadata' in rec2.output()
    assert not (tmp_path / 'other').exists()


def test_named_topics_only(session: Callable[..., tuple[Recorder, Peer]],
                           tmp_path: Path) -> None:
    rec, peer = session('topics:=[cmd_wrench, /clock]')
    wait_until(lambda: 'recorder ready' in rec.output(), 30, 'the ready log line', rec)
    for topic in topics.TYPES:
        peer.publisher(topic)
    wait_until(lambda: peer.subscribers(topics.CMD_WRENCH) >= 1 and
               peer.subscribers(topics.CLOCK) >= 1, 30, 'recorder subscriptions', rec)
    peer.publish_rounds(range(10))
    peer.wait_acked()
    assert peer.subscribers(topics.ODOM) == 0
    rec.signal(signal.SIGINT)
    assert rec.wait() == 0
    with BagReader(tmp_path / 'run') as r:
        assert {k: v.count for k, v in r.topics().items()} == {'/auv/cmd_wrench': 10,
                                                                '/clock': 10}


def test_late_restarted_latched_and_best_effort_publishers(
        session: Callable[..., tuple[Recorder, Peer]], tmp_path: Path, domain_id: int) -> None:
    """Topics appear after the start, one publisher restarts, the e-stop is latched before
    the recorder has subscribed it, one topic is best effort: all are recorded; topics
    outside the namespace or hidden are not."""
    rec, peer = session()
    wait_until(lambda: 'recorder ready' in rec.output(), 30, 'the ready log line', rec)
    node = peer.node                    # after the start: nothing was there before
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    estop = node.create_publisher(Bool, topics.ESTOP, latched)
    estop.publish(Bool(data=True))      # before any subscriber: only a latched reader gets it
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    status = node.create_publisher(String, 'status', best_effort)
    diagnostics = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
    elsewhere = node.create_publisher(String, '/elsewhere/chatter', 10)
    hidden = node.create_publisher(String, '_hidden', 10)
    sensor = node.create_publisher(String, 'sensor', 10)
    wait_until(lambda: all(p.get_subscription_count() >= 1
                           for p in (estop, status, diagnostics, sensor)), 30,
               'the recorder subscribing the new topics', rec)
    for i in range(20):
        for pub in (status, sensor, elsewhere, hidden):
            pub.publish(String(data=f'first {i}'))
    diagnostics.publish(DiagnosticArray())
    for pub in (sensor, diagnostics):
        assert pub.wait_for_all_acked(RclDuration(seconds=10))
    node.destroy_publisher(sensor)          # the driver restarts: a new process
    restarted = Peer(domain_id)
    try:
        sensor = restarted.node.create_publisher(String, 'sensor', 10)
        wait_until(lambda: sensor.get_subscription_count() >= 1, 30,
                   'the recorder matching the restarted publisher', rec)
        for i in range(20):
            sensor.publish(String(data=f'second {i}'))
        assert sensor.wait_for_all_acked(RclDuration(seconds=10))
    finally:
        restarted.close()
    rec.signal(signal.SIGINT)
    assert rec.wait() == 0, rec.output()[-3000:]
    assert 'recording /auv/estop [std_msgs/msg/Bool] (reliable, transient local)' in \
        rec.output()

    bag = tmp_path / 'run'
    with BagReader(bag) as r:
        recorded = r.topics()
        got: dict[str, list[Any]] = {}
        for m in r.messages():
            got.setdefault(m.topic, []).append(decode(m.type_name, m.data))
    assert '/elsewhere/chatter' not in recorded and '/auv/_hidden' not in recorded
    assert [m.data for m in got['/auv/estop']] == [True]
    # the peer's status, beside the recorder's own every second
    assert [len(d.status) for d in got['/diagnostics']
            if not any(st.name.endswith(': recording') for st in d.status)] == [0]
    assert [m.data for m in got['/auv/sensor']] == (
        [f'first {i}' for i in range(20)] + [f'second {i}' for i in range(20)])
    status_values = [m.data for m in got['/auv/status']]
    assert status_values and set(status_values) <= {f'first {i}' for i in range(20)}
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    offered = {e['topic_metadata']['name']: e['topic_metadata']['offered_qos_profiles']
               for e in info['topics_with_message_count']}
    assert [p['reliability'] for p in offered['/auv/status']] == ['best_effort']
    assert [p['durability'] for p in offered['/auv/estop']] == ['transient_local']
    assert {t: len(v) for t, v in values_by_topic_rosbags(bag).items()} == {
        t: i.count for t, i in recorded.items() if i.count}


def test_stalled_recorder_loses_nothing_publishers_hold_and_counts_the_rest(
        session: Callable[..., tuple[Recorder, Peer]], tmp_path: Path) -> None:
    """SIGSTOP, a burst, SIGCONT: a topic whose publisher keeps the project's history is
    complete; one whose publisher keeps 10 loses messages, and every one is counted."""
    rec, peer = session('topics:=[odom, cmd_wrench]')
    wait_until(lambda: peer.subscribers(topics.ODOM) >= 1 and
               peer.subscribers(topics.CMD_WRENCH) >= 1, 30, 'recorder subscriptions', rec)
    odom = peer.publisher(topics.ODOM)                    # the project's history
    shallow = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    cmd = peer.node.create_publisher(WrenchStamped, topics.CMD_WRENCH, shallow)
    wait_until(lambda: odom.get_subscription_count() >= 1 and cmd.get_subscription_count() >= 1,
               30, 'publishers matched', rec)
    burst = min(qos.STATE.depth, 1000)
    # one message first: a gap is seen against the last sequence number received (what a
    # publisher sent before the recorder's first sample from it is not counted)
    odom.publish(make_message(topics.ODOM, 0))
    cmd.publish(make_message(topics.CMD_WRENCH, 0))
    for pub in (odom, cmd):
        assert pub.wait_for_all_acked(RclDuration(seconds=20))
    rec.signal(signal.SIGSTOP)
    try:
        for i in range(1, burst):
            odom.publish(make_message(topics.ODOM, i))
            cmd.publish(make_message(topics.CMD_WRENCH, i))
    finally:
        rec.signal(signal.SIGCONT)
    for pub in (odom, cmd):
        assert pub.wait_for_all_acked(RclDuration(seconds=20))
    rec.signal(signal.SIGINT)
    assert rec.wait() == 0, rec.output()[-3000:]
    bag = tmp_path / 'run'
    got = values_by_topic_own(bag)
    assert got[abs_name(topics.ODOM)] == expected_values(topics.ODOM, range(burst))
    counts = recording_counts(bag)
    assert counts[abs_name(topics.ODOM)]['lost'] == 0
    commands = got.get(abs_name(topics.CMD_WRENCH), [])
    cmd_counts = counts[abs_name(topics.CMD_WRENCH)]
    assert cmd_counts['written'] == len(commands)
    assert len(commands) + cmd_counts['lost'] == burst       # nothing lost unsaid
    if cmd_counts['lost']:
        assert 'lost' in rec.output()


def test_parameter_services_answer_while_recording(
        session: Callable[..., tuple[Recorder, Peer]], tmp_path: Path) -> None:
    # no executor spins the recorder: its wait loop serves ros2 param get/set itself
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter, parameter_value_to_python
    rec, peer = session(run_metadata_param(RUN_META), 'rescan_period:=0.5')
    _publish_loop_topics(rec, peer)
    get = peer.node.create_client(GetParameters, f'{NS}/recorder/get_parameters')
    put = peer.node.create_client(SetParameters, f'{NS}/recorder/set_parameters')
    assert get.wait_for_service(timeout_sec=30) and put.wait_for_service(timeout_sec=30)

    def call(client: Any, request: Any) -> Any:
        return peer.call(client, request, timeout=30)

    answer = call(get, GetParameters.Request(names=['bag_dir', 'rescan_period']))
    values = [parameter_value_to_python(v) for v in answer.values]
    assert values == [str(tmp_path / 'run'), 0.5]
    refused = call(put, SetParameters.Request(
        parameters=[Parameter('rescan_period', value=-1.0).to_parameter_msg()]))
    assert not refused.results[0].successful and refused.results[0].reason
    peer.publish_rounds(range(N))            # still recording while it answers
    peer.wait_acked()
    rec.signal(signal.SIGINT)
    assert rec.wait() == 0, rec.output()[-3000:]
    check_complete_bag(tmp_path / 'run', range(N))


# --- what a late recorder missed --------------------------------------------------------
def test_a_late_recorder_counts_what_was_sent_before_it_matched(
        session: Callable[..., tuple[Recorder, Peer]], tmp_path: Path, domain_id: int) -> None:
    """A volatile publisher and a lifecycle node's transition events, sent before the
    recorder matched them, are counted lost from the first sample's sequence number."""
    from rclpy.lifecycle import LifecycleNode
    peer = Peer(domain_id)
    worker = LifecycleNode('worker', namespace=NS, context=peer.ctx)
    try:
        late = peer.node.create_publisher(String, 'late', 10)
        for i in range(30):
            late.publish(String(data=f'before {i}'))        # nobody listens yet
        worker.trigger_configure()                           # two transition events
        rec, _ = session(peer=peer)
        events = f'{NS}/worker/transition_event'
        wait_until(lambda: peer.node.count_subscribers(f'{NS}/late') >= 1 and
                   peer.node.count_subscribers(events) >= 1 and
                   late.get_subscription_count() >= 1, 30,
                   'the recorder subscribing the late topics', rec)
        for i in range(20):
            late.publish(String(data=f'after {i}'))
        worker.trigger_activate()                            # two more
        assert late.wait_for_all_acked(RclDuration(seconds=10))
        wait_until(lambda: 'never reached the recorder' in rec.output(), 30,
                   'the recorder saying what it missed', rec)
        rec.signal(signal.SIGINT)
        assert rec.wait() == 0, rec.output()[-3000:]
    finally:
        worker.destroy_node()
        peer.close()
    counts = recording_counts(tmp_path / 'run')
    assert counts[f'{NS}/late']['received'] == 20
    assert counts[f'{NS}/late']['lost_before_match'] == 30 == counts[f'{NS}/late']['lost']
    assert counts[events]['received'] == 2
    assert counts[events]['lost_before_match'] == 2 == counts[events]['lost']
    with BagReader(tmp_path / 'run') as r:
        assert [decode(m.type_name, m.data).data for m in r.messages([f'{NS}/late'])] == [
            f'after {i}' for i in range(20)]
    assert cli_main(['info', str(tmp_path / 'run')]) == 0


# --- a file that cannot grow ------------------------------------------------------------
LIMIT = 2 * 2**20


def test_a_file_size_limit_stops_the_recorder_with_an_error_on_diagnostics(
        session: Callable[..., tuple[Recorder, Peer]], tmp_path: Path, domain_id: int,
        capsys: pytest.CaptureFixture[str]) -> None:
    """ulimit -f reached mid-run: ERROR with the reason on /diagnostics before the
    recorder exits 1; the bag is complete and readable and says what was not written,
    and over which span of log time."""
    from std_msgs.msg import UInt8MultiArray
    watcher = SpunNode('watcher', domain_id)
    statuses = watcher.capture(DiagnosticArray, topics.DIAGNOSTICS, 10)
    watcher.start()
    try:
        rec, peer = session('topics:=[payload]', file_size_limit=LIMIT)
        payload = peer.node.create_publisher(UInt8MultiArray, 'payload', 100)
        wait_until(lambda: payload.get_subscription_count() >= 1, 30, 'the recorder', rec)

        def recorder_statuses() -> list[Any]:
            return [st for d in statuses.messages for st in d.status
                    if st.name == f'{NS}/recorder: recording']
        wait_until(lambda: recorder_statuses(), 30, 'an OK status', rec)
        assert recorder_statuses()[0].level == DiagnosticStatus.OK
        sent = 0
        data = os.urandom(8000)                               # does not compress
        while rec.proc.poll() is None and sent < 2000:
            payload.publish(UInt8MultiArray(data=data[sent % 7:] + data[:sent % 7]))
            sent += 1
            time.sleep(0.002)       # a 500 Hz source (the rate, not a wait): no queue fills
        assert rec.wait() == 1, rec.output()[-3000:]
        errors = [st for st in recorder_statuses() if st.level == DiagnosticStatus.ERROR]
    finally:
        watcher.close()
    assert errors, [st.message for st in recorder_statuses()]
    values = {kv.key: kv.value for kv in errors[0].values}
    assert 'file size limit' in errors[0].message and 'file size limit' in values['reason']
    assert 'queue full' not in rec.output()
    bag = tmp_path / 'run'
    assert (bag / 'run_0.mcap').stat().st_size <= LIMIT
    with BagReader(bag) as r:
        assert r.verify() == []                  # complete, every chunk reads
        recorded = r.topics()[f'{NS}/payload'].count
        meta = r.metadata()
    counts = {t: json.loads(v) for t, v in meta['auv_recording'].items()}[f'{NS}/payload']
    assert counts['written'] == recorded > 0
    assert counts['lost_write'] == counts['received'] - recorded > 0
    failure = meta['auv_recording_failure']
    assert 'file size limit' in failure['reason'] and float(failure['lost_span_s']) > 0
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert json.loads(info['custom_data']['auv_recording'])[f'{NS}/payload'] == \
        meta['auv_recording'][f'{NS}/payload']
    assert cli_main(['info', str(bag)]) == 0
    assert 'writing stopped: stopped writing run_0.mcap: the file size limit' in \
        capsys.readouterr().out


# --- the controller's topics, remapped ------------------------------------------------------
def test_the_controllers_remapped_topics_are_recorded_with_their_roles(
        session: Callable[..., tuple[Recorder, Peer]], tmp_path: Path, domain_id: int) -> None:
    """A controller whose odometry and command are remapped outside the namespace (a
    MAVROS-style driver): the recorder asks the graph, records them, names their roles."""
    rec, peer = session()
    controller = rclpy.create_node('controller', namespace=NS, context=peer.ctx)
    driver = rclpy.create_node('driver', context=peer.ctx)
    try:
        controller.create_subscription(Odometry, '/mavros/local_position/odom',
                                       lambda _m: None, 10)
        controller.create_subscription(MultiDOFJointTrajectory, 'reference', lambda _m: None,
                                       10)
        command = controller.create_publisher(WrenchStamped, '/bluerov/wrench', 10)
        controller.create_publisher(Float64MultiArray, 'alpha_hat', 10)
        odom = driver.create_publisher(Odometry, '/mavros/local_position/odom', 10)
        wait_until(lambda: odom.get_subscription_count() >= 2 and
                   command.get_subscription_count() >= 1, 30,
                   'the recorder subscribing the remapped topics', rec)
        for i in range(10):
            odom.publish(make_message(topics.ODOM, i))
            command.publish(make_message(topics.CMD_WRENCH, i))
        for pub in (odom, command):
            assert pub.wait_for_all_acked(RclDuration(seconds=10))
        rec.signal(signal.SIGINT)
        assert rec.wait() == 0, rec.output()[-3000:]
    finally:
        controller.destroy_node()
        driver.destroy_node()
    with BagReader(tmp_path / 'run') as r:
        recorded = {t: i.count for t, i in r.topics().items()}
        roles = r.metadata()['auv_topic_roles']
    assert recorded['/mavros/local_position/odom'] == 10 == recorded['/bluerov/wrench']
    assert roles == {'controller': f'{NS}/controller', 'odometry': '/mavros/local_position/odom',
                     'reference': f'{NS}/reference', 'command': '/bluerov/wrench',
                     'estimate': f'{NS}/alpha_hat'}


def test_the_odometry_taken_is_reported_for_a_lockstep_plant(
        session: Callable[..., tuple[Recorder, Peer]], tmp_path: Path, domain_id: int) -> None:
    """recorder/progress: the sequence number of the newest odometry sample taken, at
    least once every RECORDER_PROGRESS_EVERY samples; the report is not recorded."""
    watcher = SpunNode('watcher', domain_id)
    reports = testing.Capture()     # every report kept here: the writer keeps the newest
    progress = watcher.node.create_subscription(
        UInt64, abs_name(topics.RECORDER_PROGRESS), reports.add,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    watcher.start()
    try:
        rec, peer = session()
        _publish_loop_topics(rec, peer)
        wait_until(lambda: progress.get_publisher_count() >= 1, 30,
                   'the progress publisher', rec)
        every = topics.RECORDER_PROGRESS_EVERY
        # the reader side matching says nothing of the recorder's writer, and a report
        # sent before that matched is lost (volatile): samples a report's worth at a time
        # until one arrives, then the rule over the samples after
        sent = 0
        while not reports.messages:
            assert sent < 40 * every, 'no progress report'
            peer.publish_rounds(range(sent, sent + every))
            sent += every
            try:
                wait_until(lambda: reports.messages, 1.0, 'a progress report', rec)
            except AssertionError:
                if rec.proc.poll() is not None:
                    raise
        start, n = sent, 4 * every + 7      # the last sample taken: sequence number sent
        reports.clear()
        peer.publish_rounds(range(start, start + n))
        wait_until(lambda: any(m.data == start + 4 * every for m in reports.messages), 30,
                   f'the report of sample {start + 4 * every}', rec)
        rec.signal(signal.SIGINT)
        assert rec.wait() == 0, rec.output()[-3000:]
        seen = [m.data for m in reports.messages]
        assert seen == sorted(seen) and seen[-1] <= start + n
        assert all(b - a <= every for a, b in zip([start, *seen], seen)), seen
        assert watcher.errors == []
        assert abs_name(topics.RECORDER_PROGRESS) not in values_by_topic_own(tmp_path / 'run')
    finally:
        watcher.close()
