"""Bag library without DDS: write with BagWriter, read back with mcap and rosbags, repair.

Two independent readers (mcap + mcap-ros2-support, and rosbags, which also re-derives
the RIHS01 hashes from the stored definitions) check that the bag is what rosbag2
writes; the repair tests cut files as a SIGKILL would.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path
from typing import Any, Callable

os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)   # ament index finds share/<pkg>

import pytest
import yaml
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader as RosbagsReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from auv_bag import (
    BagError,
    BagReader,
    BagWriteError,
    BagWriter,
    decode,
    qos_profile_map,
    repair,
    type_hash,
)
from auv_bag.cli import main as cli_main
from auv_common.ros import qos, topics

NS = 'auv'
TOP_KEYS = ['version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
            'topics_with_message_count', 'compression_format', 'compression_mode',
            'relative_file_paths', 'files', 'custom_data', 'ros_distro']
TOPIC_KEYS = ['name', 'type', 'serialization_format', 'offered_qos_profiles',
              'type_description_hash']
QOS_KEYS = ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions']
RUN_META = {'controller': {'gains': '[1.0, 2.0]', 'law': 'paper'},
            'run': {'seed': '7', 'note': 'line one\nline two'}}


def _stamp(i: int) -> Time:
    return Time(sec=1000 + i, nanosec=(i * 1_000_003) % 1_000_000_000)


def make_message(topic: str, i: int) -> Any:
    """A message of ``topic`` whose fields all depend on ``i`` (so mix-ups show)."""
    f = float(i)
    if topic == topics.ODOM:
        m = Odometry()
        m.header.stamp, m.header.frame_id, m.child_frame_id = _stamp(i), 'odom_ned', 'base'
        m.pose.pose.position.x, m.pose.pose.orientation.z = f, 0.5
        m.twist.twist.angular.z = -f
        m.pose.covariance[7] = f / 2
        return m
    if topic == topics.CMD_WRENCH:
        m = WrenchStamped()
        m.header.stamp = _stamp(i)
        m.wrench.force.x, m.wrench.torque.z = 10 * f, -f
        return m
    if topic == topics.REFERENCE:
        m = MultiDOFJointTrajectory()
        m.header.stamp, m.joint_names = _stamp(i), ['base']
        p = MultiDOFJointTrajectoryPoint()
        p.transforms, p.velocities = [Transform()], [Twist()]
        p.transforms[0].translation.x, p.velocities[0].linear.y = f, 2 * f
        p.time_from_start = Duration(sec=i, nanosec=5)
        m.points = [p]
        return m
    if topic == topics.REFERENCE_POSE:
        m = PoseStamped()
        m.header.stamp, m.header.frame_id = _stamp(i), 'odom_ned'
        m.pose.position.y = f
        return m
    if topic == topics.ALPHA_HAT:
        m = Float64MultiArray()
        m.layout.dim = [MultiArrayDimension(label='alpha', size=3, stride=3)]
        m.data = [f, f + 0.25, -f]
        return m
    m = Clock()
    m.clock = _stamp(i)
    return m


def _t(stamp: Any) -> tuple[int, int]:
    return int(stamp.sec), int(stamp.nanosec)


# field values compared across the original and every reader's decoded object
EXTRACT: dict[str, Callable[[Any], tuple]] = {
    topics.ODOM: lambda m: (_t(m.header.stamp), m.header.frame_id, m.child_frame_id,
                            m.pose.pose.position.x, m.pose.pose.orientation.z,
                            m.twist.twist.angular.z, float(m.pose.covariance[7])),
    topics.CMD_WRENCH: lambda m: (_t(m.header.stamp), m.wrench.force.x, m.wrench.torque.z),
    topics.REFERENCE: lambda m: (_t(m.header.stamp), list(m.joint_names),
                                 m.points[0].transforms[0].translation.x,
                                 m.points[0].velocities[0].linear.y,
                                 _t(m.points[0].time_from_start)),
    topics.REFERENCE_POSE: lambda m: (_t(m.header.stamp), m.header.frame_id,
                                      m.pose.position.y),
    topics.ALPHA_HAT: lambda m: (m.layout.dim[0].label, int(m.layout.dim[0].size),
                                 [float(v) for v in m.data]),
    topics.CLOCK: lambda m: (_t(m.clock),),
}
PROFILES = {topics.ODOM: qos.STATE, topics.CMD_WRENCH: qos.COMMAND,
            topics.REFERENCE: qos.REFERENCE, topics.REFERENCE_POSE: qos.REFERENCE,
            topics.ALPHA_HAT: qos.ESTIMATE, topics.CLOCK: qos.CLOCK}


def abs_name(topic: str) -> str:
    return topics.resolve(topic, NS)


def rel_name(name: str) -> str:
    return next(t for t in topics.TYPES if abs_name(t) == name)


def write_bag(bag_dir: Path, n: int, *, chunk_size: int = 64 * 1024,
              close: bool = True) -> tuple[BagWriter, list[tuple]]:
    """Write ``n`` rounds of all six topics; returns the writer and what was written."""
    w = BagWriter(bag_dir, chunk_size=chunk_size, min_free_bytes=0)
    ids = {t: w.add_topic(abs_name(t), topics.TYPES[t], [qos_profile_map(PROFILES[t])])
           for t in topics.TYPES}
    for name, record in RUN_META.items():
        w.add_run_metadata(name, record)
    written = []
    k = 0
    t0 = 1_700_000_000_000_000_000
    for i in range(n):
        for t in topics.TYPES:
            data = serialize_message(make_message(t, i))
            log, pub = t0 + 1000 * k, t0 + 1000 * k - 7     # strictly increasing log times
            w.write(ids[t], data, log, pub)
            written.append((abs_name(t), data, log, pub, EXTRACT[t](make_message(t, i))))
            k += 1
    if close:
        w.close()
    return w, written


def read_mcap(path: Path) -> list[tuple]:
    """(topic, log, publish, sequence, raw, fields) with the mcap reader + ROS 2 decoder."""
    out = []
    with path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=True):
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            out.append((channel.topic, message.log_time, message.publish_time,
                        message.sequence, message.data,
                        EXTRACT[rel_name(channel.topic)](decoded)))
    return out


def read_rosbags(bag_dir: Path) -> list[tuple]:
    """(topic, log, raw, fields) with rosbags, types built only from the bag's own text."""
    store = get_typestore(Stores.EMPTY)
    out = []
    with RosbagsReader(bag_dir) as reader:
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn in reader.connections:
            assert store.hash_rihs01(conn.msgtype) == conn.digest == type_hash(conn.msgtype)
        for conn, stamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out.append((conn.topic, stamp, bytes(raw), EXTRACT[rel_name(conn.topic)](msg)))
    return out


def check_metadata_yaml(bag_dir: Path, counts: dict[str, int]) -> dict[str, Any]:
    """metadata.yaml has exactly rosbag2's keys and agrees with the MCAP channels."""
    doc = yaml.safe_load((bag_dir / 'metadata.yaml').read_text())
    assert list(doc) == ['rosbag2_bagfile_information']
    info = doc['rosbag2_bagfile_information']
    assert list(info) == TOP_KEYS
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy'
    # string pairs only (what a repair or a failed recording adds), as rosbag2 reads them
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in info['custom_data'].items())
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    file_name = f'{bag_dir.name}_0.mcap'
    assert info['relative_file_paths'] == [file_name]
    assert list(info['files'][0]) == ['path', 'starting_time', 'duration', 'message_count']
    assert info['files'][0]['path'] == file_name
    assert info['message_count'] == sum(counts.values()) == info['files'][0]['message_count']
    assert set(info['duration']) == {'nanoseconds'}
    assert set(info['starting_time']) == {'nanoseconds_since_epoch'}
    with (bag_dir / file_name).open('rb') as f:
        summary = make_reader(f).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    got = {}
    for entry in info['topics_with_message_count']:
        assert list(entry) == ['topic_metadata', 'message_count']
        tm = entry['topic_metadata']
        assert list(tm) == TOPIC_KEYS and tm['serialization_format'] == 'cdr'
        assert isinstance(tm['offered_qos_profiles'], list)
        for profile in tm['offered_qos_profiles']:
            assert list(profile) == QOS_KEYS
        ch = channels[tm['name']]
        assert yaml.safe_load(ch.metadata['offered_qos_profiles']) == tm['offered_qos_profiles']
        assert ch.metadata['topic_type_hash'] == tm['type_description_hash']
        assert tm['type_description_hash'] == type_hash(tm['type'])
        assert tm['type_description_hash'].startswith('RIHS01_')
        got[tm['name']] = entry['message_count']
    assert {k: v for k, v in got.items() if v} == counts
    return info


def _counts(written: list[tuple]) -> dict[str, int]:
    out: dict[str, int] = {}
    for w in written:
        out[w[0]] = out.get(w[0], 0) + 1
    return out


# --- round trip -----------------------------------------------------------------------
def test_round_trip_with_both_readers(tmp_path: Path) -> None:
    bag = tmp_path / 'run1'
    w, written = write_bag(bag, 300, chunk_size=16 * 1024)
    w.close()                                   # a second close is harmless
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run1_0.mcap']
    info = check_metadata_yaml(bag, _counts(written))
    assert info['starting_time']['nanoseconds_since_epoch'] == written[0][2]
    assert info['duration']['nanoseconds'] == written[-1][2] - written[0][2]

    by_mcap = read_mcap(bag / 'run1_0.mcap')
    assert [(m[0], m[1], m[2], m[4], m[5]) for m in by_mcap] == \
        [(w_[0], w_[2], w_[3], w_[1], w_[4]) for w_ in written]
    per_topic: dict[str, list[int]] = {}
    for m in by_mcap:
        per_topic.setdefault(m[0], []).append(m[3])
    assert all(seq == list(range(1, len(seq) + 1)) for seq in per_topic.values())

    by_rosbags = read_rosbags(bag)
    assert [(m[0], m[1], m[2], m[3]) for m in by_rosbags] == \
        [(w_[0], w_[2], w_[1], w_[4]) for w_ in written]


def test_file_layout_and_schemas(tmp_path: Path) -> None:
    bag = tmp_path / 'layout'
    write_bag(bag, 200, chunk_size=8 * 1024)
    with (bag / 'layout_0.mcap').open('rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) > 5            # small chunks
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        assert all(c.message_index_offsets for c in summary.chunk_indexes)
        assert summary.statistics.message_count == 200 * 6
        for schema in summary.schemas.values():
            text = schema.data.decode()
            assert schema.name in topics.TYPES.values() and schema.encoding == 'ros2msg'
            lines = text.split('\n')
            seps = [i for i, line in enumerate(lines) if set(line) == {'='}]
            assert all(lines[i] == '=' * 80 and lines[i + 1].startswith('MSG: ') for i in seps)
            nested = [lines[i + 1][5:] for i in seps]
            assert len(nested) == len(set(nested))       # each nested type once
            assert all(n.count('/') == 1 for n in nested)
        names = {s.name: s.data.decode() for s in summary.schemas.values()}
        assert 'MSG: std_msgs/Header' in names['nav_msgs/msg/Odometry']
        assert 'MSG: builtin_interfaces/Time' in names['nav_msgs/msg/Odometry']
        assert 'MSG: geometry_msgs/Transform' in \
            names['trajectory_msgs/msg/MultiDOFJointTrajectory']
        assert {m.name: m.metadata for m in reader.iter_metadata()} == RUN_META


def test_bag_reader_api(tmp_path: Path) -> None:
    bag = tmp_path / 'api'
    _, written = write_bag(bag, 50)
    with BagReader(bag) as r:
        assert r.metadata() == RUN_META
        assert {k: (v.type, v.count) for k, v in r.topics().items()} == \
            {abs_name(t): (topics.TYPES[t], 50) for t in topics.TYPES}
        msgs = list(r.messages())
        assert r.message_count == len(written) == len(msgs)
        assert r.start_time_ns == written[0][2] and r.end_time_ns == written[-1][2]
        assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
        for m, w_ in zip(msgs, written):
            assert (m.topic, m.data, m.log_time_ns, m.publish_time_ns) == \
                (w_[0], w_[1], w_[2], w_[3])
            assert EXTRACT[rel_name(m.topic)](decode(m.type_name, m.data)) == w_[4]
        assert len(list(r.messages(topics=['/clock']))) == 50
    with BagReader(bag / 'api_0.mcap') as r:             # a lone .mcap opens too
        assert r.bag_dir is None and r.message_count == len(written)


def test_cli_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / 'info'
    write_bag(bag, 20)
    assert cli_main(['info', str(bag)]) == 0
    out = capsys.readouterr().out
    assert 'Messages:  120' in out and '/auv/odom' in out and 'nav_msgs/msg/Odometry' in out
    assert 'controller:' in out and 'law' in out and 'line two' in out


# --- refusals -------------------------------------------------------------------------
def test_writer_refuses_at_start(tmp_path: Path) -> None:
    used = tmp_path / 'used'
    used.mkdir()
    (used / 'keep.txt').write_text('mine')
    with pytest.raises(BagWriteError, match='not empty'):
        BagWriter(used)
    assert (used / 'keep.txt').read_text() == 'mine'
    a_file = tmp_path / 'a_file'
    a_file.write_text('x')
    with pytest.raises(BagWriteError, match='not a directory'):
        BagWriter(a_file / 'bag')
    with pytest.raises(BagWriteError, match='free'):
        BagWriter(tmp_path / 'big', min_free_bytes=1 << 62)
    assert not (tmp_path / 'big').exists()
    assert issubclass(BagWriteError, OSError) and issubclass(BagWriteError, BagError)
    empty = tmp_path / 'empty'
    empty.mkdir()
    BagWriter(empty, min_free_bytes=0).close()           # an empty directory is fine
    with pytest.raises(ValueError, match='strings'):
        w = BagWriter(tmp_path / 'meta', min_free_bytes=0)
        try:
            w.add_run_metadata('x', {'a': 1})            # type: ignore[dict-item]
        finally:
            w.close()


def _bad_inputs(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    foreign = tmp_path / 'foreign'
    foreign.mkdir()
    (foreign / 'x.mcap').write_text('this is not an mcap file\n')
    good = tmp_path / 'good'
    write_bag(good, 30, chunk_size=4096)
    cut = tmp_path / 'cut'
    cut.mkdir()
    data = (good / 'good_0.mcap').read_bytes()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 2])
    shutil.copy(good / 'metadata.yaml', cut / 'metadata.yaml')
    (cut / 'metadata.yaml').write_text(
        (good / 'metadata.yaml').read_text().replace('good_0.mcap', 'cut_0.mcap'))
    no_meta = tmp_path / 'no_meta'
    no_meta.mkdir()
    (no_meta / 'no_meta_0.mcap').write_bytes(data)
    return {
        'missing': (tmp_path / 'does_not_exist', 'no such bag'),
        'foreign file': (foreign / 'x.mcap', 'not an MCAP file'),
        'no metadata.yaml': (no_meta, 'no metadata.yaml'),
        'truncated': (cut, 'truncated'),
        'truncated lone file': (cut / 'cut_0.mcap', 'truncated'),
    }


def test_bad_input_reader_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for label, (path, message) in _bad_inputs(tmp_path).items():
        with pytest.raises(BagError, match=message):
            BagReader(path)
        capsys.readouterr()
        assert cli_main(['info', str(path)]) == 2, label
        err = capsys.readouterr().err
        assert message in err and 'Traceback' not in err and err.count('\n') == 1, label


def test_cli_repair_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    foreign = tmp_path / 'foreign'
    foreign.mkdir()
    (foreign / 'x.mcap').write_text('hello')
    for path, message in [(tmp_path / 'nope', 'no such bag'),
                          (foreign, 'not an MCAP file'),
                          (tmp_path / 'empty_dir', 'no .mcap')]:
        if path.name == 'empty_dir':
            path.mkdir()
        assert cli_main(['repair', str(path)]) == 2
        err = capsys.readouterr().err
        assert message in err and 'Traceback' not in err
    assert (foreign / 'x.mcap').read_text() == 'hello'     # a foreign file is left alone


# --- repair ---------------------------------------------------------------------------
def _killed_copy(src_bag: Path, dst: Path, cut: int | None) -> Path:
    """A bag dir as a SIGKILL leaves it: the .mcap cut at ``cut``, no metadata.yaml."""
    dst.mkdir()
    data = (src_bag / f'{src_bag.name}_0.mcap').read_bytes()
    (dst / f'{dst.name}_0.mcap').write_bytes(data if cut is None else data[:cut])
    return dst


def _expected_after_cut(complete: Path, cut: int, written: list[tuple]) -> list[tuple]:
    """Messages of the chunks that end at or before ``cut`` (log times increase)."""
    with complete.open('rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    done = [c for c in chunks if c.chunk_start_offset + c.chunk_length <= cut]
    last = max((c.message_end_time for c in done), default=-1)
    return [w_ for w_ in written if w_[2] <= last]


def _check_repaired(bag: Path, expected: list[tuple], metadata_cut: bool = False) -> None:
    check_metadata_yaml(bag, _counts(expected))
    by_mcap = read_mcap(bag / f'{bag.name}_0.mcap')
    assert [(m[0], m[1], m[4], m[5]) for m in by_mcap] == \
        [(w_[0], w_[2], w_[1], w_[4]) for w_ in expected]
    by_rosbags = read_rosbags(bag)
    assert [(m[0], m[1], m[3]) for m in by_rosbags] == [(w_[0], w_[2], w_[4]) for w_ in expected]
    with BagReader(bag) as r:
        meta = r.metadata()
    # a rewritten bag says what the repair did, in the file and in metadata.yaml
    if list(bag.glob('*.corrupt')):
        repaired = json.loads(yaml.safe_load((bag / 'metadata.yaml').read_text())[
            'rosbag2_bagfile_information']['custom_data']['auv_repair'])
        assert meta.pop('auv_repair') == repaired
    # records written before the messages: all there, or (a cut before any message)
    # all gone, never a partial one
    assert meta == RUN_META or (metadata_cut and not expected and meta == {})


def test_repair_bytes_before_close(tmp_path: Path) -> None:
    """The recorder's case: everything flushed so far is on disk, no summary yet."""
    live = tmp_path / 'live'
    w, written = write_bag(live, 120, chunk_size=4096, close=False)
    w.flush()
    snapshot = (live / 'live_0.mcap').read_bytes()       # what a SIGKILL now would leave
    w.close()
    killed = tmp_path / 'killed'
    killed.mkdir()
    (killed / 'killed_0.mcap').write_bytes(snapshot)
    with pytest.raises(BagError):
        BagReader(killed)
    report = repair(killed)
    assert report.was_truncated and report.messages_recovered == len(written)
    assert report.metadata_records == len(RUN_META) and not report.damaged
    assert report.backup_path is not None and report.backup_path.read_bytes() == snapshot
    assert report.backup_path.name == 'killed_0.mcap.corrupt'
    _check_repaired(killed, written)
    again = repair(killed)                               # now complete: nothing to do
    assert not again.was_truncated and 'nothing to repair' in again.summary()


def test_repair_mid_chunk_cut_and_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    full = tmp_path / 'full'
    _, written = write_bag(full, 150, chunk_size=4096)
    size = (full / 'full_0.mcap').stat().st_size
    cut = size * 3 // 5
    bag = _killed_copy(full, tmp_path / 'cut', cut)
    expected = _expected_after_cut(full / 'full_0.mcap', cut, written)
    assert 0 < len(expected) < len(written)
    assert cli_main(['repair', str(bag)]) == 0
    out = capsys.readouterr().out
    assert f'recovered {len(expected)} messages' in out and '.corrupt' in out
    _check_repaired(bag, expected)
    assert (bag / 'cut_0.mcap.corrupt').stat().st_size == cut


def test_repair_complete_file_without_metadata_yaml(tmp_path: Path) -> None:
    full = tmp_path / 'full'
    _, written = write_bag(full, 40)
    bag = _killed_copy(full, tmp_path / 'nometa', None)
    report = repair(bag)
    assert not report.was_truncated and report.rebuilt_metadata_yaml
    assert not list(bag.glob('*.corrupt'))
    _check_repaired(bag, written)


@settings(max_examples=20, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(min_value=0.0, max_value=1.0))
def test_repair_any_cut_recovers_every_complete_chunk(tmp_path_factory: pytest.TempPathFactory,
                                                      fraction: float) -> None:
    root = tmp_path_factory.mktemp('cut')
    full = root / 'full'
    _, written = write_bag(full, 60, chunk_size=2048)
    size = (full / 'full_0.mcap').stat().st_size
    cut = max(9, int(size * fraction) - 1)               # always short of the end magic
    bag = _killed_copy(full, root / 'bag', cut)
    try:
        report = repair(bag)
    except BagError as exc:                              # cut inside the header itself
        assert 'header' in str(exc)
        return
    expected = _expected_after_cut(full / 'full_0.mcap', cut, written)
    assert report.messages_recovered == len(expected)
    _check_repaired(bag, expected, metadata_cut=True)
