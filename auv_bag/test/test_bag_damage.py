"""The bag tools on damaged files: a chunk with 64 bad bytes is skipped and said (the
reader, info, analyze), repair rewrites the file without it and says what it lost, a
cut-off file with a damaged chunk is repaired past it; bytes damaged anywhere end no
tool in a traceback (one line, exit 2, or a result)."""
from __future__ import annotations

import json
import random
import shutil
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from auv_bag import BagError, BagReader, BagWriter, repair
from auv_bag.cli import main as cli_main
from auv_bag.repair import REPAIR_RECORD

N = 400
TOPICS = {'/auv/odom': 'nav_msgs/msg/Odometry',
          '/auv/cmd_wrench': 'geometry_msgs/msg/WrenchStamped'}


def write_bag(bag: Path) -> list[tuple[str, int, bytes]]:
    """A bag of N odometry and N command messages in small chunks; what was written as
    (topic, log time, data)."""
    written = []
    rng = random.Random(3)
    with BagWriter(bag, chunk_size=4096, min_free_bytes=0) as w:
        ids = {t: w.add_topic(t, ty) for t, ty in TOPICS.items()}
        w.add_run_metadata('run', {'note': 'damage test'})
        for i in range(N):
            odom, cmd = Odometry(), WrenchStamped()
            odom.header.stamp.sec = cmd.header.stamp.sec = i
            odom.pose.pose.position.x = rng.random()       # incompressible: many chunks
            cmd.wrench.force.x = rng.random()
            for topic, msg in (('/auv/odom', odom), ('/auv/cmd_wrench', cmd)):
                data = serialize_message(msg)
                t = 1_000_000_000 + i * 10_000_000
                w.write(ids[topic], data, t, t)
                written.append((topic, t, data))
    return written


def chunks(mcap: Path) -> list:
    with mcap.open('rb') as f:
        return sorted(make_reader(f).get_summary().chunk_indexes,
                      key=lambda c: c.chunk_start_offset)


def damage(path: Path, at: int, size: int = 64, seed: int = 1) -> None:
    data = bytearray(path.read_bytes())
    data[at:at + size] = random.Random(seed).randbytes(size)[:len(data) - at]
    path.write_bytes(bytes(data))


def in_chunk(written: list, chunk) -> list:
    return [w for w in written if chunk.message_start_time <= w[1] <= chunk.message_end_time]


def messages(bag: Path) -> list[tuple[str, int, bytes]]:
    with BagReader(bag) as r:
        return [(m.topic, m.log_time_ns, bytes(m.data)) for m in r.messages()]


@pytest.fixture
def damaged(tmp_path: Path) -> tuple[Path, list, list]:
    """A complete bag with 64 bad bytes inside the compressed data of its fourth chunk:
    (bag, every message written, the messages of that chunk)."""
    bag = tmp_path / 'bag'
    written = write_bag(bag)
    mcap = bag / 'bag_0.mcap'
    index = chunks(mcap)
    assert len(index) >= 8
    hit = index[3]
    damage(mcap, hit.chunk_start_offset + hit.chunk_length // 2)
    return bag, written, in_chunk(written, hit)


def test_the_reader_skips_a_damaged_chunk_and_counts_what_it_held(damaged) -> None:
    bag, written, lost = damaged
    assert 0 < len(lost) < len(written)
    assert messages(bag) == [w for w in written if w not in lost]
    with BagReader(bag) as r:
        by_topic = r.messages_by_topic()
        found = r.verify()
        assert len(found) == 1
        assert 'corrupt' in found[0].reason or 'CRC' in found[0].reason, found[0].reason
        expected = {t: sum(1 for w in lost if w[0] == t) for t in TOPICS}
        assert found[0].lost == {t: n for t, n in expected.items() if n}
        assert r.readable_counts() == {t: N - expected[t] for t in TOPICS}
    assert {t: len(m.data) for t, m in by_topic.items()} == {t: N - expected[t]
                                                            for t in TOPICS}


def test_info_names_the_damage_and_shows_what_can_be_read(
        damaged, capsys: pytest.CaptureFixture[str]) -> None:
    bag, written, lost = damaged
    assert cli_main(['info', str(bag)]) == 0
    out = capsys.readouterr().out
    assert f'Messages:  {len(written) - len(lost)} readable of {len(written)}' in out
    assert 'Damaged:   1 of' in out and f'auv-bag repair {bag}' in out
    odom_lost = sum(1 for w in lost if w[0] == '/auv/odom')
    assert f'{N - odom_lost} of {N}' in out


def test_repair_rewrites_without_the_damaged_chunk_and_says_what_was_lost(
        damaged, capsys: pytest.CaptureFixture[str]) -> None:
    bag, written, lost = damaged
    assert cli_main(['repair', str(bag)]) == 0
    out = capsys.readouterr().out
    per_topic = {t: sum(1 for w in lost if w[0] == t) for t in TOPICS}
    lost_text = ', '.join(f'{t} {n}' for t, n in sorted(per_topic.items()) if n)
    assert f'lost in 1 damaged chunks: {lost_text}' in out
    assert (bag / 'bag_0.mcap.corrupt').exists()
    assert messages(bag) == [w for w in written if w not in lost]
    with BagReader(bag) as r:
        assert r.verify() == []
        record = r.metadata()[REPAIR_RECORD]
    assert json.loads(record['lost']) == {t: n for t, n in per_topic.items() if n}
    assert record['truncated'] == 'false' and record['chunks_skipped'] == '1'
    assert cli_main(['info', str(bag)]) == 0
    info = capsys.readouterr().out
    assert 'Damaged' not in info and 'Repaired:  from bag_0.mcap.corrupt' in info
    assert 'nothing to repair' in repair(bag).summary()


def test_a_damaged_chunk_header_is_skipped_too(tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    written = write_bag(bag)
    mcap = bag / 'bag_0.mcap'
    hit = chunks(mcap)[2]
    damage(mcap, hit.chunk_start_offset)        # opcode, length and times gone
    lost = in_chunk(written, hit)
    assert messages(bag) == [w for w in written if w not in lost]
    report = repair(bag)
    assert report.rewritten and len(report.damaged) == 1
    assert messages(bag) == [w for w in written if w not in lost]


def test_a_cut_off_file_with_a_damaged_chunk_is_repaired_past_it(tmp_path: Path) -> None:
    """No index to go by: the scan meets bytes that are no record and finds the next
    chunk by its header."""
    bag = tmp_path / 'bag'
    written = write_bag(bag)
    mcap = bag / 'bag_0.mcap'
    index = chunks(mcap)
    (bag / 'metadata.yaml').unlink()
    keep = index[-2].chunk_start_offset + index[-2].chunk_length    # cut in the last chunk
    mcap.write_bytes(mcap.read_bytes()[:keep + 100])
    hit = index[2]
    damage(mcap, hit.chunk_start_offset + 1, size=16)    # its length field: the scan derails
    report = repair(bag)
    assert report.was_truncated and len(report.damaged) + (report.bytes_skipped > 0) >= 1
    expected = [w for w in written if w not in in_chunk(written, hit)
                and w not in in_chunk(written, index[-1])]
    assert messages(bag) == expected
    assert report.messages_recovered == len(expected)


@pytest.mark.parametrize('where', ['chunk', 'summary', 'metadata.yaml'])
def test_no_tool_ends_in_a_traceback_on_bytes_damaged_anywhere(
        tmp_path: Path, where: str, capsys: pytest.CaptureFixture[str]) -> None:
    """64 bad bytes at offsets across the file (or metadata.yaml): every tool gives a
    result (exit 0) or one line (exit 2), never a traceback; repair, when it succeeds,
    leaves a bag whose every chunk reads."""
    source = tmp_path / 'source'
    write_bag(source)
    size = (source / 'source_0.mcap').stat().st_size
    first_summary = chunks(source / 'source_0.mcap')[-1]
    start = {'chunk': 0, 'summary': first_summary.chunk_start_offset,
             'metadata.yaml': 0}[where]
    outcomes = set()
    for k, at in enumerate(range(start, size, max(1, (size - start) // 12))):
        bag = tmp_path / f'bag{k}'
        shutil.copytree(source, bag)
        (bag / 'source_0.mcap').rename(bag / f'bag{k}_0.mcap')
        meta = bag / 'metadata.yaml'
        meta.write_text(meta.read_text().replace('source_0.mcap', f'bag{k}_0.mcap'))
        target = meta if where == 'metadata.yaml' else bag / f'bag{k}_0.mcap'
        damage(target, min(at, target.stat().st_size - 1), seed=k)
        for tool in ('info', 'analyze', 'rerun-controller', 'repair'):
            code = cli_main([tool, str(bag), *(['--quiet'] if tool != 'repair' else [])])
            out, err = capsys.readouterr()
            assert 'Traceback' not in out + err, (tool, at)
            assert code in (0, 2), (tool, at, code)
            if code == 2:
                assert len(err.strip().splitlines()) == 1, (tool, at, err)
            outcomes.add((tool, code, 'Damaged' in out or 'lost in' in out))
        if code == 0:               # repaired: every chunk of the bag reads now
            with BagReader(bag) as r:
                assert r.verify() == [], at
    if where == 'chunk':            # the damage was seen, and repaired
        assert ('info', 0, True) in outcomes and ('repair', 0, True) in outcomes, outcomes
    else:                           # a damaged summary or metadata.yaml: refused, repaired
        assert ('info', 2, False) in outcomes and ('repair', 0, False) in outcomes, outcomes


# a writer whose file cannot grow past 300 kB, learnt only when a write fails (EFBIG): the
# limit is set after it started, so the room it checks does not see it
HARD_FAILURE = '''
import json, os, resource, signal, sys
from rclpy.serialization import serialize_message
from std_msgs.msg import UInt8MultiArray
from auv_bag import BagWriter
from auv_bag.writer import BagWriteError
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
w = BagWriter(sys.argv[1], chunk_size=4096, min_free_bytes=0)
cid = w.add_topic('/auv/payload', 'std_msgs/msg/UInt8MultiArray')
resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))
data = serialize_message(UInt8MultiArray(data=os.urandom(3000)))
sent = 0
try:
    for i in range(1000):
        w.write(cid, data, 10**9 + i * 10**7, 10**9 + i * 10**7)
        sent += 1
except BagWriteError as exc:
    print('stopped:', exc)
loss = {'/auv/payload': json.dumps({'received': 1000, 'written': sent})}
try:
    w.close({'auv_recording': loss}, {'auv_recording': json.dumps(loss)})
except BagWriteError as exc:
    print('not finished:', exc)
print('durable', w.durable_counts['/auv/payload'])
'''


def test_a_write_that_fails_leaves_a_bag_for_repair_that_keeps_what_was_lost(
        tmp_path: Path) -> None:
    """A write that fails (EFBIG here, as an I/O error would): the file is left as far as
    it got, metadata.yaml counts what reached the disk and keeps the loss; repair makes
    the bag readable and puts the loss record back into it."""
    import subprocess
    import sys
    bag = tmp_path / 'bag'
    out = subprocess.run([sys.executable, '-c', HARD_FAILURE, str(bag)], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    assert 'stopped: writing' in out and 'the file size limit is reached' in out, out
    assert 'not finished' in out
    durable = int(out.split('durable ')[1])
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == durable > 0
    loss = json.loads(meta['custom_data']['auv_recording'])
    with pytest.raises(BagError, match='truncated'):
        BagReader(bag)
    report = repair(bag)
    assert report.was_truncated and report.messages_recovered == durable
    with BagReader(bag) as r:
        assert r.verify() == [] and r.topics()['/auv/payload'].count == durable
        assert r.metadata()['auv_recording'] == loss
