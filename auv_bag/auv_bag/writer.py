"""Writes a ROS 2 Jazzy bag (``metadata.yaml`` + ``<name>_0.mcap``) from raw CDR bytes.

The layout is the one rosbag2's MCAP storage plugin writes in Jazzy (profile ``ros2``,
``ros2msg`` schemas with every nested definition, channel metadata with the offered QoS
and the type hash, metadata.yaml version 9), so ``ros2 bag``, rosbags and the mcap
readers open it. Pure: no rclpy import; QoS profiles arrive as rosbag2 maps (see
``qos_profile_map``, which converts an rclpy QoSProfile by duck typing).

Chunks are small (64 KiB) and flushed to the OS when full or on ``flush()``, so a
SIGKILL loses at most the chunk being filled; ``repair`` recovers the rest.

Before each chunk or metadata record goes out, the writer checks that the disk (and the
process's file size limit, ``ulimit -f``) leaves room to finish the file afterwards: a
summary, the last records, metadata.yaml. When it does not, it stops writing with a
``BagSpaceError`` and ``close()`` still finishes a complete, readable file. A write that
fails anyway (an I/O error, a disk filled by another process) leaves the file as far as
it got, for ``repair``; metadata.yaml then counts only what reached the disk.
"""
from __future__ import annotations

import errno
import json
import os
import re
import resource
import shutil
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml
from mcap.writer import CompressionType, IndexType, Writer

from .reader import METADATA_FILE, BagError

DEFAULT_CHUNK_SIZE = 64 * 1024
DEFAULT_MIN_FREE_BYTES = 100 * 1024 * 1024
# room kept to finish the file after the writer stops: summary, last records, metadata.yaml
RESERVE_BASE_BYTES = 256 * 1024
LIBRARY = 'auv_bag'
_DELIMITER = '=' * 80
_MESSAGE_RECORD_OVERHEAD = 31           # opcode, length, channel, sequence, two times
_PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8',
                         'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string',
                         'wstring'})
# field types of a .msg file, as rosbag2's LocalMessageDefinitionSource finds them
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')

# rmw names of the QoS enums (rmw/qos_string_conversions.c), keyed by their values
_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 5: 'best_available'}


class BagWriteError(BagError, OSError):
    """The bag cannot be written: the directory exists, is unwritable or the disk is full."""


class BagSpaceError(BagWriteError):
    """Writing stopped while there was still room to finish the file (disk nearly full,
    file size limit near)."""


def _reason(exc: OSError) -> str:
    """What an OSError of a write means for the user, in a few words."""
    what = {errno.ENOSPC: 'the disk is full', errno.EFBIG: 'the file size limit is reached',
            errno.EDQUOT: 'the disk quota is exhausted', errno.EIO: 'an I/O error'}
    text = exc.strerror or str(exc)
    return f'{what[exc.errno]} ({text})' if exc.errno in what else text


def file_size_limit() -> int | None:
    """The process's file size limit in bytes (``ulimit -f``), None without one."""
    soft, _hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    return None if soft == resource.RLIM_INFINITY else int(soft)


# --- message definitions and type hashes ----------------------------------------------
def _share_dir(package: str) -> Path:
    """``<prefix>/share/<package>``: ament index first, then this interpreter's prefix.

    The fallback lets a pip-installed venv work even when AMENT_PREFIX_PATH is unset.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(package))
    except Exception:                   # PackageNotFoundError, or no AMENT_PREFIX_PATH
        candidate = Path(sys.prefix) / 'share' / package
        if candidate.is_dir():
            return candidate
        raise BagError(f'message package {package!r} not found: no share/{package} under '
                       f'AMENT_PREFIX_PATH={os.environ.get("AMENT_PREFIX_PATH", "")!r} '
                       f'or {sys.prefix}') from None


def _split_type(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3 and all(parts):
        return parts[0], parts[1], parts[2]
    raise BagError(f'message type {type_name!r} is not of the form pkg/msg/Type')


def _msg_text(type_name: str) -> str:
    pkg, ns, name = _split_type(type_name)
    path = _share_dir(pkg) / ns / f'{name}.msg'
    try:
        return path.read_text()
    except OSError:
        raise BagError(f'no message definition for {type_name}: {path} not found') from None


def _dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if '/' in t else f'{package}/{t}')
    return sorted(deps)                  # rosbag2 uses a std::set: sorted order


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Full ros2msg definition text of ``pkg/msg/Type``, as rosbag2 writes it.

    The root .msg, then every nested type depth-first and once, each after a line of 80
    '=' and a line ``MSG: pkg/Type``.
    """
    seen: set[str] = set()

    def expand(name: str) -> str:
        pkg = _split_type(name)[0]
        text = _msg_text(name)
        out = text
        for dep in _dependencies(text, pkg):
            if dep not in seen:
                seen.add(dep)
                out += f'\n{_DELIMITER}\nMSG: {dep}\n' + expand(dep)
        return out

    return expand(type_name)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """``RIHS01_...`` hash of ``pkg/msg/Type`` from its installed ``<Type>.json``."""
    pkg, ns, name = _split_type(type_name)
    path = _share_dir(pkg) / ns / f'{name}.json'
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise BagError(f'no type hash for {type_name}: cannot read {path}: {exc}') from None
    full = f'{pkg}/{ns}/{name}'
    for entry in doc.get('type_hashes', []):
        if entry.get('type_name') == full:
            return str(entry['hash_string'])
    raise BagError(f'no type hash for {type_name} in {path}')


# --- QoS --------------------------------------------------------------------------------
def _duration_map(value: Any) -> dict[str, int]:
    ns = value if isinstance(value, int) else int(value.nanoseconds)
    sec, nsec = divmod(ns, 1_000_000_000)
    return {'sec': sec, 'nsec': nsec}


def qos_profile_map(profile: Any) -> dict[str, Any]:
    """rosbag2 (metadata version 9) map of an rclpy QoSProfile, keys in rosbag2's order.

    Duck-typed so this module needs no rclpy; an infinite duration (2**63-1 ns) becomes
    ``{sec: 9223372036, nsec: 854775807}``, rmw's RMW_DURATION_INFINITE.
    """
    return {
        'history': _HISTORY.get(int(profile.history), 'unknown'),
        'depth': int(profile.depth),
        'reliability': _RELIABILITY.get(int(profile.reliability), 'unknown'),
        'durability': _DURABILITY.get(int(profile.durability), 'unknown'),
        'deadline': _duration_map(profile.deadline),
        'lifespan': _duration_map(profile.lifespan),
        'liveliness': _LIVELINESS.get(int(profile.liveliness), 'unknown'),
        'liveliness_lease_duration': _duration_map(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def _dump_yaml(data: Any) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


# --- the writer -------------------------------------------------------------------------
class _Topic:
    __slots__ = ('name', 'type_name', 'qos', 'type_hash', 'count', 'durable', 'sequence')

    def __init__(self, name: str, type_name: str, qos: list[dict[str, Any]],
                 type_hash_: str) -> None:
        self.name, self.type_name, self.qos, self.type_hash = name, type_name, qos, type_hash_
        self.count = 0              # handed to the MCAP writer
        self.durable = 0            # of those, in chunks the OS has accepted
        self.sequence = 0


def _check_target(bag_dir: Path, exist_ok: bool, min_free_bytes: int) -> None:
    """Refuse at start what would fail later: a used directory, no permission, a full disk."""
    if bag_dir.exists():
        if not bag_dir.is_dir():
            raise BagWriteError(f'bag path {bag_dir} exists and is not a directory')
        if not exist_ok and any(bag_dir.iterdir()):
            raise BagWriteError(f'bag directory {bag_dir} exists and is not empty; '
                                'choose a new bag_dir (a bag is never overwritten)')
    ancestor = bag_dir
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise BagWriteError(f'cannot write bag {bag_dir}: {ancestor} is not a directory')
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise BagWriteError(f'cannot write bag {bag_dir}: {ancestor} is not writable')
    free = shutil.disk_usage(ancestor).free
    if free < min_free_bytes:
        raise BagWriteError(f'cannot write bag {bag_dir}: only {free / 2**20:.1f} MiB free '
                            f'on its disk, need at least {min_free_bytes / 2**20:.1f} MiB')


class BagWriter:
    """One rosbag2 MCAP bag being written: ``add_topic``, ``write`` raw CDR, ``close``.

    Parameters
    ----------
    bag_dir
        Directory to create; the file is ``<bag_dir>/<basename>_0.mcap``.
    chunk_size
        Bytes of messages per chunk; a full chunk is compressed and flushed to the OS.
    min_free_bytes
        Refuse to start with less free disk space than this.
    exist_ok
        Accept an existing non-empty directory (used by ``repair``); the .mcap file
        itself is never overwritten.
    """

    def __init__(self, bag_dir: str | os.PathLike[str], *,
                 chunk_size: int = DEFAULT_CHUNK_SIZE,
                 min_free_bytes: int = DEFAULT_MIN_FREE_BYTES,
                 exist_ok: bool = False, library: str = LIBRARY) -> None:
        self.bag_dir = Path(bag_dir).absolute()
        if not self.bag_dir.name:
            raise BagWriteError(f'bag_dir {bag_dir!r} has no base name')
        _check_target(self.bag_dir, exist_ok, min_free_bytes)
        self.file_name = f'{self.bag_dir.name}_0.mcap'
        self.mcap_path = self.bag_dir / self.file_name
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
            self._stream = open(self.mcap_path, 'xb')   # 'x': never overwrite a bag
        except OSError as exc:
            raise BagWriteError(f'cannot create bag file {self.mcap_path}: '
                                f'{exc.strerror or exc}') from None
        self._chunk_size = chunk_size
        self._size_limit = file_size_limit()
        # mcap's own size trigger is set out of the way: our write() finalizes chunks
        # and also flushes the stream, which mcap's automatic finalization does not.
        self._mcap = Writer(self._stream, chunk_size=4 * chunk_size + 1024 * 1024,
                            compression=CompressionType.ZSTD, index_types=IndexType.ALL)
        self._schemas: dict[str, int] = {}
        self._topics: dict[int, _Topic] = {}
        self._pending = 0
        self._start_ns: int | None = None
        self._end_ns = 0
        self._durable_end_ns = 0
        self._schema_bytes = 0
        self._chunks = 0
        self._records = 0
        self._closed = False
        self.stopped: BagWriteError | None = None   # why writing stopped, if it did
        self._broken = False            # a write failed: the file ends where it got
        self._guarded(lambda: (self._mcap.start(profile='ros2', library=library),
                               self._stream.flush()))   # header on disk: a kill leaves an MCAP

    # --- room on the disk -----------------------------------------------------------------
    def _reserve(self) -> int:
        """Bytes kept to finish the file: the chunk being filled, the summary (schemas,
        channels, an index entry per chunk and record) and the last records."""
        return (RESERVE_BASE_BYTES + 2 * self._pending + 2 * self._schema_bytes
                + 400 * len(self._topics) + 200 * (self._chunks + self._records))

    def room(self) -> tuple[int, str]:
        """Bytes that can still be written to the file, and what bounds them."""
        st = os.fstatvfs(self._stream.fileno())
        free = st.f_bavail * st.f_frsize
        if self._size_limit is None or free <= self._size_limit - self._stream.tell():
            return free, f'the disk of {self.bag_dir} has {free / 2**20:.1f} MiB free'
        left = self._size_limit - self._stream.tell()
        return left, (f'the file size limit (ulimit -f) of {self._size_limit / 2**20:.1f} '
                      f'MiB is {max(left, 0) / 2**20:.1f} MiB away')

    def _check_room(self, size: int) -> None:
        """BagSpaceError, and writing stopped, unless ``size`` bytes fit with the reserve."""
        if self.stopped is not None:
            raise self.stopped
        left, why = self.room()
        if left < size + self._reserve():
            self.stopped = BagSpaceError(
                f'stopped writing {self.mcap_path.name}: {why}; the rest is kept to '
                'finish the file')
            raise self.stopped

    def _guarded(self, write: Any, finishing: bool = False) -> Any:
        """Run ``write``; an OSError stops writing for good (BagWriteError with the
        reason): the file is left as far as it got, for ``repair``. Once writing has
        stopped only ``finishing`` writes (the last records, the summary) go out."""
        if self.stopped is not None and not (finishing and not self._broken):
            raise self.stopped
        try:
            return write()
        except OSError as exc:
            self._broken = True
            self.stopped = BagWriteError(f'writing {self.mcap_path} failed: {_reason(exc)}')
            raise self.stopped from None

    # --- set-up ---------------------------------------------------------------------------
    def add_topic(self, topic: str, type_name: str,
                  offered_qos_profiles: Sequence[Mapping[str, Any]] | str | None = None,
                  topic_type_hash: str | None = None, *,
                  definition: str | None = None) -> int:
        """Register a channel; returns its id for ``write``.

        ``offered_qos_profiles`` is a list of rosbag2 QoS maps (``qos_profile_map``) or
        that list already as YAML text; ``topic_type_hash`` defaults to the installed
        hash, ``definition`` to the installed .msg files (``repair`` passes the
        original's).
        """
        if type_name not in self._schemas:
            text = definition if definition is not None else message_definition(type_name)
            self._schemas[type_name] = self._mcap.register_schema(
                type_name, 'ros2msg', text.encode())
            self._schema_bytes += len(text)
        if isinstance(offered_qos_profiles, str):
            qos_yaml = offered_qos_profiles
            qos = yaml.safe_load(qos_yaml) or []
        else:
            qos = [dict(p) for p in (offered_qos_profiles or [])]
            qos_yaml = _dump_yaml(qos) if qos else ''
        hash_ = type_hash(type_name) if topic_type_hash is None else topic_type_hash
        cid = self._mcap.register_channel(
            topic, 'cdr', self._schemas[type_name],
            {'offered_qos_profiles': qos_yaml, 'topic_type_hash': hash_})
        self._topics[cid] = _Topic(topic, type_name, qos, hash_)
        return cid

    def add_run_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP Metadata record ``name`` (e.g. the run's parameters)."""
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise ValueError(f'run metadata {name!r}: keys and values must be strings; '
                             f'bad entries: {bad}')
        self._check_room(len(name) + sum(len(k) + len(v) + 8 for k, v in data.items()))
        self._write_metadata(name, data)

    def _write_metadata(self, name: str, data: Mapping[str, str],
                        finishing: bool = False) -> None:
        self._guarded(lambda: (self._mcap.add_metadata(name, dict(data)),
                               self._stream.flush()), finishing)
        self._records += 1

    # --- hot path -------------------------------------------------------------------------
    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int,
              sequence: int | None = None) -> None:
        """Append one message: ``data`` are the CDR bytes exactly as received."""
        if self.stopped is not None:
            raise self.stopped
        t = self._topics[channel_id]
        t.count += 1
        t.sequence = t.sequence + 1 if sequence is None else sequence
        self._mcap.add_message(channel_id, log_time_ns, data, publish_time_ns, t.sequence)
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        if log_time_ns > self._end_ns:
            self._end_ns = log_time_ns
        self._pending += len(data) + _MESSAGE_RECORD_OVERHEAD
        if self._pending >= self._chunk_size:
            self.flush()

    def flush(self) -> None:
        """Close the chunk being filled and hand it to the OS (survives a SIGKILL)."""
        if self._pending and not self._closed:
            self._check_room(self._pending)
            self._guarded(self._mcap.flush)
            self._pending = 0
            self._chunks += 1
            self._mark_durable()

    def _mark_durable(self) -> None:
        for t in self._topics.values():
            t.durable = t.count
        self._durable_end_ns = self._end_ns

    # --- results --------------------------------------------------------------------------
    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written per topic so far."""
        return self._per_topic(lambda t: t.count)

    @property
    def durable_counts(self) -> dict[str, int]:
        """Messages per topic in chunks the OS has accepted (all of them once closed)."""
        return self._per_topic(lambda t: t.durable)

    @property
    def end_time_ns(self) -> int:
        """The latest log time handed to the writer (0: none)."""
        return self._end_ns

    def _per_topic(self, count: Any) -> dict[str, int]:
        out: dict[str, int] = {}
        for t in self._topics.values():
            out[t.name] = out.get(t.name, 0) + count(t)
        return out

    @property
    def closed(self) -> bool:
        return self._closed

    def bag_metadata(self, custom_data: Mapping[str, str] | None = None) -> dict[str, Any]:
        """The metadata.yaml document of what is in the file (what reached the disk)."""
        topics = [(t.name, t.type_name, t.qos, t.type_hash, t.durable)
                  for t in self._topics.values()]
        return bag_metadata_doc(self.file_name, topics, self._start_ns or 0,
                                self._durable_end_ns, custom_data)

    def close(self, final_records: Mapping[str, Mapping[str, str]] | None = None,
              custom_data: Mapping[str, str] | None = None) -> None:
        """Write ``final_records`` (metadata records, within the room kept for them),
        finish the MCAP file (summary, footer), then write metadata.yaml with
        ``custom_data``. Idempotent. After a failed write the file is not finished (it
        is left for ``repair``); metadata.yaml is still written if the disk allows, and
        BagWriteError is raised."""
        if self._closed:
            return
        self._closed = True
        try:
            if not self._broken:        # what the reserve was kept for
                for name, record in (final_records or {}).items():
                    self._write_metadata(name, record, finishing=True)
                self._guarded(lambda: (self._mcap.finish(), self._stream.flush(),
                                       os.fsync(self._stream.fileno())), finishing=True)
                self._mark_durable()
        finally:
            try:
                self._stream.close()
            except OSError:             # the buffer could not go out: the file is cut there
                self._broken = True
            try:
                write_metadata_yaml(self.bag_dir, self.bag_metadata(custom_data))
            except OSError as exc:
                if not self._broken:
                    raise BagWriteError(f'cannot write {self.bag_dir / METADATA_FILE}: '
                                        f'{_reason(exc)}') from None
        if self._broken:
            raise self.stopped or BagWriteError(f'writing {self.mcap_path} failed')

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def bag_metadata_doc(file_name: str,
                     topics: Sequence[tuple[str, str, list[dict[str, Any]], str, int]],
                     start_ns: int, end_ns: int,
                     custom_data: Mapping[str, str] | None = None) -> dict[str, Any]:
    """metadata.yaml (version 9) of a one-file bag; ``topics`` are
    (name, type, offered QoS maps, type hash, message count); ``custom_data`` string
    pairs (what the recorder lost, for one)."""
    total = sum(t[4] for t in topics)
    start = start_ns if total else 0
    duration = max(end_ns - start_ns, 0) if total else 0
    return {'rosbag2_bagfile_information': {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [{
            'topic_metadata': {
                'name': name,
                'type': type_name,
                'serialization_format': 'cdr',
                'offered_qos_profiles': list(qos),
                'type_description_hash': hash_,
            },
            'message_count': count,
        } for name, type_name, qos, hash_, count in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{
            'path': file_name,
            'starting_time': {'nanoseconds_since_epoch': start},
            'duration': {'nanoseconds': duration},
            'message_count': total,
        }],
        'custom_data': {str(k): str(v) for k, v in (custom_data or {}).items()},
        'ros_distro': 'jazzy',
    }}


def write_metadata_yaml(bag_dir: Path, doc: Mapping[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (temp file + rename): never half a file."""
    path = bag_dir / METADATA_FILE
    tmp = bag_dir / f'.{METADATA_FILE}.tmp'
    tmp.write_text(_dump_yaml(dict(doc)))
    os.replace(tmp, path)
    return path


__all__ = ['BagSpaceError', 'BagWriteError', 'BagWriter', 'DEFAULT_CHUNK_SIZE',
           'DEFAULT_MIN_FREE_BYTES', 'bag_metadata_doc', 'file_size_limit',
           'message_definition', 'qos_profile_map', 'type_hash', 'write_metadata_yaml']
