"""The records of an MCAP file read one chunk at a time, so that damage stays local.

A chunk is decompressed and checked against its CRC on its own: a corrupt chunk (bad
compressed bytes, a wrong CRC, records that run past its end) raises ``ChunkError``
with the reason, and the reader or ``repair`` skips it and says what it held (from the
message index records that follow it) instead of failing on the whole file. A scan
without an index (a file cut off by a kill) finds the next chunk after damage by its
header (``find_chunk``).

Pure: struct, zlib and the ``mcap`` library's decompression.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from typing import BinaryIO, Iterator, Mapping

from mcap.records import Chunk
from mcap.stream_reader import get_chunk_data_stream

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, \
    0x05, 0x06
OP_MESSAGE_INDEX, OP_METADATA, OP_DATA_END = 0x07, 0x0C, 0x0F
KNOWN_OPCODES = frozenset(range(0x01, 0x10))
COMPRESSIONS = ('', 'zstd', 'lz4')
MAX_UNCOMPRESSED = 1 << 30      # a chunk header claiming more is not one

RECORD = struct.Struct('<BQ')                    # opcode, content length
MESSAGE = struct.Struct('<BQHIQQ')               # ... channel, sequence, log and publish time
CHUNK_HEAD = struct.Struct('<BQQQQII')           # opcode .. crc, compression name length
MESSAGE_INDEX_HEAD = struct.Struct('<BQHI')      # opcode, length, channel, array bytes


class ChunkError(ValueError):
    """A chunk that cannot be read; ``str()`` says why in a few words."""


@dataclass(frozen=True)
class ChunkHeader:
    """The fixed part of a Chunk record at ``offset``: ``length`` bytes in all."""

    offset: int
    length: int
    start_ns: int
    end_ns: int
    uncompressed_size: int
    crc: int
    compression: str


def parse_chunk_header(head: bytes, offset: int, file_size: int) -> ChunkHeader | None:
    """The chunk header at the start of ``head`` (at ``offset`` of a file of
    ``file_size`` bytes), or None if these bytes cannot be one."""
    if len(head) < CHUNK_HEAD.size:
        return None
    op, length, start, end, size, crc, name_len = CHUNK_HEAD.unpack_from(head, 0)
    if op != OP_CHUNK or start > end or size > MAX_UNCOMPRESSED or name_len > 8:
        return None
    if offset + 9 + length > file_size or length < CHUNK_HEAD.size - 9 + name_len + 8:
        return None
    name = head[CHUNK_HEAD.size:CHUNK_HEAD.size + name_len]
    try:
        compression = name.decode('ascii')
    except UnicodeDecodeError:
        return None
    if compression not in COMPRESSIONS:
        return None
    return ChunkHeader(offset, 9 + length, start, end, size, crc, compression)


def chunk_records(raw: bytes) -> bytes:
    """The records inside one whole Chunk record (``raw``, opcode first), decompressed
    and checked against the chunk's CRC; ChunkError if they cannot be trusted."""
    header = parse_chunk_header(raw, 0, len(raw))
    if header is None:
        raise ChunkError('not a chunk record (damaged header)')
    at = CHUNK_HEAD.size + len(header.compression)
    (data_len,) = struct.unpack_from('<Q', raw, at)
    data = raw[at + 8:at + 8 + data_len]
    if len(data) != data_len:
        raise ChunkError('chunk data cut short')
    chunk = Chunk(compression=header.compression, data=data, message_end_time=header.end_ns,
                  message_start_time=header.start_ns, uncompressed_crc=header.crc,
                  uncompressed_size=header.uncompressed_size)
    try:
        stream, length = get_chunk_data_stream(chunk)      # the mcap library's decompression
        records = stream.read(length)
    except Exception as exc:    # noqa: BLE001 - whatever the decompressor raises
        raise ChunkError(f'{header.compression} data corrupt ({exc})') from None
    if len(records) != header.uncompressed_size:
        raise ChunkError(f'{len(records)} bytes decompressed, the header says '
                         f'{header.uncompressed_size}')
    if header.crc and zlib.crc32(records) != header.crc:
        raise ChunkError('CRC mismatch (the data changed after it was written)')
    return records


def records_in(records: bytes) -> Iterator[tuple[int, int, int]]:
    """(opcode, start, end) of each record in a chunk's records (start: the first byte
    after opcode and length); ChunkError if one runs past the end."""
    pos, end = 0, len(records)
    while pos < end:
        if pos + 9 > end:
            raise ChunkError('a record runs past the end of its chunk')
        op, length = RECORD.unpack_from(records, pos)
        start, pos = pos + 9, pos + 9 + length
        if pos > end:
            raise ChunkError('a record runs past the end of its chunk')
        yield op, start, pos


def split_messages(records: bytes, channels: Mapping[int, object],
                   data: dict[int, list[bytes]], times: dict[int, list[int]]) -> None:
    """Append the messages of one chunk's records to ``data`` and ``times`` (log and
    publish time, flat) of their channel, for the channels of ``channels`` (each with a
    list in both); other records are skipped. ChunkError if a record is malformed: what
    the chunk had added is taken back, so a damaged chunk is left out whole.

    One unpack per record reads a message's header whole (a record of another kind
    only uses its opcode and length from it); this loop is most of a long bag's read."""
    marks = {cid: (len(data[cid]), len(times[cid])) for cid in channels}
    pos, end = 0, len(records)
    unpack_message = MESSAGE.unpack_from
    tail = end - MESSAGE.size
    try:
        while pos < end:
            if pos <= tail:
                op, length, cid, _, log_time, publish_time = unpack_message(records, pos)
            elif pos + 9 <= end:                     # a short last record
                op, length = RECORD.unpack_from(records, pos)
            else:
                raise ChunkError('a record runs past the end of its chunk')
            start, pos = pos + 31, pos + 9 + length
            if pos > end:
                raise ChunkError('a record runs past the end of its chunk')
            if op != OP_MESSAGE:
                continue
            if length < 22:
                raise ChunkError('a message record shorter than its header')
            if cid in channels:
                data[cid].append(records[start:pos])
                times[cid] += (log_time, publish_time)
    except ChunkError:
        for cid, (n_data, n_times) in marks.items():
            del data[cid][n_data:]
            del times[cid][n_times:]
        raise


def message_index_count(raw: bytes) -> tuple[int, int] | None:
    """(channel id, number of messages) of a MessageIndex record (``raw``, opcode
    first), or None if it is not a sound one."""
    if len(raw) < MESSAGE_INDEX_HEAD.size:
        return None
    op, length, channel, array_bytes = MESSAGE_INDEX_HEAD.unpack_from(raw, 0)
    if op != OP_MESSAGE_INDEX or array_bytes % 16 or array_bytes + 6 != length:
        return None
    return channel, array_bytes // 16


def index_count(f: BinaryIO, offset: int, cid: int) -> int | None:
    """Entries of channel ``cid``'s MessageIndex record at ``offset`` of file ``f``
    (None: not a sound record there)."""
    try:
        f.seek(offset)
        found = message_index_count(f.read(MESSAGE_INDEX_HEAD.size))
    except OSError:
        return None
    return found[1] if found is not None and found[0] == cid else None


def indexed_counts(f: BinaryIO, message_index_offsets: Mapping[int, int],
                   topic_of: Mapping[int, str]) -> dict[str, int | None]:
    """Messages per topic of one chunk, from its message index records (a chunk
    index's ``message_index_offsets``); None where a record is damaged."""
    out: dict[str, int | None] = {}
    for cid, offset in message_index_offsets.items():
        topic = topic_of.get(cid, f'channel {cid}')
        n, known = index_count(f, offset, cid), out.get(topic, 0)
        out[topic] = None if n is None or known is None else known + n
    return out


def find_chunk(buf: bytes, start: int, base: int, file_size: int) -> int | None:
    """Offset in ``buf`` (which starts at file offset ``base``) of the first plausible
    chunk header at or after ``start``, or None."""
    pos = buf.find(bytes([OP_CHUNK]), start)
    while pos >= 0:
        if parse_chunk_header(buf[pos:pos + CHUNK_HEAD.size + 8], base + pos,
                              file_size) is not None:
            return pos
        pos = buf.find(bytes([OP_CHUNK]), pos + 1)
    return None


__all__ = ['CHUNK_HEAD', 'COMPRESSIONS', 'ChunkError', 'ChunkHeader', 'KNOWN_OPCODES',
           'MESSAGE', 'MESSAGE_INDEX_HEAD', 'OP_CHANNEL', 'OP_CHUNK', 'OP_DATA_END',
           'OP_FOOTER', 'OP_HEADER', 'OP_MESSAGE', 'OP_MESSAGE_INDEX', 'OP_METADATA',
           'OP_SCHEMA', 'RECORD', 'chunk_records', 'find_chunk', 'index_count',
           'indexed_counts', 'message_index_count', 'parse_chunk_header', 'records_in',
           'split_messages']
