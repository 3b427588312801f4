"""Reads the project's rosbag2 MCAP bags: raw messages in log-time order, topics, run metadata.

A bag is a directory with ``metadata.yaml`` and ``<name>_0.mcap`` (what ``ros2 bag`` and
the recorder write) or a lone ``.mcap`` file. Every problem a user can cause (missing
path, no metadata.yaml, a file cut off by a kill, a file that is not MCAP) is a
``BagError`` with a message that says what to do, never a traceback from a library.

Messages are read a chunk at a time (chunks.py): a damaged chunk is skipped, and
``damaged`` lists it with the messages it held, so what is readable is still read.
"""
from __future__ import annotations

import heapq
import importlib
import os
import struct
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, NamedTuple

import numpy as np
import yaml
from mcap.reader import SeekingReader

from .chunks import (
    MESSAGE_INDEX_HEAD,
    OP_MESSAGE,
    ChunkError,
    chunk_records,
    index_count,
    indexed_counts,
    records_in,
    split_messages,
)

MAGIC = b'\x89MCAP0\r\n'
FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4      # opcode, length, summary_start, offset, crc
METADATA_FILE = 'metadata.yaml'
EPOCH_STAMP_NS = 10**18          # times beyond this (2001) are wall-clock time, not sim time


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
    if meta.get('storage_identifier') != 'mcap' or not isinstance(files, list) or \
            len(files) != 1 or not isinstance(files[0], str):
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


@dataclass(frozen=True)
class DamagedChunk:
    """A chunk that could not be read: where, which log times, why, and how many
    messages of each topic it held (None: its message index is damaged too)."""

    offset: int
    length: int
    start_ns: int
    end_ns: int
    reason: str
    lost: dict[str, int | None] = field(default_factory=dict)

    def describe(self, origin_ns: int = 0) -> str:
        held = ', '.join(f'{t} {"?" if n is None else n}' for t, n in self.lost.items())
        return (f'chunk at byte {self.offset} ({self.length} bytes, log time '
                f'{(self.start_ns - origin_ns) / 1e9:.3f}-{(self.end_ns - origin_ns) / 1e9:.3f}'
                f' s): {self.reason}; skipped ' + (held or 'its messages'))


def lost_per_topic(damaged: Iterable[DamagedChunk]) -> dict[str, int | None]:
    """Messages per topic in damaged chunks (None where a count is not known)."""
    out: dict[str, int | None] = {}
    for chunk in damaged:
        for topic, n in chunk.lost.items():
            known = out.get(topic, 0)
            out[topic] = None if n is None or known is None else known + n
    return out


class BagReader:
    """Random-access reader of one complete bag (directory or lone .mcap).

    Use as a context manager or call ``close()``. Opening checks everything that can be
    checked up front (magic, footer, summary); chunks are checked as they are read, and
    a damaged one is skipped and listed in ``damaged`` (offset -> DamagedChunk).
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.mcap_path, self.bag_dir, self.bag_metadata = find_mcap(path)
        _check_magic(self.mcap_path)
        if not mcap_is_complete(self.mcap_path):
            where = self.bag_dir or self.mcap_path
            raise BagError(f'{self.mcap_path} is truncated (no summary or footer: the '
                           f'recorder was probably killed or could not write); run '
                           f'`auv-bag repair {where}`')
        self._file = self.mcap_path.open('rb')
        self._size = self.mcap_path.stat().st_size
        try:
            self._reader = SeekingReader(self._file)
            header = self._reader.get_header()
            summary = self._reader.get_summary()
        except Exception as exc:    # noqa: BLE001 - whatever a damaged summary makes mcap raise
            self._file.close()
            raise BagError(f'{self.mcap_path}: its summary section is damaged ({exc}); run '
                           f'`auv-bag repair {self.bag_dir or self.mcap_path}`') from None
        if header.profile != 'ros2':
            self._file.close()
            raise BagError(f'{self.mcap_path}: an MCAP file but not a ROS 2 bag '
                           f'(profile {header.profile!r}, expected "ros2")')
        if summary is None:
            self._file.close()
            raise BagError(f'{self.mcap_path}: MCAP file without a summary section; '
                           f'run `auv-bag repair` on it')
        self._summary = summary
        self.damaged: dict[int, DamagedChunk] = {}
        self._topic = {cid: ch.topic for cid, ch in summary.channels.items()}

    # --- context manager --------------------------------------------------------------
    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()

    # --- contents ----------------------------------------------------------------------
    def topics(self) -> dict[str, TopicInfo]:
        """Topic name -> (type, message count as the summary says), in channel order."""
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

    @property
    def chunk_count(self) -> int:
        return len(self._summary.chunk_indexes)

    def metadata(self) -> dict[str, dict[str, str]]:
        """The MCAP Metadata records (run metadata), name -> key/value map; of records
        with one name, the last."""
        try:
            return {m.name: dict(m.metadata) for m in self._reader.iter_metadata()}
        except Exception as exc:    # noqa: BLE001 - what a damaged record makes mcap raise
            raise BagError(f'{self.mcap_path}: corrupt metadata record: {exc}; run '
                           f'`auv-bag repair {self.bag_dir or self.mcap_path}`') from None

    # --- chunks ------------------------------------------------------------------------
    def _chunk(self, index: Any) -> bytes | None:
        """The records of one chunk, or None (and the chunk in ``damaged``)."""
        if index.chunk_start_offset in self.damaged:
            return None
        try:
            self._file.seek(index.chunk_start_offset)
            return chunk_records(self._file.read(index.chunk_length))
        except (ChunkError, OSError, struct.error) as exc:
            self._damaged(index, exc)
            return None

    def _damaged(self, index: Any, why: Exception) -> None:
        """Put the chunk of ``index`` in ``damaged``, with what its message index says it
        held."""
        self.damaged[index.chunk_start_offset] = DamagedChunk(
            index.chunk_start_offset, index.chunk_length, index.message_start_time,
            index.message_end_time, str(why),
            indexed_counts(self._file, index.message_index_offsets, self._topic))

    def _chunk_indexes(self) -> list[Any]:
        return sorted(self._summary.chunk_indexes, key=lambda c: c.chunk_start_offset)

    def verify(self, progress: Callable[[int, int], None] | None = None
               ) -> list[DamagedChunk]:
        """Read every chunk once; the damaged ones (also in ``damaged``)."""
        indexes = self._chunk_indexes()
        for k, index in enumerate(indexes, 1):
            self._chunk(index)
            if progress is not None:
                progress(k, len(indexes))
        return list(self.damaged.values())

    def readable_counts(self) -> dict[str, int | None]:
        """Messages per topic that can be read: the summary's counts less those of the
        damaged chunks found so far (None where that number is not known)."""
        lost = lost_per_topic(self.damaged.values())
        out: dict[str, int | None] = {}
        for topic, info in self.topics().items():
            n = lost.get(topic, 0)
            out[topic] = None if n is None else info.count - n
        return out

    def topic_times(self) -> dict[str, tuple[int, int]]:
        """Topic -> (first, last) log time of its messages, from the message indexes
        (a chunk whose index is unreadable contributes its chunk's time span)."""
        out: dict[str, tuple[int, int]] = {}
        for index in self._chunk_indexes():
            for cid, offset in index.message_index_offsets.items():
                topic = self._topic.get(cid)
                if topic is None:
                    continue
                span = self._index_span(offset, cid)
                if span is None:
                    span = (index.message_start_time, index.message_end_time)
                first, last = out.get(topic, span)
                out[topic] = (min(first, span[0]), max(last, span[1]))
        return out

    def _index_span(self, offset: int, cid: int) -> tuple[int, int] | None:
        n = index_count(self._file, offset, cid)
        if not n:
            return None
        try:
            self._file.seek(offset + MESSAGE_INDEX_HEAD.size)
            entries = np.frombuffer(self._file.read(16 * n), dtype='<u8')
        except (OSError, ValueError):
            return None
        if len(entries) != 2 * n:
            return None
        stamps = entries[0::2]
        return int(stamps.min()), int(stamps.max())

    # --- messages ----------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None,
                 log_time_order: bool = True) -> Iterator[BagMessage]:
        """Every readable message (optionally of ``topics`` only), undecoded, in log-time
        order, or with ``log_time_order`` False in the order they were written (the
        order received: log times in sim time go back when a simulation restarts);
        damaged chunks are skipped (see ``damaged``)."""
        wanted = None if topics is None else set(topics)
        summary = self._summary
        channels = {cid: (ch.topic, summary.schemas[ch.schema_id].name
                          if ch.schema_id in summary.schemas else '')
                    for cid, ch in summary.channels.items()
                    if wanted is None or ch.topic in wanted}
        if not summary.chunk_indexes:
            yield from self._library_messages(channels, log_time_order)
            return
        if not log_time_order:
            for index in self._chunk_indexes():
                for log_time, _order, cid, publish_time, data in self._chunk_messages(
                        index, channels, 0):
                    topic, type_name = channels[cid]
                    yield BagMessage(topic, type_name, log_time, publish_time, data)
            return
        # chunks may overlap in time: a message is yielded once every chunk that starts
        # at or before its log time has been read
        indexes = sorted(summary.chunk_indexes,
                         key=lambda c: (c.message_start_time, c.chunk_start_offset))
        heap: list[tuple[int, int, int, int, bytes]] = []
        k = 0
        while k < len(indexes) or heap:
            while k < len(indexes) and (not heap or indexes[k].message_start_time <= heap[0][0]):
                for item in self._chunk_messages(indexes[k], channels, k << 32):
                    heapq.heappush(heap, item)
                k += 1
            if heap:
                log_time, _order, cid, publish_time, data = heapq.heappop(heap)
                topic, type_name = channels[cid]
                yield BagMessage(topic, type_name, log_time, publish_time, data)

    def _chunk_messages(self, index: Any, channels: Mapping[int, Any], order: int
                        ) -> list[tuple[int, int, int, int, bytes]]:
        """(log time, order, channel, publish time, data) of the messages of one chunk
        on ``channels``, in file order (``order`` counts on from the given number);
        none from a damaged chunk."""
        records = self._chunk(index)
        if records is None:
            return []
        out = []
        try:
            for op, start, end in records_in(records):
                if op != OP_MESSAGE:
                    continue
                if end - start < 22:
                    raise ChunkError('a message record shorter than its header')
                cid, _seq, log_time, publish_time = struct.unpack_from('<HIQQ', records, start)
                if cid in channels:
                    out.append((log_time, order, cid, publish_time, records[start + 22:end]))
                    order += 1
        except ChunkError as exc:
            self._damaged(index, exc)
            return []
        return out

    __iter__ = messages

    def _library_messages(self, channels: dict[int, tuple[str, str]],
                          log_time_order: bool) -> Iterator[BagMessage]:
        """A file without chunk indexes, read by the mcap library."""
        try:
            for _schema, channel, msg in self._reader.iter_messages(
                    log_time_order=log_time_order):
                if channel.id in channels:
                    topic, type_name = channels[channel.id]
                    yield BagMessage(topic, type_name, msg.log_time, msg.publish_time,
                                     msg.data)
        except Exception as exc:    # noqa: BLE001 - whatever damaged data makes mcap raise
            raise BagError(f'{self.mcap_path}: corrupt data: {exc}; run `auv-bag repair '
                           f'{self.bag_dir or self.mcap_path}`') from None

    def messages_by_topic(self, topics: Iterable[str] | None = None,
                          progress: Callable[[int, int], None] | None = None
                          ) -> dict[str, TopicMessages]:
        """Every readable message of ``topics`` (default: all), grouped by topic, each
        topic in log-time order (stable: messages with equal log times keep their file
        order); damaged chunks are skipped (see ``damaged``). ``progress(done, total)``
        is called after each chunk with the messages read.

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
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        total = sum(counts.get(cid, 0) for cid in channels) or 1
        for index in self._chunk_indexes():
            records = self._chunk(index)
            if records is not None:
                try:
                    split_messages(records, channels, data, times)
                except ChunkError as exc:
                    self._damaged(index, exc)
            if progress is not None:
                progress(min(total, sum(len(v) for v in data.values())), total)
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


__all__ = ['EPOCH_STAMP_NS', 'BagError', 'BagMessage', 'BagReader', 'DamagedChunk', 'TopicInfo',
           'TopicMessages', 'decode', 'lost_per_topic',
           'find_mcap', 'load_metadata_yaml', 'mcap_is_complete', 'message_class']
