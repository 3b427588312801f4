"""The e-stop on the ROS graph: the controller's two ``estop`` subscriptions, what the
latched (reliable, transient-local) publishers keep, read at a release, and the hold of
the first command after a start (estop.py has the rules, pure).

Two subscriptions so that every publisher matches one: best effort + volatile (any
publisher) and reliable + transient local (a latched publisher's last message reaches a
node started after it). At a release a new transient-local subscription, on a hidden
helper node spun here, receives from each latched publisher what it keeps: one
publisher's ``false`` cannot hide another's ``true``.
"""
from __future__ import annotations

import os
import time
from typing import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import Bool

from auv_common.ros import qos, topics
from auv_common.ros.dds_profile import announcement_period

from .estop import StartupHold

SOURCES = {'estop (best effort)': (qos.ESTOP_ANY, False),
           'estop (transient local)': (qos.ESTOP_LATCHED, True)}
LISTEN_MARGIN_S = 0.5         # estop_listen -1: the announcement period and this margin
READ_S = 2.0                  # a release's bound on matching the latched publishers
READ_SAMPLES_S = 0.5          # ... and, once matched, on their kept samples arriving


def listen_window(estop_listen: float) -> float:
    """Seconds after the start without a command: ``estop_listen``, or for -1 the DDS
    participants' announcement period in force plus LISTEN_MARGIN_S."""
    if estop_listen >= 0.0:
        return estop_listen
    return announcement_period(os.environ) + LISTEN_MARGIN_S


class EstopWatch:
    """``on_message(msg, source, transient)`` for every e-stop message; :meth:`read_latched`
    at a release; :meth:`startup_hold` until the first command may go out;
    ``event_callbacks(source, transient)`` gives each subscription's QoS event callbacks."""

    def __init__(self, node: Node, estop_listen: float,
                 on_message: Callable[[Bool, str, bool], None],
                 event_callbacks: Callable[[str, bool], object]) -> None:
        self._node = node
        listen = listen_window(estop_listen)
        self.startup = StartupHold(until=time.monotonic() + listen, listen=listen)
        self._on_message = on_message
        self.subscriptions = [
            node.create_subscription(Bool, topics.ESTOP, self._callback(name, transient),
                                     profile, event_callbacks=event_callbacks(name, transient))
            for name, (profile, transient) in SOURCES.items()]
        self._latched_sub = self.subscriptions[1]
        self._helper: tuple[Node, SingleThreadedExecutor] | None = None

    def _callback(self, source: str, transient: bool) -> Callable[[Bool], None]:
        def on(msg: Bool) -> None:
            if transient:
                self.startup.sample()
            self._on_message(msg, source, transient)
        return on

    @property
    def topic(self) -> str:
        return self._latched_sub.topic_name

    def latched_publishers(self) -> int:
        """Reliable transient-local e-stop publishers in the graph."""
        return sum(1 for info in self._node.get_publishers_info_by_topic(self.topic)
                   if info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                   and info.qos_profile.reliability == ReliabilityPolicy.RELIABLE)

    def startup_hold(self) -> str | None:
        """Why the first command after the start must wait for the e-stop, or None."""
        startup, now = self.startup, time.monotonic()
        if startup.done:
            return None
        startup.set_matched(self._latched_sub.get_publisher_count(), now)
        startup.in_graph = self.latched_publishers()
        return startup.reason(now)

    def read_latched(self, meanwhile: Callable[[], None], every_s: float
                     ) -> tuple[list[bool], str | None]:
        """What every latched publisher keeps now, and why not all of them could be
        read (or None); blocks up to READ_S, calling ``meanwhile()`` every ``every_s``
        (the safe output goes on)."""
        expected = self.latched_publishers()
        if expected == 0:
            return [], None
        if self._helper is None:
            node = self._node
            helper = rclpy.create_node('_controller_estop_check',
                                       namespace=node.get_namespace(), context=node.context)
            executor = SingleThreadedExecutor(context=node.context)
            executor.add_node(helper)
            self._helper = helper, executor
        helper, executor = self._helper
        values: list[bool] = []
        sub = helper.create_subscription(Bool, self.topic,
                                         lambda m: values.append(bool(m.data)),
                                         qos.ESTOP_PROBE)
        try:
            start, matched_at = time.monotonic(), None
            last_tick = start
            while time.monotonic() - start < READ_S:
                now = time.monotonic()
                if matched_at is None and sub.get_publisher_count() >= expected:
                    matched_at = now
                if matched_at is not None and (
                        len(values) >= expected or now - matched_at > READ_SAMPLES_S):
                    break
                if now - last_tick >= every_s:
                    meanwhile()
                    last_tick = now
                executor.spin_once(timeout_sec=0.01)
            executor.spin_once(timeout_sec=0.0)
            matched = sub.get_publisher_count()
        finally:
            helper.destroy_subscription(sub)
        if matched < expected:
            return values, f'{matched} of {expected} matched within {READ_S:g} s; try again'
        return values, None

    def close(self) -> None:
        if self._helper is not None:
            helper, executor = self._helper
            self._helper = None
            executor.shutdown()
            helper.destroy_node()
