"""The loop's messages straight from and to their CDR bytes (raw subscriptions and raw
publishes): the reference window, the odometry, the wrench command and the estimate.

Why: rclpy turns a 50-point MultiDOFJointTrajectory into ~500 Python objects, 2.2 ms
here, longer than a 500 Hz period, so the controller was late for a cycle or two at
every window; building and serialising one took the trajectory node 1.2 ms. Walking the
bytes with struct and numpy takes ~0.1 ms either way. An Odometry (two 36-double
covariances) costs rclpy ~47 us to deserialise and ~25 us to fill and serialise; here
~10 us each. A WrenchStamped costs rclpy ~20 us to deserialise and ~13 us to fill and
serialise, a Float64MultiArray ~20 us to build: small, but in lockstep every microsecond
on the plant -> controller -> plant path is a step per second lost.

The layout is the OMG CDR of ROS 2 (XCDR1, little-endian, the 4-byte encapsulation header
first; every primitive aligned to its size counted from the end of that header; padding
written as zeros, which rclpy leaves uninitialised). Anything that does not parse as a
complete message raises ValueError. ``test_cdr.py`` checks both directions against
rclpy's own (de)serialisation for random messages, and garbage and truncations.
"""
from __future__ import annotations

import struct
from functools import lru_cache

import numpy as np

from auv_common.core.reference import FIELD_NAMES as FIELDS

CDR_LE = b'\x00\x01'          # encapsulation kind CDR, little-endian
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')


class CdrReader:
    """A cursor over one serialized message."""

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[:2] != CDR_LE:
            raise ValueError('not a little-endian CDR message (encapsulation '
                             f'{bytes(data[:2]).hex() or "missing"})')
        self._data = data
        self._pos = 4

    def _align(self, size: int) -> None:
        self._pos += -(self._pos - 4) % size

    def _take(self, size: int) -> int:
        start = self._pos
        if start + size > len(self._data):
            raise ValueError(f'CDR message truncated at byte {start} (needs {size} more)')
        self._pos = start + size
        return start

    def u32(self) -> int:
        self._align(4)
        return _U32.unpack_from(self._data, self._take(4))[0]

    def count(self, min_item_bytes: int) -> int:
        """A sequence length, refused if the rest of the message cannot hold it."""
        n = self.u32()
        if n * min_item_bytes > len(self._data) - self._pos:
            raise ValueError(f'CDR sequence of {n} items does not fit in the message')
        return n

    def time(self) -> int:
        """builtin_interfaces Time or Duration (int32 sec, uint32 nanosec) in ns."""
        self._align(4)
        sec, nsec = _TIME.unpack_from(self._data, self._take(8))
        return sec * 1_000_000_000 + nsec

    def string(self) -> str:
        n = self.count(1)
        if n == 0:
            raise ValueError('CDR string without its terminating NUL')
        start = self._take(n)
        raw = self._data[start:start + n]
        if raw[-1] != 0:
            raise ValueError('CDR string without its terminating NUL')
        # up to the first NUL, as rclpy reads it (a C string)
        return bytes(raw).split(b'\0', 1)[0].decode('utf-8', errors='replace')

    def doubles(self, n: int) -> tuple[float, ...]:
        self._align(8)
        return struct.unpack_from(f'<{n}d', self._data, self._take(8 * n))

    def done(self) -> bool:
        """At the end (but for up to 3 bytes of padding to a 4-byte boundary, which a
        serializer may add after the last field)."""
        return 0 <= len(self._data) - self._pos < 4


_WIDTHS = (3, 4, 3, 3, 3, 3)


def reference_arrays(data: bytes) -> tuple[int, dict[str, np.ndarray]]:
    """(header stamp ns, arrays) of a serialized trajectory_msgs/MultiDOFJointTrajectory:
    per point (rows) the first transform's translation (n, 3) and rotation xyzw (n, 4),
    the first velocity and acceleration (n, 3 each, linear and angular), and
    ``time_from_start`` (n,) in ns; ValueError if a point lacks one of them.

    The first point is walked field by field; when every point has one transform,
    velocity and acceleration (what trajectory_node sends) the points repeat with the
    same stride and numpy reads them all at once, else each point is walked."""
    r = CdrReader(data)
    t0 = r.time()
    r.string()                                  # header.frame_id
    for _ in range(r.count(5)):                 # joint_names
        r.string()
    n = r.count(20)                             # 3 sequence lengths + time_from_start
    rows = np.empty((n, 19))
    times = np.empty(n, dtype=np.int64)
    if n == 0:
        return t0, split_fields(rows, times)
    first = r._pos
    layout = _walk_point(r, rows, times, 0)
    stride = r._pos - first
    rest = len(data) - r._pos
    if layout is not None and stride % 8 == 0 and rest == stride * (n - 1) and \
            _read_regular(data, r._pos, n - 1, stride, layout, rows[1:], times[1:]):
        r._pos = len(data)
    else:
        for i in range(1, n):
            _walk_point(r, rows, times, i)
    if not r.done():
        raise ValueError('CDR message longer than a MultiDOFJointTrajectory')
    return t0, split_fields(rows, times)


def _walk_point(r: CdrReader, rows: np.ndarray, times: np.ndarray, i: int):
    """Read point i into rows[i], times[i]; its layout (offsets from the point's start of
    the three sequence lengths, the three first elements and the time) if each sequence
    has exactly one element, else None."""
    start = r._pos
    offsets, values = [], []
    single = True
    for width in (7, 6, 6):
        count_at = r._pos + (-(r._pos - 4) % 4)
        k = r.count(8 * width)
        items = [(r._pos + (-(r._pos - 4) % 8), r.doubles(width)) for _ in range(k)]
        if not items:
            raise ValueError('reference point needs a transform, a velocity and an '
                             'acceleration')
        single &= k == 1
        offsets += [count_at - start, items[0][0] - start]
        values.extend(items[0][1])
    time_at = r._pos + (-(r._pos - 4) % 4)
    times[i] = r.time()
    rows[i] = values
    return (*offsets, time_at - start) if single else None


def _read_regular(data: bytes, pos: int, n: int, stride: int, layout, rows: np.ndarray,
                  times: np.ndarray) -> bool:
    """Points 1.. with point 0's layout, if each has one element per sequence (False:
    they differ, walk them)."""
    c1, d1, c2, d2, c3, d3, t = layout
    block = np.frombuffer(data, dtype=np.uint8, count=n * stride, offset=pos).reshape(n, stride)
    for c in (c1, c2, c3):
        if not np.all(block[:, c:c + 4].view('<u4') == 1):
            return False
    rows[:, 0:7] = block[:, d1:d1 + 56].view('<f8')
    rows[:, 7:13] = block[:, d2:d2 + 48].view('<f8')
    rows[:, 13:19] = block[:, d3:d3 + 48].view('<f8')
    sec_nsec = block[:, t:t + 8].view('<i4')
    times[:] = sec_nsec[:, 0].astype(np.int64) * 1_000_000_000 + sec_nsec[:, 1].view('<u4')
    return True


def split_fields(rows: np.ndarray, times: np.ndarray) -> dict[str, np.ndarray]:
    """Named column blocks of the (n, 19) point rows, and the times."""
    out, col = {}, 0
    for name, width in zip(FIELDS, _WIDTHS):
        out[name] = rows[:, col:col + width]
        col += width
    out['time_from_start'] = times
    return out


class CdrWriter:
    """Serialises primitives with CDR alignment (zero padding), as rmw_fastrtps does."""

    def __init__(self) -> None:
        self._buf = bytearray(b'\x00\x01\x00\x00')

    def _align(self, size: int) -> None:
        self._buf += bytes(-(len(self._buf) - 4) % size)

    def u32(self, value: int) -> None:
        self._align(4)
        self._buf += _U32.pack(value)

    def time(self, ns: int) -> None:
        sec, nsec = divmod(ns, 1_000_000_000)
        self._align(4)
        self._buf += _TIME.pack(sec, nsec)

    def string(self, text: str) -> None:
        raw = text.encode('utf-8') + b'\0'
        self.u32(len(raw))
        self._buf += raw

    def doubles(self, values) -> None:
        self._align(8)
        self._buf += struct.pack(f'<{len(values)}d', *values)

    def bytes(self) -> bytes:
        return bytes(self._buf)


def reference_bytes(t0_ns: int, dt_ns: int, points, frame_id: str, joint: str) -> bytes:
    """The CDR bytes of the MultiDOFJointTrajectory that messages.reference_message
    builds: ``points`` are frames.reference_fields tuples (translation, rotation xyzw,
    linear and angular velocity, linear and angular acceleration), point i at
    t0 + i dt. Byte for byte what rclpy serialises (test_cdr.py)."""
    w = CdrWriter()
    w.time(t0_ns)
    w.string(frame_id)
    w.u32(1)
    w.string(joint)
    w.u32(len(points))
    for i, (tr, rot, lv, av, la, aa) in enumerate(points):
        w.u32(1)
        w.doubles((*tr, *rot))
        w.u32(1)
        w.doubles((*lv, *av))
        w.u32(1)
        w.doubles((*la, *aa))
        w.time(i * dt_ns)
    return w.bytes()


ZERO_COVARIANCE = (0.0,) * 36


class _KnownStrings:
    """The strings of the loop's fixed-layout messages, parsed once.

    A message of header, strings and then only doubles (Odometry, WrenchStamped) repeats
    the bytes between its stamp and its first double from one message to the next (its
    frame ids do not change). Once those bytes have been parsed, a message that carries
    exactly the same bytes and the same length has exactly the same strings and layout:
    its stamp and doubles are unpacked at their known offsets without walking it (the
    walk, two strings with their checks, was most of a reader's time). Anything else (a
    new frame id, uninitialised padding from another serializer, a truncation) takes the
    full walk, so both paths accept and refuse the same messages (test_cdr.py)."""

    def __init__(self, doubles: struct.Struct) -> None:
        self._doubles = doubles
        self._seen: dict[int, tuple[bytes, tuple[str, ...]]] = {}   # doubles' offset ->

    def lookup(self, data: bytes) -> tuple[int, tuple[str, ...], tuple[float, ...]] | None:
        """(stamp ns, strings, doubles) of ``data`` if its strings are known, else None."""
        at = len(data) - self._doubles.size
        seen = self._seen.get(at)
        if seen is None or not data.startswith(seen[0], _STRINGS_AT) or \
                data[:2] != CDR_LE:
            return None
        sec, nsec = _TIME.unpack_from(data, 4)
        return sec * 1_000_000_000 + nsec, seen[1], self._doubles.unpack_from(data, at)

    def learn(self, data: bytes, doubles_at: int, strings: tuple[str, ...]) -> None:
        """Remember the strings of a message that was walked and accepted."""
        if doubles_at + self._doubles.size != len(data):
            return                          # trailing padding: not the fixed layout
        if len(self._seen) >= 16:           # a stream of ever new frame ids: start over
            self._seen.clear()
        self._seen[doubles_at] = (bytes(data[_STRINGS_AT:doubles_at]), strings)


_STRINGS_AT = 4 + _TIME.size                    # after the encapsulation and the stamp
_ODOMETRY_DOUBLES = struct.Struct('<85d')       # pose, its covariance, twist, its covariance
_WRENCH_DOUBLES = struct.Struct('<6d')
_ODOMETRY_STRINGS = _KnownStrings(_ODOMETRY_DOUBLES)
_WRENCH_STRINGS = _KnownStrings(_WRENCH_DOUBLES)


def odometry_values(data: bytes) -> tuple[int, str, str, tuple[float, ...], tuple[float, ...]]:
    """(stamp ns, frame_id, child_frame_id, pose (x, y, z, qx, qy, qz, qw), twist
    (linear xyz, angular xyz)) of a serialized nav_msgs/Odometry; covariances skipped."""
    known = _ODOMETRY_STRINGS.lookup(data)
    if known is not None:
        stamp, (frame_id, child), values = known
        return stamp, frame_id, child, values[:7], values[43:49]
    r = CdrReader(data)
    stamp = r.time()
    frame_id, child = r.string(), r.string()
    r._align(8)
    doubles_at = r._pos
    values = r.doubles(85)      # pose, its covariance, twist, its covariance: contiguous
    if not r.done():
        raise ValueError('CDR message longer than an Odometry')
    _ODOMETRY_STRINGS.learn(data, doubles_at, (frame_id, child))
    return stamp, frame_id, child, values[:7], values[43:49]


def _stamped_prefix(t_ns: int, strings_then_pad: bytes) -> bytes:
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return CDR_LE + b'\x00\x00' + _TIME.pack(sec, nsec) + strings_then_pad


@lru_cache(maxsize=64)
def _strings_after_stamp(strings: tuple[str, ...]) -> bytes:
    """The bytes after a header stamp of a message whose strings are followed by
    doubles: the strings and the padding to the first double. The writers of the loop's
    fixed-layout messages cache them (their frame ids do not change): a per-message
    CdrWriter spent most of its time aligning."""
    w = CdrWriter()
    w.time(0)
    for text in strings:
        w.string(text)
    w._align(8)
    return w.bytes()[4 + _TIME.size:]


def odometry_bytes(t_ns: int, frame_id: str, child_frame_id: str, pose, twist) -> bytes:
    """A serialized nav_msgs/Odometry with zero covariances (the inverse of
    :func:`odometry_values`)."""
    return (_stamped_prefix(t_ns, _strings_after_stamp((frame_id, child_frame_id)))
            + _ODOMETRY_DOUBLES.pack(*pose, *ZERO_COVARIANCE, *twist, *ZERO_COVARIANCE))


def wrench_values(data: bytes) -> tuple[int, str, tuple[float, ...], tuple[float, ...]]:
    """(stamp ns, frame_id, force xyz, torque xyz) of a serialized
    geometry_msgs/WrenchStamped."""
    known = _WRENCH_STRINGS.lookup(data)
    if known is not None:
        stamp, (frame_id,), values = known
        return stamp, frame_id, values[:3], values[3:]
    r = CdrReader(data)
    stamp = r.time()
    frame_id = r.string()
    r._align(8)
    doubles_at = r._pos
    values = r.doubles(6)
    if not r.done():
        raise ValueError('CDR message longer than a WrenchStamped')
    _WRENCH_STRINGS.learn(data, doubles_at, (frame_id,))
    return stamp, frame_id, values[:3], values[3:]


def wrench_bytes(t_ns: int, frame_id: str, force, torque) -> bytes:
    """A serialized geometry_msgs/WrenchStamped (the inverse of :func:`wrench_values`)."""
    return (_stamped_prefix(t_ns, _strings_after_stamp((frame_id,)))
            + _WRENCH_DOUBLES.pack(*force, *torque))


def float64_multi_array_bytes(label: str, values) -> bytes:
    """A serialized std_msgs/Float64MultiArray with one layout dimension (``label``,
    size = stride = len(values)), data_offset 0 and ``values``."""
    return _multi_array_prefix(label, len(values)) + struct.pack(f'<{len(values)}d', *values)


@lru_cache(maxsize=16)
def _multi_array_prefix(label: str, n: int) -> bytes:
    """Everything of a one-dimension Float64MultiArray but its data (cached: label and
    length are fixed for a law)."""
    w = CdrWriter()
    w.u32(1)                        # layout.dim: one MultiArrayDimension
    w.string(label)
    w.u32(n)                        # size
    w.u32(n)                        # stride
    w.u32(0)                        # layout.data_offset
    w.u32(n)                        # data: n doubles
    w._align(8)                     # even for none: Fast CDR pads an empty array too
    return w.bytes()
