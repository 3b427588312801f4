"""Reads the project's rosbag2 MCAP bags: raw messages in log-time order, topics, run metadata.

A bag is a directory with ``metadata.yaml`` and ``<name>_0.mcap`` (what ``ros2 bag`` and
the recorder write) or a lone ``.mcap`` file. Every problem a user can cause (missing
path, no metadata.yaml, a file cut off by a kill, a file that is not MCAP) is a
``BagError`` with a message that says what to do, never a traceback from a library.
"""
from __future__ import annotations

import importlib
import io
import os
import struct
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, NamedTuple

import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Chunk
from mcap.stream_reader import get_chunk_data_stream

MAGIC = b'\x89MCAP0\r\n'
FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4      # opcode, length, summary_start, offset, crc
METADATA_FILE = 'metadata.yaml'


class BagError(Exception):
    """A bag that cannot be opened or read; ``str()`` is a one-line message for the user."""


class BagMessage(NamedTuple):
    """One recorded message: raw CDR bytes as received, times in integer nanoseconds."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag: its ROS type and how many messages it has."""

    type: str
    count: int


def _check_magic(path: Path) -> None:
    """BagError unless ``path`` starts with the MCAP magic (a foreign file otherwise)."""
    try:
        with path.open('rb') as f:
            head = f.read(len(MAGIC))
    except OSError as exc:
        raise BagError(f'cannot read {path}: {exc.strerror or exc}') from None
    if head != MAGIC:
        raise BagError(f'{path} is not an MCAP file (it does not start with the MCAP magic)')


def mcap_is_complete(path: Path) -> bool:
    """True if the file ends with a footer and the closing magic (finished by its writer).

    A file cut off by SIGKILL has neither; ``repair`` rebuilds it from its complete chunks.
    """
    size = path.stat().st_size
    if size < 2 * len(MAGIC) + FOOTER_RECORD_SIZE:
        return False
    with path.open('rb') as f:
        f.seek(size - len(MAGIC) - FOOTER_RECORD_SIZE)
        tail = f.read()
    return tail[-len(MAGIC):] == MAGIC and tail[0] == 0x02 and \
        struct.unpack_from('<Q', tail, 1)[0] == FOOTER_RECORD_SIZE - 9


def find_mcap(path: str | os.PathLike[str]) -> tuple[Path, Path | None, dict[str, Any] | None]:
    """Resolve a bag path to (mcap file, bag dir or None, parsed metadata.yaml or None)."""
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such bag (neither a directory nor an .mcap file)')
    if p.is_file():
        return p, None, None
    meta_path = p / METADATA_FILE
    if not meta_path.is_file():
        hint = (' (a recorder that was killed leaves none: run `auv-bag repair '
                f'{p}`)') if any(p.glob('*.mcap')) else ''
        raise BagError(f'{p}: not a bag directory, it has no {METADATA_FILE}{hint}')
    meta = load_metadata_yaml(meta_path)
    files = meta.get('relative_file_paths') or []
    if meta.get('storage_identifier') != 'mcap' or len(files) != 1:
        raise BagError(f'{meta_path}: expected storage_identifier mcap and exactly one file, '
                       f'got {meta.get("storage_identifier")!r} and {files!r}')
    mcap_path = p / Path(files[0]).name
    if not mcap_path.is_file():
        raise BagError(f'{p}: {METADATA_FILE} names {files[0]}, which does not exist')
    return mcap_path, p, meta


def load_metadata_yaml(path: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` map of a metadata.yaml, or BagError."""
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BagError(f'{path}: cannot read it as YAML: {exc}') from None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f'{path}: not a rosbag2 metadata file '
                       '(no rosbag2_bagfile_information map)')
    return info


@dataclass
class TopicMessages:
    """Every message of one topic, in log-time order: CDR bytes and times in ns."""

    type: str
    data: list[bytes]
    log_time_ns: np.ndarray          # (n,) int64
    publish_time_ns: np.ndarray      # (n,) int64


_RECORD = struct.Struct('<BQ')                   # opcode, content length
_MESSAGE = struct.Struct('<BQHIQQ')              # ... channel, sequence, log and publish time
_CHUNK_HEAD = struct.Struct('<BQQQQII')          # opcode .. crc, compression name length
OP_MESSAGE, OP_CHUNK = 0x05, 0x06


def _chunk_records(raw: bytes, where: str) -> bytes:
    """The decompressed records of one Chunk record (``raw``, opcode first), by the mcap
    library's own decompression (zstd, lz4 or none)."""
    op, _length, start, end, size, crc, name_len = _CHUNK_HEAD.unpack_from(raw, 0)
    if op != OP_CHUNK:
        raise BagError(f'{where}: the chunk index points at a record that is not a chunk')
    at = _CHUNK_HEAD.size
    compression = raw[at:at + name_len].decode('ascii', errors='replace')
    at += name_len + 8                              # records length, then the records
    chunk = Chunk(compression=compression, data=raw[at:], message_end_time=end,
                  message_start_time=start, uncompressed_crc=crc, uncompressed_size=size)
    try:
        stream, length = get_chunk_data_stream(chunk)
        return stream.read(length)
    except Exception as exc:        # noqa: BLE001  whatever the decompressor raises
        raise BagError(f'{where}: corrupt or unsupported chunk ({compression}): '
                       f'{exc}') from None


class BagReader:
    """Random-access reader of one complete bag (directory or lone .mcap).

    Use as a context manager or call ``close()``. Opening checks everything that can be
    checked up front so that iteration only fails on corruption inside a chunk.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.mcap_path, self.bag_dir, self.bag_metadata = find_mcap(path)
        _check_magic(self.mcap_path)
        if not mcap_is_complete(self.mcap_path):
            where = self.bag_dir or self.mcap_path
            raise BagError(f'{self.mcap_path} is truncated (no summary or footer: the '
                           f'recorder was probably killed); run `auv-bag repair {where}`')
        self._file = self.mcap_path.open('rb')
        try:
            self._reader = SeekingReader(self._file)
            header = self._reader.get_header()
            summary = self._reader.get_summary()
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            self._file.close()
            raise BagError(f'{self.mcap_path}: corrupt MCAP file: {exc}') from None
        if header.profile != 'ros2':
            self._file.close()
            raise BagError(f'{self.mcap_path}: an MCAP file but not a ROS 2 bag '
                           f'(profile {header.profile!r}, expected "ros2")')
        if summary is None:
            self._file.close()
            raise BagError(f'{self.mcap_path}: MCAP file without a summary section; '
                           f'run `auv-bag repair` on it')
        self._summary = summary

    # --- context manager --------------------------------------------------------------
    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()

    # --- contents ----------------------------------------------------------------------
    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> (type, message count), in channel order."""
        stats = self._summary.statistics
        counts = stats.channel_message_counts if stats else {}
        out: dict[str, TopicInfo] = {}
        for cid, ch in self._summary.channels.items():
            schema = self._summary.schemas.get(ch.schema_id)
            type_name = schema.name if schema else ''
            prev = out.get(ch.topic)
            n = counts.get(cid, 0) + (prev.count if prev else 0)
            out[ch.topic] = TopicInfo(type_name, n)
        return out

    def channel_metadata(self) -> dict[str, dict[str, str]]:
        """Topic name -> the channel's metadata (offered_qos_profiles, topic_type_hash)."""
        return {ch.topic: dict(ch.metadata) for ch in self._summary.channels.values()}

    @property
    def message_count(self) -> int:
        stats = self._summary.statistics
        return stats.message_count if stats else 0

    @property
    def start_time_ns(self) -> int:
        stats = self._summary.statistics
        return stats.message_start_time if stats and stats.message_count else 0

    @property
    def end_time_ns(self) -> int:
        stats = self._summary.statistics
        return stats.message_end_time if stats and stats.message_count else 0

    @property
    def duration_ns(self) -> int:
        return self.end_time_ns - self.start_time_ns

    def metadata(self) -> dict[str, dict[str, str]]:
        """The MCAP Metadata records (run metadata), name -> key/value map."""
        try:
            return {m.name: dict(m.metadata) for m in self._reader.iter_metadata()}
        except (McapError, struct.error, ValueError, EOFError) as exc:
            raise BagError(f'{self.mcap_path}: corrupt metadata record: {exc}') from None

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Every message (optionally of ``topics`` only) in log-time order, undecoded."""
        schemas = self._summary.schemas
        try:
            for _schema, channel, msg in self._reader.iter_messages(
                    topics=list(topics) if topics is not None else None,
                    log_time_order=True):
                s = schemas.get(channel.schema_id)
                yield BagMessage(channel.topic, s.name if s else '', msg.log_time,
                                 msg.publish_time, msg.data)
        except (McapError, struct.error, ValueError, EOFError, io.UnsupportedOperation) as exc:
            raise BagError(f'{self.mcap_path}: corrupt data: {exc}') from None

    __iter__ = messages

    def messages_by_topic(self, topics: Iterable[str] | None = None,
                          progress: Callable[[int, int], None] | None = None
                          ) -> dict[str, TopicMessages]:
        """Every message of ``topics`` (default: all), grouped by topic, each topic in
        log-time order (stable: messages with equal log times keep their file order).
        ``progress(done, total)`` is called after each chunk with the messages read.

        Reads the chunks itself, record by record, without making an object per message:
        the analysis of a long bag spent most of its time in the mcap library's per-message
        objects. A file without chunk indexes is read through the library."""
        wanted = None if topics is None else set(topics)
        summary = self._summary
        channels = {cid: ch for cid, ch in summary.channels.items()
                    if wanted is None or ch.topic in wanted}
        if not summary.chunk_indexes and self.message_count:
            return self._grouped(self.messages(wanted))
        data: dict[int, list[bytes]] = {cid: [] for cid in channels}
        times: dict[int, list[int]] = {cid: [] for cid in channels}
        where = str(self.mcap_path)
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        total = sum(counts.get(cid, 0) for cid in channels) or 1
        try:
            for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                self._file.seek(index.chunk_start_offset)
                raw = self._file.read(index.chunk_length)
                records = _chunk_records(raw, where)
                _split_records(records, channels, data, times)
                if progress is not None:
                    progress(min(total, sum(len(v) for v in data.values())), total)
        except (struct.error, OSError, ValueError) as exc:
            raise BagError(f'{where}: corrupt data: {exc}') from None
        out: dict[str, TopicMessages] = {}
        for cid, ch in channels.items():
            schema = summary.schemas.get(ch.schema_id)
            t = np.array(times[cid], dtype=np.int64).reshape(-1, 2)
            order = np.argsort(t[:, 0], kind='stable')
            msgs = data[cid]
            prev = out.get(ch.topic)
            merged = TopicMessages(schema.name if schema else '',
                                   [msgs[i] for i in order.tolist()],
                                   t[order, 0], t[order, 1])
            out[ch.topic] = merged if prev is None else _merge(prev, merged)
        return out

    @staticmethod
    def _grouped(messages: Iterable[BagMessage]) -> dict[str, TopicMessages]:
        rows: dict[str, list[BagMessage]] = {}
        for m in messages:
            rows.setdefault(m.topic, []).append(m)
        return {topic: TopicMessages(ms[0].type_name, [m.data for m in ms],
                                     np.array([m.log_time_ns for m in ms], dtype=np.int64),
                                     np.array([m.publish_time_ns for m in ms], dtype=np.int64))
                for topic, ms in rows.items()}


def _split_records(records: bytes, channels: Mapping[int, Any],
                   data: dict[int, list[bytes]], times: dict[int, list[int]]) -> None:
    """Append the messages of one chunk's records to ``data`` and ``times`` (log and
    publish time, flat) of their channel; other records are skipped.

    One unpack per record reads a message's header whole (a record of another kind
    only uses its opcode and length from it); this loop is most of a long bag's read."""
    pos, end = 0, len(records)
    unpack_message = _MESSAGE.unpack_from
    tail = end - _MESSAGE.size
    while pos < end:
        if pos <= tail:
            op, length, cid, _, log_time, publish_time = unpack_message(records, pos)
        else:                                       # a short last record
            op, length = _RECORD.unpack_from(records, pos)
        start, pos = pos + 31, pos + 9 + length
        if op != OP_MESSAGE:
            continue
        if pos > end or length < 22:
            raise ValueError('a message record runs past the end of its chunk')
        if cid in channels:
            data[cid].append(records[start:pos])
            times[cid] += (log_time, publish_time)


def _merge(a: TopicMessages, b: TopicMessages) -> TopicMessages:
    """Two channels of one topic (a recorder restarted on it) as one, in log-time order."""
    t = np.concatenate([a.log_time_ns, b.log_time_ns])
    order = np.argsort(t, kind='stable')
    data = a.data + b.data
    return TopicMessages(a.type or b.type, [data[i] for i in order.tolist()], t[order],
                         np.concatenate([a.publish_time_ns, b.publish_time_ns])[order])


@lru_cache(maxsize=None)
def message_class(type_name: str) -> Any:
    """The Python class of ROS type ``pkg/msg/Type``.

    Uses rosidl_runtime_py when it is installed (a full ROS install), else imports
    ``pkg.msg`` directly, which is all a pip-installed rclpy offers.
    """
    try:
        from rosidl_runtime_py.utilities import get_message  # type: ignore[import-not-found]
    except ImportError:
        get_message = None
    if get_message is not None:
        try:
            return get_message(type_name)
        except (AttributeError, ModuleNotFoundError, ValueError) as exc:
            raise BagError(f'unknown message type {type_name!r}: {exc}') from None
    parts = type_name.split('/')
    if len(parts) != 3 or not all(parts):
        raise BagError(f'message type {type_name!r} is not of the form pkg/msg/Type')
    pkg, ns, name = parts
    try:
        return getattr(importlib.import_module(f'{pkg}.{ns}'), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f'unknown message type {type_name!r}: {exc}') from None


def decode(type_name: str, raw: bytes) -> Any:
    """Deserialize raw CDR bytes of ``type_name`` into its rclpy message object."""
    from rclpy.serialization import deserialize_message
    return deserialize_message(raw, message_class(type_name))


__all__ = ['BagError', 'BagMessage', 'BagReader', 'TopicInfo', 'TopicMessages', 'decode',
           'find_mcap', 'load_metadata_yaml', 'mcap_is_complete', 'message_class']
