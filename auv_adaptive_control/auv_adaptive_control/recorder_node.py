"""Recorder node: the project's topics, received raw, into a rosbag2 MCAP bag.

Raw (``raw=True``) subscriptions hand over the CDR bytes exactly as sent, so nothing is
deserialized and the file holds what was on the wire. A start gate makes the recorder's
subscription to ``gate_topic`` (odom) its "ready" signal: the plant waits for enough
odom subscribers before it steps, so it cannot start before every other topic is
recorded. SIGINT or SIGTERM stop it cleanly: what DDS already delivered is taken, the
MCAP file is finished, metadata.yaml written, exit status 0.

The recorder runs its own wait loop instead of an executor: one wait on every
subscription, then every subscription is emptied with ``take_message`` before the next
wait. An rclpy executor rebuilds its wait set and runs one callback per ``spin_once``
(~0.2 ms of Python per message here, bench/bench_recorder.py); draining after each wake
costs a few microseconds per message. The gate and flush "timers" are deadlines the loop
checks, so the wait set holds only subscriptions and the stop guard condition.
"""
from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from types import FrameType
from typing import Any, Callable, Mapping

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions

from . import qos, topics
from .bag.reader import BagError, message_class
from .bag.writer import BagWriter, message_definition, qos_profile_map, type_hash
from .parameters import NodeParameters, ParamSpec
from .ros_parameters import declare
from .validation import choice

GATE_POLL_S = 0.1       # how often the start gate looks at the graph
GATE_SETTLE_S = 0.5     # after every publisher is matched, so discovery has settled
FLUSH_PERIOD_S = 0.5    # a chunk is never older than this on disk: what a SIGKILL loses
DRAIN_BUDGET_S = 0.5    # at stop, time allowed to take messages DDS already delivered
# History depth of the recorder's subscriptions: deeper than the publishers' 10, so a
# stall of the recorder (~100 ms seen here) at 1 kHz does not overwrite unread samples.
# Depth does not affect QoS matching; reliability and durability come from qos.py.
RECORDER_DEPTH = 200

# QoS each project topic is published with (qos.py): the recorder requests the same
TOPIC_QOS: dict[str, QoSProfile] = {
    topics.ODOM: qos.STATE,
    topics.CMD_WRENCH: qos.COMMAND,
    topics.REFERENCE: qos.REFERENCE,
    topics.REFERENCE_POSE: qos.REFERENCE,
    topics.ALPHA_HAT: qos.ESTIMATE,
    topics.CLOCK: qos.CLOCK,
}


@dataclass(frozen=True)
class RecorderConfig:
    """Validated recorder parameters."""

    bag_dir: str
    topics: tuple[str, ...]
    run_metadata: Mapping[str, Mapping[str, str]]
    gate_topic: str
    loop_reliability: str = 'reliable'


def parse_run_metadata(text: str) -> dict[str, dict[str, str]]:
    """``run_metadata`` JSON: an object of record name -> {key: string value}."""
    try:
        doc = json.loads(text or '{}')
    except json.JSONDecodeError as exc:
        raise ValueError(f'run_metadata must be a JSON object, got {text!r}: {exc}') from None
    if not isinstance(doc, dict):
        raise ValueError(f'run_metadata must be a JSON object, got {type(doc).__name__}')
    for name, record in doc.items():
        if not isinstance(record, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in record.items()):
            raise ValueError(f'run_metadata[{name!r}] must be an object of string values, '
                             f'got {record!r}')
    return doc


def _build(values: Mapping[str, Any]) -> RecorderConfig:
    bag_dir = str(values['bag_dir']).strip()
    if not bag_dir:
        raise ValueError('bag_dir is required: the directory to create for the bag, '
                         'e.g. -p bag_dir:=bags/run1')
    names = tuple(str(t) for t in values['topics'])
    if not names or any(not t for t in names):
        raise ValueError(f'topics must be a non-empty list of topic names, got {list(names)}')
    return RecorderConfig(bag_dir, names, parse_run_metadata(str(values['run_metadata'])),
                          str(values['gate_topic']),
                          choice('loop_reliability', values['loop_reliability'],
                                 topics.LOOP_RELIABILITY))


RECORDER_PARAMETERS: NodeParameters[RecorderConfig] = NodeParameters(
    node_name='recorder',
    specs=(
        ParamSpec('bag_dir', '', 'Bag directory to create; must not exist or be empty',
                  read_only=True),
        # a tuple, not a list: ParamSpec turns list defaults into floats
        ParamSpec('topics', tuple(topics.TYPES),
                  'Topics to record (project topics; relative names resolve in the '
                  'node namespace)', read_only=True),
        ParamSpec('run_metadata', '{}',
                  'JSON object: record name -> {key: string}; each becomes an MCAP '
                  'Metadata record (on the command line quote it as YAML text: '
                  '-p "run_metadata:=\'{...}\'")', read_only=True),
        ParamSpec('gate_topic', topics.ODOM,
                  'Subscribed last, once every other topic has a matched publisher: the '
                  '"recorder ready" signal', read_only=True),
        ParamSpec('loop_reliability', 'reliable', 'reliability the subscriptions request: '
                  'reliable (no message lost while the publishers keep it), or best_effort '
                  '(less CPU for every loop node at high rates; a message can be lost when '
                  'the machine is overloaded)', read_only=True,
                  choices=topics.LOOP_RELIABILITY),
    ),
    build=_build,
)


class _TopicSink:
    """One recorded topic: its subscription callback is the recorder's hot path."""

    def __init__(self, topic: str, type_name: str, writer: BagWriter,
                 register: Callable[[_TopicSink], int]) -> None:
        self.topic = topic
        self.type_name = type_name
        self.channel_id: int | None = None
        self.subscription: Any = None
        self._write = writer.write
        self._register = register

    def on_message(self, data: bytes, info: Mapping[str, Any]) -> None:
        cid = self.channel_id
        if cid is None:                 # first message: publishers are known by now
            cid = self.channel_id = self._register(self)
        received = info['received_timestamp'] or time.time_ns()
        self._write(cid, data, received, info['source_timestamp'] or received)

    def take_all(self) -> int:
        """Write every message DDS holds for this topic; how many were taken."""
        sub = self.subscription
        if sub is None:
            return 0
        taken = 0
        with sub.handle:
            take, cls = sub.handle.take_message, sub.msg_type
            while (item := take(cls, True)) is not None:
                self.on_message(item[0], item[1])
                taken += 1
        return taken


class RecorderNode(Node):
    """Records ``topics`` into ``bag_dir``; see the module docstring for the gate."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self._params = declare(self, RECORDER_PARAMETERS)
        cfg = self._params.core
        self._types = self._resolve_types(cfg.topics)
        for type_name in set(self._types.values()):
            message_class(type_name)    # fail at start, not at the first message
            message_definition(type_name)
            type_hash(type_name)
        gate = self._resolve(cfg.gate_topic, 'gate_topic') if cfg.gate_topic else ''
        self._gate = gate if gate in self._types else None
        self._gate_since: float | None = None
        self._gate_open = self._gate is None
        self._closed = False
        self._wait_set: Any = None
        self._wait_set_subs: tuple[Any, ...] = ()
        # stop requests (signals, from another thread) wake the wait through this
        self._wake_gc = self.create_guard_condition(lambda: None)
        self._writer = BagWriter(cfg.bag_dir)
        try:
            for name, record in cfg.run_metadata.items():
                self._writer.add_run_metadata(name, record)
            self._sinks = {name: _TopicSink(name, t, self._writer, self._register)
                           for name, t in self._types.items()}
            for name in self._sinks:
                if name != self._gate:
                    self._subscribe(name)
            if self._gate is None:
                self._announce_ready()
            # deadlines on the monotonic wall clock: with use_sim_time the ROS clock stands
            # still until the plant publishes /clock, and the plant waits for this gate
            now = time.monotonic()
            self._next_gate_check = now
            self._next_flush = now + FLUSH_PERIOD_S
        except BaseException:
            self._writer.close()        # leave a valid (empty) bag, not a bare header
            raise

    # --- set-up ---------------------------------------------------------------------------
    def _resolve_types(self, names: tuple[str, ...]) -> dict[str, str]:
        """Resolved topic name -> ROS type, for topics of the project graph only."""
        known = {self.resolve_topic_name(k): v for k, v in topics.TYPES.items()}
        out: dict[str, str] = {}
        for name in names:
            resolved = self._resolve(name, 'topics')
            if resolved not in known:
                raise ValueError(f'topics: {name!r} (resolved {resolved}) is not a project '
                                 f'topic; known: {", ".join(sorted(known))}')
            out[resolved] = known[resolved]
        return out

    def _resolve(self, name: str, parameter: str) -> str:
        try:
            return self.resolve_topic_name(name)
        except Exception as exc:        # rclpy raises RuntimeError for an invalid name
            raise ValueError(f'{parameter}: invalid topic name {name!r}: {exc}') from None

    def _qos_key(self, name: str) -> str:
        return next(k for k in topics.TYPES if self.resolve_topic_name(k) == name)

    def _subscribe(self, name: str) -> None:
        sink = self._sinks[name]
        offered = TOPIC_QOS[self._qos_key(name)]
        request = qos.subscription(
            QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(offered.depth, RECORDER_DEPTH),
                       reliability=offered.reliability, durability=offered.durability),
            self._params.core.loop_reliability)
        sink.subscription = self.create_subscription(
            message_class(sink.type_name), name, sink.on_message, request, raw=True)

    def _register(self, sink: _TopicSink) -> int:
        """Channel of ``sink``'s topic, with the QoS and type hash its publishers offer."""
        profiles: list[dict[str, Any]] = []
        hash_: str | None = None
        try:
            infos = [i for i in self.get_publishers_info_by_topic(sink.topic)
                     if i.topic_type == sink.type_name]
        except Exception:               # graph query failing must not lose the message
            infos = []
        for info in infos:
            profiles.append(qos_profile_map(info.qos_profile))
            text = str(info.topic_type_hash)
            if hash_ is None and text.startswith('RIHS01_'):
                hash_ = text
        if not profiles:
            profiles = [qos_profile_map(TOPIC_QOS[self._qos_key(sink.topic)])]
        return self._writer.add_topic(sink.topic, sink.type_name, profiles, hash_)

    # --- the wait loop ---------------------------------------------------------------------
    def wake(self) -> None:
        """Make a running ``spin_once`` return now (safe from another thread)."""
        self._wake_gc.trigger()

    def _recorded_subscriptions(self) -> tuple[Any, ...]:
        return tuple(s.subscription for s in self._sinks.values()
                     if s.subscription is not None)

    def spin_once(self, timeout_s: float = GATE_POLL_S) -> int:
        """Wait up to ``timeout_s`` (less if a deadline is due) for messages, take all
        that are there, run the due deadlines; how many messages were written."""
        subs = self._recorded_subscriptions()
        if self._wait_set is None or subs != self._wait_set_subs:
            self._wait_set = _rclpy.WaitSet(len(subs), 1, 0, 0, 0, 0, self.context.handle)
            self._wait_set_subs = subs
        now = time.monotonic()
        due = self._next_flush if self._gate_open else min(self._next_flush,
                                                          self._next_gate_check)
        wait_s = max(0.0, min(timeout_s, due - now))
        ws = self._wait_set
        ws.clear_entities()
        for sub in subs:
            ws.add_subscription(sub.handle)
        ws.add_guard_condition(self._wake_gc.handle)
        ws.wait(round(wait_s * 1e9))
        taken = sum(sink.take_all() for sink in self._sinks.values())
        now = time.monotonic()
        if now >= self._next_flush:
            self._writer.flush()
            self._next_flush = now + FLUSH_PERIOD_S
        if not self._gate_open and now >= self._next_gate_check:
            self._next_gate_check = now + GATE_POLL_S
            self._check_gate()
        return taken

    # --- start gate -----------------------------------------------------------------------
    def _check_gate(self) -> None:
        waiting = [n for n, s in self._sinks.items() if n != self._gate and (
            self.count_publishers(n) < 1 or s.subscription.get_publisher_count() < 1)]
        if waiting:
            self._gate_since = None
            self.get_logger().info(f'waiting for publishers on {", ".join(waiting)}',
                                   throttle_duration_sec=5.0)
            return
        now = time.monotonic()
        if self._gate_since is None:
            self._gate_since = now
        if now - self._gate_since < GATE_SETTLE_S:
            return
        self._gate_open = True
        self._subscribe(self._gate)
        self._announce_ready()

    def _announce_ready(self) -> None:
        self.get_logger().info(f'recorder ready: recording {len(self._sinks)} topics '
                               f'({", ".join(self._sinks)}) to {self._writer.bag_dir}')

    # --- stop -----------------------------------------------------------------------------
    def received(self) -> int:
        return sum(self._writer.message_counts.values())

    def drain(self, budget_s: float = DRAIN_BUDGET_S) -> None:
        """Take the messages DDS already delivered before the stop, for up to ``budget_s``
        (until three 20 ms waits in a row bring nothing)."""
        self._gate_open = True          # no gate opening now: the run is over
        deadline = time.monotonic() + budget_s
        idle = 0
        while idle < 3 and time.monotonic() < deadline:
            idle = 0 if self.spin_once(timeout_s=0.02) else idle + 1

    def close(self) -> None:
        """Stop taking messages, then finish the bag (MCAP summary, metadata.yaml)."""
        if self._closed:
            return
        self._closed = True
        self._gate_open = True
        for sink in self._sinks.values():
            if sink.subscription is not None:
                self.destroy_subscription(sink.subscription)
                sink.subscription = None
        for sink in self._sinks.values():
            if sink.channel_id is None:  # list every recorded topic, even without messages
                sink.channel_id = self._register(sink)
        self._writer.close()
        counts = ', '.join(f'{t}: {n}' for t, n in self._writer.message_counts.items())
        self.get_logger().info(f'bag closed: {self._writer.bag_dir} ({counts})')


class _StopSignals:
    """SIGINT and SIGTERM request a clean stop: a flag plus a wake-up of the wait.

    rclpy's own handlers are not installed: they shut the context down at once, and the
    messages DDS had already delivered could no longer be taken. A Python handler alone
    runs only when the wait returns, so Python also writes the signal to a
    wake-up pipe, and a helper thread turns that into a guard-condition trigger.
    """

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signum: int | None = None
        self.wake: Callable[[], None] | None = None
        self._r, self._w = os.pipe()
        os.set_blocking(self._w, False)
        self._old_fd = signal.set_wakeup_fd(self._w)
        self._old = {s: signal.signal(s, self._handler) for s in (signal.SIGINT, signal.SIGTERM)}
        threading.Thread(target=self._watch, name='recorder-signals', daemon=True).start()

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        self.signum = signum
        self.event.set()

    def _watch(self) -> None:
        while True:
            try:
                byte = os.read(self._r, 1)
            except OSError:
                return
            if not byte or byte == b'\0':
                os.close(self._r)
                return
            self.event.set()
            wake = self.wake
            if wake is not None:
                try:
                    wake()
                except Exception:       # node already gone: nothing to wake
                    pass

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum else 'shutdown'

    def restore(self) -> None:
        signal.set_wakeup_fd(self._old_fd)
        for s, handler in self._old.items():
            signal.signal(s, handler)
        os.write(self._w, b'\0')        # ends the helper thread
        os.close(self._w)


def main(args: list[str] | None = None) -> None:
    """Run the recorder until SIGINT/SIGTERM; exit status 2 if it refuses to start."""
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:            # e.g. a --ros-args value rcl cannot parse
        print(f'recorder cannot start: {exc}', file=sys.stderr)
        raise SystemExit(2) from None
    stop = _StopSignals()
    node: RecorderNode | None = None
    try:
        try:
            node = RecorderNode()
        except (BagError, ValueError, ParameterException) as exc:
            rclpy.logging.get_logger('recorder').fatal(f'recorder cannot start: {exc}')
            raise SystemExit(2) from None
        stop.wake = node.wake
        while not stop.event.is_set() and rclpy.ok():
            node.spin_once()
        node.get_logger().info(f'stopping on {stop.name}')
        node.drain()
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            try:
                node.close()
            finally:
                node.destroy_node()
        stop.restore()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
