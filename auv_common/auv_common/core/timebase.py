"""Time as integer nanoseconds, the one representation used on the wire and offline.

Simulation time t_k = k * dt is computed as integer nanoseconds and turned into seconds
by a single division, so the nodes and the offline run see bit-identical times.
"""
from __future__ import annotations

NS_PER_S = 1_000_000_000


def seconds(ns: int) -> float:
    """Seconds from integer nanoseconds (one correctly rounded division)."""
    return ns / 1e9


def to_ns(sec: float) -> int:
    """Integer nanoseconds nearest to ``sec`` seconds."""
    return int(round(sec * 1e9))


def stamp_to_ns(stamp) -> int:
    """Integer nanoseconds of a builtin_interfaces Time (or Duration)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_stamp(ns: int, stamp) -> None:
    """Fill a builtin_interfaces Time (or Duration) with ``ns`` nanoseconds."""
    stamp.sec, stamp.nanosec = divmod(int(ns), NS_PER_S)
