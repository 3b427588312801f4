"""Makes a damaged bag readable again: keeps every sound chunk, says what was lost, never
deletes data.

Two kinds of damage. A file cut off (a recorder killed, or one that could not write)
has no summary and no footer, and often no metadata.yaml: its records are scanned from
the start (no index needed) up to the first incomplete one. A complete file can hold a
damaged chunk (bad bytes on a disk, a copy gone wrong): its chunks are read through the
summary's index, each on its own. Either way a chunk whose CRC or compression fails is
skipped and its messages are counted from the message index records after it, a scan
that meets bytes it cannot read looks for the next chunk header, and what could be read
(schemas, channels with their metadata, messages, metadata records) is streamed into a
new complete file of the same name. The original is kept beside it as
``<name>.mcap.corrupt``; a stale metadata.yaml as ``metadata.yaml.orig``, its custom
data (what the recorder said it lost) carried over. The new file has an ``auv_repair``
record: what was lost in the repair, per topic, and where.
"""
from __future__ import annotations

import io
import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Header, Message, Metadata, Schema

from .chunks import (
    CHUNK_HEAD,
    RECORD,
    ChunkError,
    chunk_records,
    find_chunk,
    indexed_counts,
    message_index_count,
    parse_chunk_header,
    records_in,
)
from .reader import (
    MAGIC,
    METADATA_FILE,
    BagError,
    BagReader,
    DamagedChunk,
    load_metadata_yaml,
    lost_per_topic,
    mcap_is_complete,
)
from .recorder_core import FAILURE_RECORD, RECORDING_RECORD
from .writer import BagWriter, bag_metadata_doc, type_hash, write_metadata_yaml

REPAIR_RECORD = 'auv_repair'
RESYNC_WINDOW = 4 * 1024 * 1024     # bytes searched at a time for the next chunk header
# what a data section holds outside chunks, and the length of the records that end it
DATA_SECTION = frozenset({Opcode.HEADER, Opcode.ATTACHMENT, Opcode.SCHEMA, Opcode.CHANNEL,
                          Opcode.MESSAGE, Opcode.CHUNK, Opcode.MESSAGE_INDEX,
                          Opcode.METADATA, Opcode.DATA_END, Opcode.FOOTER})
END_LENGTH = {Opcode.DATA_END: 4, Opcode.FOOTER: 20}
_RECORD_ERRORS = (ValueError, EOFError, UnicodeDecodeError, IndexError, KeyError,
                  struct.error)


@dataclass
class RepairReport:
    """What ``repair`` found and did."""

    bag_dir: Path
    mcap_path: Path
    backup_path: Path | None = None     # where the original file now is (None: untouched)
    was_truncated: bool = False
    rebuilt_metadata_yaml: bool = False
    chunks_recovered: int = 0
    damaged: list[DamagedChunk] = field(default_factory=list)   # chunks skipped
    bytes_skipped: int = 0              # unreadable bytes between records, searched past
    bytes_discarded: int = 0            # the incomplete record at the end
    messages_recovered: int = 0
    messages_per_topic: dict[str, int] = field(default_factory=dict)
    metadata_records: int = 0

    @property
    def rewritten(self) -> bool:
        return self.backup_path is not None

    @property
    def lost(self) -> dict[str, int | None]:
        """Messages per topic in the chunks skipped (None: a count not known)."""
        return lost_per_topic(self.damaged)

    def record(self) -> dict[str, str]:
        """The ``auv_repair`` metadata record of the new file."""
        return {'original': self.backup_path.name if self.backup_path else '',
                'truncated': str(self.was_truncated).lower(),
                'chunks_skipped': str(len(self.damaged)),
                'bytes_skipped': str(self.bytes_skipped),
                'bytes_discarded': str(self.bytes_discarded),
                'lost': json.dumps(self.lost, sort_keys=True),
                'skipped': json.dumps([{'offset': d.offset, 'start_ns': d.start_ns,
                                        'end_ns': d.end_ns, 'reason': d.reason}
                                       for d in self.damaged])}

    def summary(self) -> str:
        """A few human lines for the command line."""
        if not self.rewritten:
            if self.rebuilt_metadata_yaml:
                return f'{self.bag_dir}: MCAP file complete; rebuilt {METADATA_FILE}'
            return f'{self.bag_dir}: bag is complete and every chunk reads, nothing to repair'
        what = 'cut off' if self.was_truncated else 'complete, with damaged chunks'
        lines = [f'{self.bag_dir}: the file was {what}; recovered '
                 f'{self.messages_recovered} messages from {self.chunks_recovered} '
                 f'chunks ({self.metadata_records} metadata records)']
        lines += [f'  {topic}: {n}' for topic, n in sorted(self.messages_per_topic.items())]
        if self.damaged:
            lost = ', '.join(f'{t} {"an unknown number" if n is None else n}'
                             for t, n in sorted(self.lost.items()))
            lines.append(f'  lost in {len(self.damaged)} damaged chunks: {lost or "nothing"}')
            lines += [f'    {d.describe()}' for d in self.damaged]
        if self.bytes_skipped:
            lines.append(f'  skipped {self.bytes_skipped} unreadable bytes between records')
        if self.was_truncated:
            lines.append(f'  discarded {self.bytes_discarded} bytes of an incomplete '
                         'record at the end')
        lines.append(f'  original kept as {self.backup_path}')
        return '\n'.join(lines)


def _unique(path: Path) -> Path:
    """``path``, or ``path.1``, ``path.2``... whichever does not exist yet."""
    candidate, i = path, 0
    while candidate.exists():
        i += 1
        candidate = path.with_name(f'{path.name}.{i}')
    return candidate


def _locate(bag_dir: Path) -> Path:
    """The bag's MCAP file: the one metadata.yaml names, else the only .mcap in the dir."""
    if not bag_dir.exists():
        raise BagError(f'{bag_dir}: no such bag directory')
    if not bag_dir.is_dir():
        raise BagError(f'{bag_dir}: repair expects a bag directory, not a file')
    meta = bag_dir / METADATA_FILE
    if meta.is_file():
        try:
            files = load_metadata_yaml(meta).get('relative_file_paths') or []
        except BagError:
            files = []
        if isinstance(files, list) and len(files) == 1 and isinstance(files[0], str) and \
                (bag_dir / Path(files[0]).name).is_file():
            return bag_dir / Path(files[0]).name
    preferred = bag_dir / f'{bag_dir.name}_0.mcap'
    if preferred.is_file():
        return preferred
    found = sorted(bag_dir.glob('*.mcap'))
    if len(found) == 1:
        return found[0]
    if not found:
        raise BagError(f'{bag_dir}: no .mcap file to repair')
    raise BagError(f'{bag_dir}: several .mcap files ({", ".join(f.name for f in found)}); '
                   'expected one')


def _stream(body: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(body))


def _check_header(path: Path) -> None:
    with path.open('rb') as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f'{path} is not an MCAP file (it does not start with the MCAP '
                           'magic); nothing to repair')
        head = f.read(9)
        if len(head) < 9 or head[0] != Opcode.HEADER:
            raise BagError(f'{path}: MCAP file cut off before its header; nothing to recover')
        body = f.read(struct.unpack_from('<Q', head, 1)[0])
    try:
        header = Header.read(_stream(body))
    except _RECORD_ERRORS:
        raise BagError(f'{path}: MCAP header is damaged; nothing to recover') from None
    if header.profile != 'ros2':
        raise BagError(f'{path}: not a ROS 2 bag (MCAP profile {header.profile!r})')


def _parse(opcode: int, body: bytes) -> object | None:
    if opcode == Opcode.SCHEMA:
        return Schema.read(_stream(body))
    if opcode == Opcode.CHANNEL:
        return Channel.read(_stream(body))
    if opcode == Opcode.MESSAGE:
        return Message.read(_stream(body), len(body))
    if opcode == Opcode.METADATA:
        return Metadata.read(_stream(body))
    return None


class _Copier:
    """Streams the readable records of a damaged file into a new BagWriter."""

    def __init__(self, writer: BagWriter, report: RepairReport) -> None:
        self._w, self._r = writer, report
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, int | None] = {}     # old channel id -> new (None: skip)
        self.topics: dict[int, str] = {}
        self.metadata_names: set[str] = set()

    def record(self, opcode: int, body: bytes) -> bool:
        """Copy one record (not a chunk); False (nothing copied) if it does not parse."""
        try:
            rec = _parse(opcode, body)
        except _RECORD_ERRORS:
            return False
        if rec is None:
            return False
        if isinstance(rec, Schema):
            self._schemas.setdefault(rec.id, rec)
        elif isinstance(rec, Channel):
            self._channel(rec)
        elif isinstance(rec, Message):
            self._message(rec)
        elif isinstance(rec, Metadata):
            self._w.add_run_metadata(rec.name, rec.metadata)
            self.metadata_names.add(rec.name)
            self._r.metadata_records += 1
        return True

    def chunk(self, offset: int, raw: bytes, counts: dict[str, int | None] | None) -> bool:
        """Copy the records of a whole Chunk record; False (and the chunk counted as
        damaged, with ``counts`` of its messages if known) if it cannot be read."""
        try:
            records = chunk_records(raw)
            parsed = [(op, records[start:end]) for op, start, end in records_in(records)]
        except ChunkError as exc:
            _op, _length, start, end = struct.unpack_from('<BQQQ', raw, 0) \
                if len(raw) >= 25 else (0, 0, 0, 0)
            self._r.damaged.append(DamagedChunk(offset, len(raw), start, end, str(exc),
                                                dict(counts or {})))
            return False
        self._r.chunks_recovered += 1
        for op, body in parsed:
            self.record(op, body)
        return True

    def _channel(self, c: Channel) -> None:
        if c.id in self._channels:
            return                      # other writers repeat channels in every chunk
        schema = self._schemas.get(c.schema_id)
        if schema is None or c.message_encoding != 'cdr':
            self._channels[c.id] = None
            return
        hash_ = c.metadata.get('topic_type_hash', '')
        if not hash_:
            try:
                hash_ = type_hash(schema.name)
            except BagError:
                hash_ = ''
        self._channels[c.id] = self._w.add_topic(
            c.topic, schema.name, c.metadata.get('offered_qos_profiles', ''),
            hash_, definition=schema.data.decode(errors='replace'))
        self.topics[c.id] = c.topic

    def _message(self, m: Message) -> None:
        cid = self._channels.get(m.channel_id)
        if cid is None:
            return
        self._w.write(cid, m.data, m.log_time, m.publish_time, m.sequence)
        topic = self.topics[m.channel_id]
        self._r.messages_per_topic[topic] = self._r.messages_per_topic.get(topic, 0) + 1
        self._r.messages_recovered += 1


def _copy_indexed(f: BinaryIO, copier: _Copier) -> bool:
    """Copy a complete file through its summary: schemas and channels from it, then the
    metadata records and chunks by their indexes. False if the summary cannot be read."""
    try:
        summary = SeekingReader(f).get_summary()
    except Exception:               # noqa: BLE001 - a damaged summary: scan instead
        return False
    if summary is None or not summary.chunk_indexes:
        return False
    for schema in summary.schemas.values():
        copier._schemas.setdefault(schema.id, schema)
    for channel in summary.channels.values():
        copier._channel(channel)
    topics = {cid: ch.topic for cid, ch in summary.channels.items()}
    for index in sorted(summary.metadata_indexes, key=lambda m: m.offset):
        f.seek(index.offset)
        raw = f.read(index.length)
        if len(raw) >= 9:
            copier.record(raw[0], raw[9:])
    for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        f.seek(index.chunk_start_offset)
        raw = f.read(index.chunk_length)
        copier.chunk(index.chunk_start_offset, raw,
                     indexed_counts(f, index.message_index_offsets, topics))
    return True


class _Scan:
    """The records of a file from its start, without an index: up to the first
    incomplete record; past bytes that are no sound record, from the next chunk."""

    def __init__(self, f: BinaryIO, size: int, copier: _Copier, report: RepairReport) -> None:
        self._f, self._size, self._copier, self._report = f, size, copier, report
        self._after_damage = False  # message index records of a skipped chunk follow

    def run(self) -> None:
        pos, size, report = len(MAGIC), self._size, self._report
        while pos < size:
            self._f.seek(pos)
            head = self._f.read(CHUNK_HEAD.size + 8)
            if len(head) < 9:
                report.bytes_discarded = size - pos
                return
            opcode, length = RECORD.unpack_from(head, 0)
            done = None
            if opcode in DATA_SECTION and length <= size - pos - 9:
                done = self._copy(opcode, head, pos, length)
            if done == 'end':
                return                  # the summary repeats what was copied
            if done == 'copied':
                pos += 9 + length
                continue
            found_at = _next_chunk(self._f, pos + 1, size)
            if found_at is None:        # the cut-off record at the end (or damage up to it)
                report.bytes_discarded = size - pos
                return
            report.bytes_skipped += found_at - pos
            pos = found_at

    def _copy(self, opcode: int, head: bytes, pos: int, length: int) -> str | None:
        """Copy the record at ``pos``: 'copied', 'end' (the data section ends), or None
        (not a sound record)."""
        if opcode in END_LENGTH:
            return 'end' if length == END_LENGTH[opcode] else None
        if opcode in (Opcode.HEADER, Opcode.ATTACHMENT):     # checked before; not copied
            return 'copied' if opcode == Opcode.ATTACHMENT or pos == len(MAGIC) else None
        if opcode == Opcode.CHUNK and parse_chunk_header(head, pos, self._size) is None:
            return None
        self._f.seek(pos)
        raw = self._f.read(9 + length)
        if opcode == Opcode.CHUNK:
            self._after_damage = not self._copier.chunk(pos, raw, {})
            return 'copied'
        if opcode == Opcode.MESSAGE_INDEX:
            found = message_index_count(raw)
            if found is None:
                return None
            if self._after_damage and self._report.damaged:
                cid, n = found
                lost = self._report.damaged[-1].lost
                topic = self._copier.topics.get(cid, f'channel {cid}')
                lost[topic] = (lost.get(topic) or 0) + n
            return 'copied'
        return 'copied' if self._copier.record(opcode, raw[9:]) else None


def _next_chunk(f: BinaryIO, start: int, size: int) -> int | None:
    """File offset of the next readable chunk at or after ``start``, or None."""
    base = start
    while base < size:
        f.seek(base)
        buf = f.read(RESYNC_WINDOW + CHUNK_HEAD.size + 8)
        at = 0
        while (hit := find_chunk(buf, at, base, size)) is not None:
            f.seek(base + hit)
            length = RECORD.unpack_from(buf, hit)[1]
            try:
                chunk_records(f.read(9 + length))
                return base + hit
            except ChunkError:
                at = hit + 1
        base += RESYNC_WINDOW
    return None


def _stale_custom_data(bag: Path) -> dict[str, str]:
    """The custom data of a metadata.yaml about to be replaced (what the recorder said
    it lost): kept in the repaired bag."""
    path = bag / METADATA_FILE
    if not path.is_file():
        return {}
    try:
        custom = load_metadata_yaml(path).get('custom_data') or {}
    except BagError:
        return {}
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def _rebuild_metadata_yaml(bag_dir: Path, mcap_path: Path) -> None:
    """metadata.yaml of a complete MCAP file, from its summary and channel metadata."""
    custom = _stale_custom_data(bag_dir)
    with BagReader(mcap_path) as reader:
        chan_meta = reader.channel_metadata()
        topics = []
        for name, info in reader.topics().items():
            meta = chan_meta.get(name, {})
            try:
                qos = yaml.safe_load(meta.get('offered_qos_profiles', '') or '') or []
            except yaml.YAMLError:
                qos = []
            topics.append((name, info.type, qos, meta.get('topic_type_hash', ''), info.count))
        doc = bag_metadata_doc(mcap_path.name, topics, reader.start_time_ns,
                               reader.end_time_ns, custom)
    write_metadata_yaml(bag_dir, doc)


def _sound(mcap_path: Path) -> bool | None:
    """True if a complete file's every chunk reads, False if one does not, None if its
    summary cannot be read."""
    try:
        with BagReader(mcap_path) as reader:
            return not reader.verify()
    except BagError:
        return None


def repair(bag_dir: str | os.PathLike[str]) -> RepairReport:
    """Make ``bag_dir`` a complete, readable bag again and say what was recovered.

    A complete file whose chunks all read and a valid metadata.yaml is left alone; a
    complete file without one gets a rebuilt metadata.yaml; a cut-off file, or one with
    a damaged chunk or summary, is rewritten from what reads, the original kept as
    ``<name>.mcap.corrupt`` (a stale metadata.yaml as ``metadata.yaml.orig``). Raises
    BagError for a missing, empty or foreign file.
    """
    bag = Path(bag_dir).absolute()
    mcap_path = _locate(bag)
    report = RepairReport(bag_dir=bag, mcap_path=mcap_path)
    _check_header(mcap_path)
    complete = mcap_is_complete(mcap_path)
    sound = _sound(mcap_path) if complete else None
    if sound:
        try:
            BagReader(bag).close()
            return report
        except BagError:
            pass
        _rebuild_metadata_yaml(bag, mcap_path)
        report.rebuilt_metadata_yaml = True
        return report

    report.was_truncated = not complete
    custom = _stale_custom_data(bag)
    report.backup_path = _unique(mcap_path.with_name(mcap_path.name + '.corrupt'))
    size = mcap_path.stat().st_size
    os.rename(mcap_path, report.backup_path)
    stale_meta = bag / METADATA_FILE
    if stale_meta.exists():
        os.rename(stale_meta, _unique(bag / f'{METADATA_FILE}.orig'))
    writer = BagWriter(bag, exist_ok=True, min_free_bytes=size)
    report.mcap_path = writer.mcap_path
    copier = _Copier(writer, report)
    final: dict[str, dict[str, str]] = {}
    try:
        with report.backup_path.open('rb') as f:
            if not (complete and _copy_indexed(f, copier)):
                _Scan(f, size, copier, report).run()
        # what the recorder said it lost, if only metadata.yaml kept it
        for name in (RECORDING_RECORD, FAILURE_RECORD):
            if name in custom and name not in copier.metadata_names:
                record = _json_record(custom[name])
                if record:
                    final[name] = record
        final[REPAIR_RECORD] = report.record()
    finally:
        writer.close(final, {**custom, REPAIR_RECORD: json.dumps(final.get(
            REPAIR_RECORD, report.record()), sort_keys=True)})
    report.rebuilt_metadata_yaml = True
    return report


def _json_record(text: str) -> dict[str, str]:
    try:
        doc: Any = json.loads(text)
    except json.JSONDecodeError:
        return {}
    if not isinstance(doc, dict):
        return {}
    return {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in doc.items()}


__all__ = ['REPAIR_RECORD', 'RepairReport', 'repair']
