"""auv-sim's progress line on a terminal: simulated time, steps per second, time left.

The simulated time is the plant's ``/clock``, read by a subscription of this process
(best effort, the last sample only: it never slows the loop, which does not wait for
it). Shown only when stderr is a terminal; rewritten in place at most twice a second.
"""
from __future__ import annotations

import os
import sys
import time
from typing import Any, TextIO

from auv_common.ros.dds_profile import with_profile

REFRESH_S = 0.5


def format_duration(seconds: float) -> str:
    """'1h02m', '3m05s', '42s'."""
    s = max(0, int(round(seconds)))
    h, rest = divmod(s, 3600)
    m, sec = divmod(rest, 60)
    return f'{h}h{m:02d}m' if h else f'{m}m{sec:02d}s' if m else f'{sec}s'


class SimProgress:
    """The progress line of one DDS run; ``poll()`` from the waiting loop, ``close()``."""

    def __init__(self, domain_id: int, duration_s: float, dt_s: float,
                 stream: TextIO | None = None) -> None:
        import rclpy
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock
        self._stream = stream if stream is not None else sys.stderr
        self._duration, self._dt = duration_s, dt_s
        self._sim_ns: int | None = None
        self._first: tuple[float, int] | None = None       # (wall, sim ns) at first clock
        self._next = 0.0
        self._shown = False
        # the nodes' Fast DDS profile (dds_profile.py) here too: its half-second
        # announcements find the plant's publisher at once also when the first are lost
        os.environ.update(with_profile(os.environ))
        self._context = rclpy.Context()
        rclpy.init(context=self._context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)   # auv-sim handles them
        self._node = rclpy.create_node('auv_sim_progress', context=self._context,
                                       start_parameter_services=False)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.BEST_EFFORT)
        self._node.create_subscription(Clock, '/clock', self._on_clock, qos)
        self._executor = rclpy.executors.SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)

    def _on_clock(self, msg: Any) -> None:
        self._sim_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec

    def poll(self, force: bool = False) -> None:
        """Take the latest clock; rewrite the line if it is time (or ``force``)."""
        self._executor.spin_once(timeout_sec=0.0)
        now = time.monotonic()
        if self._sim_ns is None or (now < self._next and not force):
            return
        self._next = now + REFRESH_S
        if self._first is None:
            self._first = (now, self._sim_ns)
        wall0, sim0 = self._first
        sim_s = self._sim_ns / 1e9
        rate = (sim_s - sim0 / 1e9) / (now - wall0) if now > wall0 else 0.0   # sim s / s
        text = f'auv-sim: sim {sim_s:.1f} / {self._duration:.1f} s'
        if rate > 0:
            left = max(0.0, self._duration - sim_s) / rate
            text += f', {rate / self._dt:.0f} steps/s, ETA {format_duration(left)}'
        self._stream.write('\r' + text.ljust(60))
        self._stream.flush()
        self._shown = True

    def close(self) -> None:
        """The last state on the line, then a newline; the subscription ends."""
        if self._shown:
            self.poll(force=True)
            self._stream.write('\n')
            self._stream.flush()
            self._shown = False
        self._executor.shutdown(timeout_sec=1.0)
        self._node.destroy_node()
        self._context.try_shutdown()


def wanted(quiet: bool, stream: TextIO | None = None) -> bool:
    """A progress line only on a terminal and without --quiet."""
    s = stream if stream is not None else sys.stderr
    return not quiet and bool(getattr(s, 'isatty', lambda: False)())


__all__ = ['SimProgress', 'format_duration', 'wanted']
