"""The loop's fixed-layout messages of a whole topic decoded at once with numpy.

A publisher that does not change its frame ids sends Odometry, WrenchStamped and
Float64MultiArray messages whose bytes differ only in the stamp and the doubles. The
messages of a topic are grouped by length; within a group, those whose other bytes
equal one message that the full CDR walk (cdr.py) accepted share its strings and
layout, and their stamps and doubles are read as columns of one array. Every other
message (new frame ids, other string lengths, padding from another serializer) is
walked alone, then tried with rclpy's deserialiser; one that neither accepts is
malformed: counted and left out, never an exception.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from auv_common.core import frames
from auv_common.ros import cdr

_STAMP_AT = 4                   # after the encapsulation header
_PREFIX_AT = _STAMP_AT + 8      # strings and layout start after the stamp


@dataclass
class Decoded:
    """Rows decoded from a topic: ``index`` into its messages, ``stamp_ns`` and
    ``values`` (one row each); ``malformed`` the indices of messages that do not decode;
    ``labels`` the strings of the first decoded message (frame ids, layout label)."""

    index: np.ndarray
    stamp_ns: np.ndarray
    values: np.ndarray
    malformed: list[int] = field(default_factory=list)
    labels: tuple[str, ...] = ()


# One message's decoding: (stamp ns, strings, doubles) or ValueError.
WalkOne = Callable[[bytes], tuple[int, tuple[str, ...], Sequence[float]]]
# Rows of values of a group from its raw doubles (n, k) and its strings.
ToValues = Callable[[np.ndarray, tuple[str, ...]], np.ndarray]


def _decode_topic(data: Sequence[bytes], walk: WalkOne, fallback: WalkOne,
                  to_values: ToValues, stamped: bool = True) -> Decoded:
    """Group by length, read the groups that share a walked message's layout at once,
    walk the rest one by one (``walk``, then ``fallback``). Rows of another width than
    the first decoded one (an estimate of another length) are malformed too."""
    rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []     # index, stamps, values
    malformed: list[int] = []
    labels: dict[int, tuple[str, ...]] = {}         # first index of a layout -> its strings
    for length, members, block in _by_length(data):
        ref = _first_walked(data, members[:8].tolist(), walk, to_values)
        if ref is None:
            rest = members.tolist()
        else:
            ref_row, strings, k = ref
            start = _PREFIX_AT if stamped else 2
            ref_at = int(np.searchsorted(members, ref_row))
            same = np.all(block[:, :2] == block[ref_at, :2], axis=1) & \
                np.all(block[:, start:length - 8 * k] == block[ref_at, start:length - 8 * k],
                       axis=1)
            chosen = block[same]
            labels[int(members[same][0])] = strings
            doubles = np.ascontiguousarray(chosen[:, length - 8 * k:]).view('<f8')
            rows.append((members[same],
                         _stamps(chosen) if stamped else np.zeros(len(chosen), np.int64),
                         to_values(doubles.reshape(len(chosen), k), strings)))
            rest = members[~same].tolist()
        for i in rest:
            try:
                stamp, strings, doubles = _walk_or_fallback(data[i], walk, fallback)
            except _Malformed:
                malformed.append(i)
                continue
            labels.setdefault(i, strings)
            rows.append((np.array([i]), np.array([stamp], dtype=np.int64),
                         to_values(np.array([doubles], dtype=float).reshape(1, -1), strings)))
    return _assemble(rows, malformed, labels[min(labels)] if labels else ())


def _by_length(data: Sequence[bytes]):
    """(length, indices, their bytes as an (n, length) uint8 array) per message length."""
    lengths = np.fromiter(map(len, data), dtype=np.int64, count=len(data))
    if len(data) and np.all(lengths == lengths[0]):         # the usual case: one layout
        yield int(lengths[0]), np.arange(len(data)), np.frombuffer(
            b''.join(data), dtype=np.uint8).reshape(len(data), int(lengths[0]))
        return
    for length in np.unique(lengths).tolist():
        members = np.nonzero(lengths == length)[0]
        yield length, members, np.frombuffer(b''.join([data[i] for i in members.tolist()]),
                                             dtype=np.uint8).reshape(len(members), length)


class _Malformed(Exception):
    pass


def _walk_or_fallback(raw: bytes, walk: WalkOne, fallback: WalkOne):
    try:
        return walk(raw)
    except ValueError:
        pass
    try:
        return fallback(raw)
    except Exception:           # noqa: BLE001  whatever rclpy raises on bad bytes
        raise _Malformed from None


def _assemble(rows, malformed: list[int], labels: tuple[str, ...]) -> Decoded:
    """One Decoded in message order; rows of another width than the first message's are
    malformed."""
    width = min(rows, key=lambda r: r[0][0])[2].shape[1] if rows else 0
    kept = [r for r in rows if r[2].shape[1] == width]
    for r in rows:
        if r[2].shape[1] != width:
            malformed.extend(r[0].tolist())
    if not kept:
        return Decoded(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, width)),
                       sorted(malformed), labels)
    index = np.concatenate([r[0] for r in kept])
    order = np.argsort(index, kind='stable')
    return Decoded(index[order], np.concatenate([r[1] for r in kept])[order],
                   np.concatenate([r[2] for r in kept])[order], sorted(malformed), labels)


def _first_walked(data: Sequence[bytes], members: list[int], walk: WalkOne,
                  to_values: ToValues):
    """(index, strings, number of trailing doubles) of the first of a few members that
    the walk accepts and whose doubles end the message (read at the end, they give the
    walk's values), or None: the group is then walked message by message."""
    for i in members[:8]:
        raw = data[i]
        try:
            _, strings, doubles = walk(raw)
        except ValueError:
            continue
        k = len(doubles)
        at_end = np.frombuffer(raw, dtype='<f8', count=k, offset=len(raw) - 8 * k) \
            if (len(raw) - 8 * k - 4) % 8 == 0 else None
        if at_end is None or not np.array_equal(
                to_values(at_end.reshape(1, k), strings),
                to_values(np.array([doubles], dtype=float).reshape(1, k), strings),
                equal_nan=True):
            return None
        return i, strings, k
    return None


def _stamps(rows: np.ndarray) -> np.ndarray:
    sec_nsec = np.ascontiguousarray(rows[:, _STAMP_AT:_STAMP_AT + 8]).view('<i4')
    return sec_nsec[:, 0].astype(np.int64) * 1_000_000_000 + \
        sec_nsec[:, 1].view('<u4').astype(np.int64)


# --- odometry: (t, eta, eta') in the NED world frame, as messages.odometry_state -----------
def _odometry_walk(raw: bytes):
    stamp, frame_id, child, pose, twist = cdr.odometry_values(raw)
    # pose, its covariance, twist, its covariance: 85 doubles, as on the wire
    return stamp, (frame_id, child), (*pose, *(0.0,) * 36, *twist, *(0.0,) * 36)


def _odometry_deserialized(raw: bytes):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from auv_common.ros.messages import odometry_fields
    f = odometry_fields(deserialize_message(raw, Odometry))
    return f.stamp_ns, (f.frame_id, f.child_frame_id), (
        *f.position, *f.orientation, *(0.0,) * 36, *f.linear, *f.angular, *(0.0,) * 36)


def _odometry_states(doubles: np.ndarray, strings: tuple[str, ...]) -> np.ndarray:
    """(n, 8) rows [eta, eta'] of odometry doubles (n, 85): frames.state_from_odometry,
    after the REP-103 conversion of messages.odometry_fields_ned, on whole columns."""
    frame_id, child = strings
    x, y, z = doubles[:, 0], doubles[:, 1], doubles[:, 2]
    q = [doubles[:, 3], doubles[:, 4], doubles[:, 5], doubles[:, 6]]
    lin = [doubles[:, 43], doubles[:, 44], doubles[:, 45]]
    ang_z = doubles[:, 48]
    if not frames.is_ned(frame_id):
        x, y, z = y, x, -z
        psi_ned = math.pi / 2.0 - frames.quaternion_to_yaw(*q, xp=frames.ARRAY_MATH)
        q = list(frames.yaw_to_quaternion(psi_ned, xp=frames.ARRAY_MATH))
    if not frames.is_frd(child):
        lin = [lin[0], -lin[1], -lin[2]]
        ang_z = -ang_z
    psi = frames.quaternion_to_yaw(*q, xp=frames.ARRAY_MATH)
    eta_dot = frames.rotate_to_world(psi, (lin[0], lin[1], lin[2], ang_z), frames.ARRAY_MATH)
    return np.column_stack([x, y, z, psi, *eta_dot])


def odometry_states(data: Sequence[bytes]) -> Decoded:
    """Odometry messages as rows [eta (4), eta' (4)] in the NED world frame."""
    return _decode_topic(data, _odometry_walk, _odometry_deserialized, _odometry_states)


# --- wrench: (t, FRD body [X, Y, Z, N]) as messages.wrench_vector --------------------------
def _wrench_walk(raw: bytes):
    stamp, frame_id, force, torque = cdr.wrench_values(raw)
    return stamp, (frame_id,), (*force, *torque)


def _wrench_deserialized(raw: bytes):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message
    msg = deserialize_message(raw, WrenchStamped)
    f, m = msg.wrench.force, msg.wrench.torque
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return stamp, (msg.header.frame_id,), (f.x, f.y, f.z, m.x, m.y, m.z)


def _wrench_body(doubles: np.ndarray, strings: tuple[str, ...]) -> np.ndarray:
    sign = np.array([1.0, 1.0, 1.0, 1.0]) if frames.is_frd(strings[0]) else \
        np.array([1.0, -1.0, -1.0, -1.0])          # FLU -> FRD: y and z change sign
    return doubles[:, [0, 1, 2, 5]] * sign


def wrench_commands(data: Sequence[bytes]) -> Decoded:
    """WrenchStamped messages as rows of FRD body [X, Y, Z, N]."""
    return _decode_topic(data, _wrench_walk, _wrench_deserialized, _wrench_body)


# --- alpha_hat: Float64MultiArray data, its layout label ------------------------------------
def _array_walk(raw: bytes):
    r = cdr.CdrReader(raw)
    labels = []
    for _ in range(r.count(13)):           # dims: label, size, stride
        labels.append(r.string())
        r.u32()
        r.u32()
    r.u32()                                # data_offset
    n = r.count(8)
    values = r.doubles(n) if n else ()
    if not r.done() or (n and len(raw) != r._pos):
        raise ValueError('CDR message longer than a Float64MultiArray')
    return 0, tuple(labels[:1]), values


def _array_deserialized(raw: bytes):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    msg = deserialize_message(raw, Float64MultiArray)
    return 0, tuple(d.label for d in msg.layout.dim[:1]), tuple(msg.data)


def estimates(data: Sequence[bytes]) -> Decoded:
    """Float64MultiArray messages as rows (stamps 0: the message has none); one of
    another length than the first decoded one is malformed."""
    return _decode_topic(data, _array_walk, _array_deserialized, lambda d, s: d, stamped=False)


# --- reference windows ------------------------------------------------------------------
@dataclass
class Windows:
    """Valid reference windows sorted by start time (stable: among equal starts, in
    recording order), their samples laid end to end: window w has ``count[w]`` samples
    from ``offset[w]`` on, at absolute times ``t_ns`` with the desired pose, rate and
    acceleration ([x, y, z, psi], world frame). ``malformed``: messages that are no
    valid window (what controller_node refuses too)."""

    start: np.ndarray               # (W,) int64
    end: np.ndarray                 # (W,) int64
    offset: np.ndarray              # (W,)
    count: np.ndarray               # (W,)
    t_ns: np.ndarray                # (P,) int64
    eta: np.ndarray                 # (P, 4)
    eta_dot: np.ndarray             # (P, 4)
    eta_ddot: np.ndarray            # (P, 4)
    malformed: list[int]

    def covering(self, stamps: np.ndarray) -> np.ndarray:
        """Per stamp the last-starting window that covers it, or -1 (the choice of
        analysis.covering_window)."""
        if len(self.start) == 0:
            return np.full(len(stamps), -1, dtype=np.int64)
        j = np.searchsorted(self.start, stamps, side='right') - 1
        late = np.nonzero((j >= 0) & (self.end[np.maximum(j, 0)] < stamps))[0]
        for k in late.tolist():         # rare: the latest window ended before the stamp
            t, w = int(stamps[k]), int(j[k])
            while w >= 0 and self.end[w] < t:
                w -= 1
            j[k] = w
        return j

    def sample(self, stamps: np.ndarray, window: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(eta_d, eta_d', eta_d'') at ``stamps`` (each covered by its ``window``): the
        sample on a grid point, else linearly interpolated, as ReferenceWindow.sample_at."""
        rel = stamps - self.start[window]
        span = int(np.max(self.end - self.start)) + 1 if len(self.start) else 1
        keys_window = np.repeat(np.arange(len(self.start), dtype=np.int64), self.count)
        keys = keys_window * span + (self.t_ns - self.start[keys_window])
        i = np.searchsorted(keys, window * span + rel, side='left')
        exact = self.t_ns[i] == stamps
        prev = np.where(exact, i, i - 1)
        w = np.where(exact, 0.0, (stamps - self.t_ns[prev]) /
                     np.where(exact, 1, self.t_ns[i] - self.t_ns[prev]))[:, None]
        out = []
        for values in (self.eta, self.eta_dot, self.eta_ddot):
            a, b = values[prev], values[i]
            out.append(np.where(exact[:, None], b, a + w * (b - a)))
        yaw_a, yaw_b = self.eta[prev, 3], self.eta[i, 3]
        out[0][:, 3] = np.where(exact, yaw_b, yaw_a + w[:, 0] * _wrap(yaw_b - yaw_a))
        return out[0], out[1], out[2]


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _point_layout(raw: bytes) -> tuple[int, int, int, tuple[int, ...]] | None:
    """(points' start, number of points, stride, offsets in a point of the three
    sequence counts, the three first elements and the time) for a window whose points
    each have one transform, velocity and acceleration; None if its points differ."""
    r = cdr.CdrReader(raw)
    r.time()
    r.string()
    for _ in range(r.count(5)):
        r.string()
    n = r.count(20)
    start = r._pos
    p, offsets = start, []
    for width in (7, 6, 6):                 # count, then its doubles aligned to 8
        offsets.append(p - start)
        p += 4
        p += -(p - 4) % 8
        offsets.append(p - start)
        p += 8 * width
    p += -(p - 4) % 4
    offsets.append(p - start)
    stride = p + 8 - start
    if n == 0 or stride % 8 or start + n * stride != len(raw):
        return None
    return start, n, stride, tuple(offsets)


def _window_rows(fields: dict[str, np.ndarray]):
    """(eta, eta', eta'') rows of a window's fields: frames.reference_lists_from_fields
    on whole columns."""
    tr, rot = fields['translation'], fields['rotation']
    psi = frames.quaternion_to_yaw(rot[..., 0], rot[..., 1], rot[..., 2], rot[..., 3],
                                   xp=frames.ARRAY_MATH)
    eta = np.concatenate([tr, psi[..., None]], axis=-1)
    eta_dot = np.concatenate([fields['linear_velocity'], fields['angular_velocity'][..., 2:]],
                             axis=-1)
    eta_ddot = np.concatenate([fields['linear_acceleration'],
                               fields['angular_acceleration'][..., 2:]], axis=-1)
    return eta, eta_dot, eta_ddot


def _frame_id(raw: bytes) -> str:
    reader = cdr.CdrReader(raw)
    reader.time()
    return reader.string()


def _in_ned(fields: dict[str, np.ndarray], frame_id: str) -> dict[str, np.ndarray]:
    """The fields of windows in ``frame_id`` in NED, as messages.reference_window reads
    them (frames.reference_to_ned on whole columns)."""
    if frames.is_ned(frame_id):
        return fields
    converted = frames.reference_to_ned(frame_id, *(tuple(np.moveaxis(fields[name], -1, 0))
                                                    for name in cdr.FIELDS))
    return {**fields, **{name: np.stack(columns, axis=-1)
                         for name, columns in zip(cdr.FIELDS, converted)}}


def _valid(fields: dict[str, np.ndarray], times: np.ndarray) -> np.ndarray:
    """Per window (leading axis): what messages.reference_window accepts: unit
    quaternions (within 1e-3), finite numbers, strictly increasing times."""
    norm = np.sqrt(np.sum(fields['rotation'] ** 2, axis=-1))
    ok = np.all(np.abs(norm - 1.0) <= 1e-3, axis=-1)
    for name in cdr.FIELDS:
        ok &= np.all(np.isfinite(fields[name]), axis=(-2, -1))
    return ok & np.all(np.diff(times, axis=-1) > 0, axis=-1)


def reference_windows(data: Sequence[bytes]) -> Windows:
    """Reference messages decoded as windows: those of one layout (same length, frame id,
    joint names and point count, one transform, velocity and acceleration per point, as
    the trajectory node sends) at once, any other one by one (cdr.reference_arrays); in
    NED, converted from REP-103 ENU as the controller reads them."""
    pieces: list[tuple[np.ndarray, np.ndarray, tuple[np.ndarray, ...]]] = []  # index, t, rows
    malformed: list[int] = []
    for _length, members, block in _by_length(data):
        rest = members.tolist()
        try:
            layout = _point_layout(data[rest[0]])
        except ValueError:
            layout = None
        if layout is not None:
            same, t_abs, fields = _regular_windows(block, layout)
            ok = _valid(fields, fields['time_from_start'])
            fields = _in_ned(fields, _frame_id(data[rest[0]]))     # one header: one frame
            kept = members[same]
            malformed += kept[~ok].tolist()
            pieces.append((kept[ok], t_abs[ok], tuple(v[ok] for v in _window_rows(fields))))
            rest = members[~same].tolist()
        for i in rest:
            try:
                t0, fields = cdr.reference_arrays(data[i])
            except ValueError:
                malformed.append(i)
                continue
            one = {k: v[None] for k, v in fields.items()}
            if fields['time_from_start'].size == 0 or \
                    not _valid(one, one['time_from_start'])[0]:
                malformed.append(i)
                continue
            pieces.append((np.array([i]), (t0 + fields['time_from_start'])[None],
                           tuple(v for v in _window_rows(_in_ned(one, _frame_id(data[i]))))))
    return _lay_out(pieces, sorted(malformed))


def _regular_windows(block: np.ndarray, layout) -> tuple[np.ndarray, np.ndarray, dict]:
    """Rows of ``block`` (one message each) that share the first one's header and have
    one element per point sequence: (which rows, absolute times (m, n), fields (m, n, .))."""
    start, n, stride, (c1, d1, c2, d2, c3, d3, t) = layout
    same = np.all(block[:, 12:start] == block[0, 12:start], axis=1) & \
        np.all(block[:, :2] == block[0, :2], axis=1)
    points = block[:, start:].reshape(len(block), n, stride)
    for c in (c1, c2, c3):
        same &= np.all(np.ascontiguousarray(points[:, :, c:c + 4]).view('<u4')[..., 0] == 1,
                       axis=1)
    pts = points[same]
    m = len(pts)
    rows = np.concatenate([np.ascontiguousarray(pts[:, :, d:d + 8 * w]).view('<f8')
                           for d, w in ((d1, 7), (d2, 6), (d3, 6))], axis=-1)
    sec_nsec = np.ascontiguousarray(pts[:, :, t:t + 8]).view('<i4')
    rel = sec_nsec[..., 0].astype(np.int64) * 1_000_000_000 + \
        sec_nsec[..., 1].view('<u4').astype(np.int64)
    fields = {k: v.reshape(m, n, -1) if v.ndim == 2 else v.reshape(m, n)
              for k, v in cdr.split_fields(rows.reshape(m * n, 19), rel.reshape(-1)).items()}
    return same, _stamps(block[same])[:, None] + rel, fields


def _lay_out(pieces, malformed: list[int]) -> Windows:
    """Windows of (message indices, times (m, n), rows (m, n, 4) x 3) pieces, sorted by
    message index and then, stably, by start time; samples laid end to end."""
    index = np.concatenate([p[0] for p in pieces]) if pieces else np.zeros(0, np.int64)
    t_list = [row for p in pieces for row in p[1]]
    rows = [[r for p in pieces for r in p[2][k]] for k in range(3)]
    by_index = np.argsort(index, kind='stable')
    starts = np.array([t_list[w][0] for w in by_index.tolist()], dtype=np.int64)
    order = by_index[np.argsort(starts, kind='stable')].tolist()
    count = np.array([len(t_list[w]) for w in order], dtype=np.int64)
    offset = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)

    def joined(items: list[np.ndarray], width: int) -> np.ndarray:
        return np.concatenate([items[w] for w in order]) if order else np.zeros((0, width))

    t = joined(t_list, 0).astype(np.int64).reshape(-1)
    return Windows(start=np.array([t_list[w][0] for w in order], dtype=np.int64),
                   end=np.array([t_list[w][-1] for w in order], dtype=np.int64),
                   offset=offset, count=count, t_ns=t,
                   eta=joined(rows[0], 4), eta_dot=joined(rows[1], 4),
                   eta_ddot=joined(rows[2], 4), malformed=malformed)
