"""Recovers a bag whose recorder was killed: keeps every complete chunk, never deletes data.

A SIGKILL leaves an MCAP file without summary and footer and no metadata.yaml. ``repair``
scans the records from the start (no index needed), stops at the first incomplete one,
skips any complete chunk whose CRC or compression is bad, and streams what it read
(schemas, channels with their metadata, messages, metadata records) into a new complete
file of the same name. The original is kept beside it as ``<name>.mcap.corrupt``.
"""
from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

from .reader import MAGIC, METADATA_FILE, BagError, BagReader, load_metadata_yaml, mcap_is_complete
from .writer import BagWriter, bag_metadata_doc, type_hash, write_metadata_yaml

_RECORD_ERRORS = (McapError, struct.error, ValueError, EOFError, UnicodeDecodeError,
                  IndexError, KeyError)


@dataclass
class RepairReport:
    """What ``repair`` found and did."""

    bag_dir: Path
    mcap_path: Path
    backup_path: Path | None = None     # where the original file now is (None: untouched)
    was_truncated: bool = False
    rebuilt_metadata_yaml: bool = False
    chunks_recovered: int = 0
    chunks_corrupt: int = 0             # complete chunks skipped for a bad CRC/compression
    bytes_discarded: int = 0            # the incomplete record at the end
    messages_recovered: int = 0
    messages_per_topic: dict[str, int] = field(default_factory=dict)
    metadata_records: int = 0

    def summary(self) -> str:
        """A few human lines for the command line."""
        if not self.was_truncated and not self.rebuilt_metadata_yaml:
            return f'{self.bag_dir}: bag is complete, nothing to repair'
        lines = []
        if self.was_truncated:
            lines.append(f'{self.bag_dir}: recovered {self.messages_recovered} messages from '
                         f'{self.chunks_recovered} complete chunks '
                         f'({self.metadata_records} metadata records)')
            for topic, n in sorted(self.messages_per_topic.items()):
                lines.append(f'  {topic}: {n}')
            if self.chunks_corrupt:
                lines.append(f'  skipped {self.chunks_corrupt} corrupt chunks')
            lines.append(f'  discarded {self.bytes_discarded} bytes of an incomplete '
                         'record at the end')
            lines.append(f'  original kept as {self.backup_path}')
        else:
            lines.append(f'{self.bag_dir}: MCAP file complete; rebuilt {METADATA_FILE}')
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
        if len(files) == 1 and (bag_dir / Path(files[0]).name).is_file():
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


def _records(f: BinaryIO, size: int, report: RepairReport) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of each complete record after the magic; stops at a cut-off one."""
    pos = len(MAGIC)
    while True:
        head = f.read(9)
        if len(head) < 9:
            report.bytes_discarded = len(head)
            return
        opcode, length = struct.unpack('<BQ', head)
        if length > size - pos - 9:
            report.bytes_discarded = size - pos
            return
        body = f.read(length)
        pos += 9 + length
        yield opcode, body
        if opcode == Opcode.FOOTER:
            return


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


class _Copier:
    """Streams the records of a damaged file into a new BagWriter."""

    def __init__(self, writer: BagWriter, report: RepairReport) -> None:
        self._w, self._r = writer, report
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, int | None] = {}     # old channel id -> new (None: skip)
        self._topics: dict[int, str] = {}

    def schema(self, s: Schema) -> None:
        self._schemas[s.id] = s

    def channel(self, c: Channel) -> None:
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
            hash_, definition=schema.data.decode())
        self._topics[c.id] = c.topic

    def message(self, m: Message) -> None:
        cid = self._channels.get(m.channel_id)
        if cid is None:
            return
        self._w.write(cid, m.data, m.log_time, m.publish_time, m.sequence)
        topic = self._topics[m.channel_id]
        self._r.messages_per_topic[topic] = self._r.messages_per_topic.get(topic, 0) + 1
        self._r.messages_recovered += 1

    def copy(self, f: BinaryIO, size: int) -> None:
        for opcode, body in _records(f, size, self._r):
            if opcode == Opcode.CHUNK:
                try:
                    records = breakup_chunk(Chunk.read(_stream(body)), validate_crc=True)
                except _RECORD_ERRORS:
                    self._r.chunks_corrupt += 1
                    continue
                self._r.chunks_recovered += 1
                for rec in records:
                    self._dispatch(rec)
                continue
            try:
                rec = _parse(opcode, body)
            except _RECORD_ERRORS:
                continue
            if isinstance(rec, Metadata):
                self._w.add_run_metadata(rec.name, rec.metadata)
                self._r.metadata_records += 1
            elif rec is not None:
                self._dispatch(rec)
            if opcode == Opcode.DATA_END:
                return                  # the summary section repeats what we have

    def _dispatch(self, rec: object) -> None:
        if isinstance(rec, Schema):
            self.schema(rec)
        elif isinstance(rec, Channel):
            self.channel(rec)
        elif isinstance(rec, Message):
            self.message(rec)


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


def _rebuild_metadata_yaml(bag_dir: Path, mcap_path: Path) -> None:
    """metadata.yaml of a complete MCAP file, from its summary and channel metadata."""
    import yaml
    with BagReader(mcap_path) as reader:
        chan_meta = reader.channel_metadata()
        topics = []
        for name, info in reader.topics().items():
            meta = chan_meta.get(name, {})
            qos = yaml.safe_load(meta.get('offered_qos_profiles', '') or '') or []
            topics.append((name, info.type, qos, meta.get('topic_type_hash', ''), info.count))
        doc = bag_metadata_doc(mcap_path.name, topics, reader.start_time_ns,
                               reader.end_time_ns)
    write_metadata_yaml(bag_dir, doc)


def repair(bag_dir: str | os.PathLike[str]) -> RepairReport:
    """Make ``bag_dir`` a complete, readable bag again and say what was recovered.

    A complete file with a valid metadata.yaml is left alone; a complete file without
    one gets a rebuilt metadata.yaml; a truncated file is rewritten from its complete
    chunks, the original kept as ``<name>.mcap.corrupt`` (a stale metadata.yaml as
    ``metadata.yaml.orig``). Raises BagError for a missing, empty or foreign file.
    """
    bag = Path(bag_dir).absolute()
    mcap_path = _locate(bag)
    report = RepairReport(bag_dir=bag, mcap_path=mcap_path)
    _check_header(mcap_path)
    if mcap_is_complete(mcap_path):
        try:
            BagReader(bag).close()
            return report
        except BagError:
            pass
        _rebuild_metadata_yaml(bag, mcap_path)
        report.rebuilt_metadata_yaml = True
        return report

    report.was_truncated = True
    report.backup_path = _unique(mcap_path.with_name(mcap_path.name + '.corrupt'))
    size = mcap_path.stat().st_size
    os.rename(mcap_path, report.backup_path)
    stale_meta = bag / METADATA_FILE
    if stale_meta.exists():
        os.rename(stale_meta, _unique(bag / f'{METADATA_FILE}.orig'))
    writer = BagWriter(bag, exist_ok=True, min_free_bytes=size)
    report.mcap_path = writer.mcap_path
    try:
        with report.backup_path.open('rb') as f:
            f.seek(len(MAGIC))
            _Copier(writer, report).copy(f, size)
    finally:
        writer.close()
    report.rebuilt_metadata_yaml = True
    return report


__all__ = ['RepairReport', 'repair']
