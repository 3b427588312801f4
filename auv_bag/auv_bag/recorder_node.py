"""Recorder node: topics of the graph, received raw, into a rosbag2 MCAP bag.

Raw (``raw=True``) subscriptions hand over the CDR bytes exactly as sent, so nothing is
deserialized and the file holds what was on the wire. Nothing waits for anything: the
loop topics (types known) are subscribed at once, so a plant that waits for the
recorder's odometry subscription can start; every ``rescan_period`` the graph is read
again and each new topic that ``topics`` selects is subscribed with its discovered type
and a QoS its publishers can match (best effort for a best-effort publisher,
transient local when every publisher is, so a latched e-stop is caught). A topic whose
publishers change what they offer is subscribed anew. With or without /clock.

Three threads. This one takes messages off DDS: one wait on every subscription, then
every subscription is emptied with ``take_message`` into the writer's queue (an rclpy
executor would run one callback per ``spin_once``, ~0.2 ms of Python per message,
bench/bench_recorder.py). The bag writer thread (bag.writer_thread) writes, compresses
and flushes; its queue is bounded in memory and a message that does not fit is counted
lost, never waited for. The parameter reader thread (parameter_snapshot) reads the
parameters of every node in the namespace and writes them as metadata.

What is lost is counted per topic (the middleware's message-lost events, gaps in the
publication sequence numbers, a full queue), logged (throttled) and written at the end
as the ``auv_recording`` metadata record. SIGINT or SIGTERM stop cleanly: what DDS
already delivered is taken, the MCAP file is finished, metadata.yaml written, exit 0.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import sys
import threading
import time
from dataclasses import dataclass
from types import FrameType
from typing import Any, Callable, Mapping

import rclpy
from rclpy.event_handler import QoSSubscriptionEventType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.validation import choice, finite_scalar
from auv_common.ros import qos, topics
from auv_common.ros.ros_parameters import declare

from . import __version__
from .parameter_snapshot import ParameterSnapshotReader, Snapshot, own_parameters
from .reader import BagError, message_class
from .recorder_core import (
    RELIABLE_VOLATILE,
    RequestedQos,
    TopicLoss,
    TopicSelection,
    loss_summary,
    recording_record,
    requested_qos,
)
from .writer import BagWriter, message_definition, qos_profile_map, type_hash
from .writer_thread import ThreadedBagWriter

WAIT_S = 0.1            # longest wait of the loop: how soon a stop request is seen
DRAIN_BUDGET_S = 0.5    # at stop, time allowed to take messages DDS already delivered
RUN_RECORD = 'auv_run'
PARAMETERS_RECORD = 'auv_node_parameters'            # node short name -> JSON values
PARAMETERS_FQN_RECORD = 'auv_node_parameters_fqn'    # fully qualified name -> JSON values
RECORDING_RECORD = 'auv_recording'                   # topic -> JSON counts of loss


@dataclass(frozen=True)
class RecorderConfig:
    """Validated recorder parameters."""

    bag_dir: str
    topics: tuple[str, ...]
    run_metadata: Mapping[str, Mapping[str, str]]
    loop_reliability: str = 'reliable'
    history_depth: int = 1000
    queue_limit_mb: int = 256
    rescan_period: float = 0.5
    read_parameters: bool = True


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


def _bounded_int(name: str, value: Any, low: int, high: int) -> int:
    v = int(value)
    if not low <= v <= high:
        raise ValueError(f'{name} must be within [{low}, {high}], got {v}')
    return v


def _build(values: Mapping[str, Any]) -> RecorderConfig:
    bag_dir = str(values['bag_dir']).strip()
    if not bag_dir:
        raise ValueError('bag_dir is required: the directory to create for the bag, '
                         'e.g. -p bag_dir:=bags/run1')
    names = tuple(str(t).strip() for t in values['topics'])
    if not names or any(not t for t in names):
        raise ValueError(f'topics must be a non-empty list of topic names or patterns, '
                         f'got {list(names)}')
    return RecorderConfig(
        bag_dir, names, parse_run_metadata(str(values['run_metadata'])),
        choice('loop_reliability', values['loop_reliability'], topics.LOOP_RELIABILITY),
        _bounded_int('history_depth', values['history_depth'], *DEPTH_RANGE),
        _bounded_int('queue_limit_mb', values['queue_limit_mb'], *QUEUE_MB_RANGE),
        finite_scalar('rescan_period', values['rescan_period'], low=RESCAN_RANGE[0],
                      high=RESCAN_RANGE[1]),
        bool(values['read_parameters']))


DEPTH_RANGE = (10, 100_000)
QUEUE_MB_RANGE = (1, 16_384)
RESCAN_RANGE = (0.05, 10.0)

RECORDER_PARAMETERS: NodeParameters[RecorderConfig] = NodeParameters(
    node_name='recorder',
    specs=(
        ParamSpec('bag_dir', '', 'Bag directory to create; must not exist or be empty',
                  read_only=True),
        # a tuple, not a list: ParamSpec turns list defaults into floats
        ParamSpec('topics', topics.RECORDED_BY_DEFAULT,
                  'Topics to record: names or glob patterns (* also matches /); relative '
                  'ones resolve in the node namespace, "/*" is every topic', read_only=True),
        ParamSpec('run_metadata', '{}',
                  'JSON object: record name -> {key: string}; each becomes an MCAP '
                  'Metadata record (on the command line quote it as YAML text: '
                  '-p "run_metadata:=\'{...}\'")', read_only=True),
        ParamSpec('loop_reliability', 'reliable', 'reliable: request reliable delivery '
                  'wherever the publishers offer it (nothing lost while they keep it); '
                  'best_effort: never ask for retransmission (less CPU for the publishers; '
                  'a message can be lost when the machine is overloaded)', read_only=True,
                  choices=topics.LOOP_RELIABILITY),
        ParamSpec('history_depth', 1000, 'Messages each subscription holds for the '
                  'recorder between two takes', read_only=True, low=DEPTH_RANGE[0],
                  high=DEPTH_RANGE[1]),
        ParamSpec('queue_limit_mb', 256, 'Memory for messages taken but not yet written '
                  '(MiB); a message beyond it is counted lost, the recorder never waits '
                  'for the disk', read_only=True, low=QUEUE_MB_RANGE[0],
                  high=QUEUE_MB_RANGE[1]),
        ParamSpec('rescan_period', 0.5, 'Seconds between two looks at the graph for new '
                  'topics and publishers', read_only=True, low=RESCAN_RANGE[0],
                  high=RESCAN_RANGE[1]),
        ParamSpec('read_parameters', True, 'Read the parameters of every node in the '
                  'namespace into the bag metadata', read_only=True),
    ),
    build=_build,
)


def _qos_names(profile: Any) -> tuple[str, str]:
    m = qos_profile_map(profile)
    return m['reliability'], m['durability']


class _RecordedTopic:
    """One recorded topic: its subscription, its channel and its loss accounting."""

    def __init__(self, name: str, type_name: str, expected: RequestedQos) -> None:
        self.name = name
        self.type_name = type_name
        self.expected = expected        # what its publishers offer, before any is seen
        self.subscription: Any = None
        self.requested: RequestedQos | None = None
        self.loss = TopicLoss()
        self.registered = False
        self.single_publisher = False
        self.lost_event: Any = None


def _serve(srv) -> None:
    """Answer one pending request of ``srv`` as rclpy's executors do (the parameter
    services' callbacks are plain functions)."""
    with srv.handle:
        request, header = srv.handle.service_take_request(srv.srv_type.Request)
    if header is not None:
        srv.send_response(srv.callback(request, srv.srv_type.Response()), header)


class RecorderNode(Node):
    """Records the topics ``topics`` selects into ``bag_dir``; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self._params = declare(self, RECORDER_PARAMETERS)
        cfg = self._params.core
        self._selection = TopicSelection.build(cfg.topics, self._resolve, self.get_namespace())
        self._topics: dict[str, _RecordedTopic] = {}
        self._refused: set[str] = set()       # selected topics whose type cannot be recorded
        self._closed = False
        self._clock_seen = False
        self._written_clock_mode = ''
        self._wait_set: Any = None
        self._wait_set_subs: tuple[Any, ...] = ()
        # stop requests (signals, from another thread) wake the wait through this
        self._wake_gc = self.create_guard_condition(lambda: None)
        self._bag = ThreadedBagWriter(BagWriter(cfg.bag_dir), cfg.queue_limit_mb * 2**20)
        self._base_parameters = dict(cfg.run_metadata.get(PARAMETERS_RECORD, {}))
        self.read_parameters = cfg.read_parameters
        try:
            for name, record in cfg.run_metadata.items():
                if name != RUN_RECORD:
                    self._bag.add_metadata(name, record)
            # the loop topics have known types and QoS: subscribed before any publisher
            # exists, transient local as the project publishes them, so what was sent
            # before a publisher was matched still arrives; odometry volatile, as a
            # vehicle driver offers it (a simulated plant waits for this subscription)
            for rel, type_name in topics.TYPES.items():
                name = self.resolve_topic_name(rel)
                if name in self._selection.names:
                    self._add_topic(name, type_name, RELIABLE_VOLATILE if rel == topics.ODOM
                                    else requested_qos([_qos_names(qos.TOPIC_QOS[rel])]))
            self._rescan()              # writes auv_run if /clock is published already
            if not self._written_clock_mode:
                self._written_clock_mode = self._write_run_record()
            self._next_rescan = time.monotonic() + cfg.rescan_period
        except BaseException:
            self._bag.close()           # leave a valid (empty) bag, not a bare header
            raise
        patterns = ', '.join(self._selection.patterns) or 'none'
        self.get_logger().info(
            f'recorder ready: recording {len(self._topics)} topics '
            f'({", ".join(self._topics)}) to {self._bag.writer.bag_dir}; '
            f'watching the graph for {", ".join(sorted(self._selection.names))} and the '
            f'patterns {patterns}')

    # --- set-up ---------------------------------------------------------------------------
    def _resolve(self, name: str) -> str:
        try:
            return self.resolve_topic_name(name)
        except Exception as exc:        # rclpy raises RuntimeError for an invalid name
            raise ValueError(f'topics: invalid topic name {name!r}: {exc}') from None

    def _write_run_record(self) -> str:
        """``auv_run``: what the caller passed, plus what the recorder knows itself (sim
        clock mode once /clock has a publisher); the clock mode written."""
        record = dict(self._params.core.run_metadata.get(RUN_RECORD, {}))
        mode = 'sim' if self._clock_seen else 'wall'
        record.update(package_version=__version__, host=socket.gethostname(),
                      clock_mode=mode)
        self._bag.add_metadata(RUN_RECORD, record)
        return mode

    def _offered(self, name: str) -> list[Any]:
        try:
            return list(self.get_publishers_info_by_topic(name))
        except Exception:               # graph query failing must not stop recording
            return []

    def _add_topic(self, name: str, type_name: str,
                   expected: RequestedQos = RELIABLE_VOLATILE) -> None:
        try:
            message_class(type_name)
            message_definition(type_name)
            type_hash(type_name)
        except BagError as exc:
            self._refused.add(name)
            self.get_logger().warning(f'cannot record {name}: {exc}')
            return
        self._topics[name] = _RecordedTopic(name, type_name, expected)
        self._update_subscription(self._topics[name], self._offered(name))

    def _update_subscription(self, topic: _RecordedTopic, infos: list[Any]) -> None:
        """(Re)subscribe ``topic`` if what its publishers offer asks for another QoS."""
        offered = [_qos_names(i.qos_profile) for i in infos if i.topic_type == topic.type_name]
        wanted = requested_qos(offered, self._params.core.loop_reliability == 'best_effort',
                               topic.expected)
        topic.single_publisher = len(infos) == 1
        current = topic.requested
        if current is not None and topic.loss.received:
            # once messages flow, only give up what a publisher cannot match: asking for
            # more would mean a gap (new subscription) or the latched history twice
            wanted = RequestedQos(wanted.reliable and current.reliable,
                                  wanted.transient_local and current.transient_local)
        if wanted == current:
            return
        first = topic.subscription is None
        if not first:
            self._take_all(topic)       # what the old subscription holds is not lost
            self._release(topic)
        profile = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self._params.core.history_depth,
            reliability=(ReliabilityPolicy.RELIABLE if wanted.reliable
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if wanted.transient_local
                        else DurabilityPolicy.VOLATILE))
        topic.subscription = self.create_subscription(
            message_class(topic.type_name), topic.name, lambda _m: None, profile, raw=True)
        topic.requested = wanted
        topic.lost_event = self._message_lost_event(topic.subscription)
        how = (f'{"reliable" if wanted.reliable else "best effort"}, '
               f'{"transient local" if wanted.transient_local else "volatile"}')
        self.get_logger().info(f'{"recording" if first else "resubscribed"} {topic.name} '
                               f'[{topic.type_name}] ({how})')

    def _release(self, topic: _RecordedTopic) -> None:
        """Destroy the topic's subscription (and its message-lost event first)."""
        if topic.lost_event is not None:
            topic.lost_event.destroy_when_not_in_use()
            topic.lost_event = None
        self.destroy_subscription(topic.subscription)
        topic.subscription = None

    @staticmethod
    def _message_lost_event(subscription: Any) -> Any:
        try:
            with subscription.handle:
                return _rclpy.EventHandle(subscription.handle,
                                          QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST)
        except Exception:               # the middleware does not report lost messages
            return None

    def _register(self, topic: _RecordedTopic) -> None:
        """The topic's channel, with the QoS and type hash its publishers offer."""
        infos = [i for i in self._offered(topic.name) if i.topic_type == topic.type_name]
        profiles = [qos_profile_map(i.qos_profile) for i in infos]
        hashes = [str(i.topic_type_hash) for i in infos
                  if str(i.topic_type_hash).startswith('RIHS01_')]
        if not profiles and topic.subscription is not None:
            profiles = [qos_profile_map(topic.subscription.qos_profile)]
        self._bag.add_topic(topic.name, topic.type_name, profiles,
                            hashes[0] if hashes else None)
        topic.registered = True

    # --- the graph ------------------------------------------------------------------------
    def _rescan(self) -> None:
        """New topics the selection wants, changed publishers, lost-message counts."""
        for name, types in self.get_topic_names_and_types():
            if name == topics.CLOCK and self.count_publishers(name):
                self._clock_seen = True
            topic = self._topics.get(name)
            if topic is not None:
                self._update_subscription(topic, self._offered(name))
            elif name not in self._refused and self._selection.matches(name):
                if len(types) > 1:
                    self.get_logger().warning(
                        f'{name} has several types ({", ".join(types)}): recording '
                        f'{types[0]}', throttle_duration_sec=1.0)
                self._add_topic(name, types[0])
        for topic in self._topics.values():
            self._take_lost_count(topic)
        if self._clock_seen and self._written_clock_mode != 'sim':
            self._written_clock_mode = self._write_run_record()

    def _take_lost_count(self, topic: _RecordedTopic) -> None:
        event = topic.lost_event
        if event is None:
            return
        try:
            with event:
                status = event.take_event()
        except Exception:               # noqa: BLE001 - subscription being replaced
            return
        if status is not None and status.total_count_change:
            topic.loss.lost_dds += status.total_count_change
            self.get_logger().warning(
                f'{topic.name}: the middleware lost {status.total_count_change} messages '
                f'({topic.loss.lost_dds} so far)', throttle_duration_sec=1.0)

    # --- the wait loop ---------------------------------------------------------------------
    def wake(self) -> None:
        """Make a running ``spin_once`` return now (safe from another thread)."""
        self._wake_gc.trigger()

    def spin_once(self, timeout_s: float = WAIT_S) -> int:
        """Wait up to ``timeout_s`` (less if a rescan is due) for messages, take all that
        are there, rescan when due; how many messages were taken."""
        if self._bag.error is not None:
            raise BagError(f'writing the bag failed: {self._bag.error}')
        subs = tuple(t.subscription for t in self._topics.values()
                     if t.subscription is not None)
        # the node's own services (ros2 param get/set/list/describe) are served here too:
        # no executor runs this node
        services = tuple(self.services)
        if self._wait_set is None or (subs, services) != self._wait_set_subs:
            self._wait_set = _rclpy.WaitSet(len(subs), 1, 0, 0, len(services), 0,
                                            self.context.handle)
            self._wait_set_subs = (subs, services)
        wait_s = max(0.0, min(timeout_s, self._next_rescan - time.monotonic()))
        ws = self._wait_set
        ws.clear_entities()
        for sub in subs:
            ws.add_subscription(sub.handle)
        for srv in services:
            ws.add_service(srv.handle)
        ws.add_guard_condition(self._wake_gc.handle)
        ws.wait(round(wait_s * 1e9))
        if services:
            ready = ws.get_ready_entities('service')
            for srv in services:
                if srv.handle.pointer in ready:
                    _serve(srv)
        taken = sum(self._take_all(t) for t in list(self._topics.values()))
        if time.monotonic() >= self._next_rescan:
            self._rescan()
            self._next_rescan = time.monotonic() + self._params.core.rescan_period
        return taken

    def _take_all(self, topic: _RecordedTopic) -> int:
        """Queue every message DDS holds for ``topic``; how many were taken."""
        sub = topic.subscription
        if sub is None:
            return 0
        loss = topic.loss
        observe, single = loss.observe_sequence, topic.single_publisher
        batch: list[tuple[bytes, int, int]] = []
        with sub.handle:
            take, cls = sub.handle.take_message, sub.msg_type
            while (item := take(cls, True)) is not None:
                data, info = item
                observe(info.get('publication_sequence_number', 0), single)
                received = info['received_timestamp'] or time.time_ns()
                batch.append((data, received, info['source_timestamp'] or received))
        if not batch:
            return 0
        if not topic.registered:        # first message: publishers are known by now
            self._register(topic)
        loss.received += len(batch)
        refused = len(batch) - self._bag.put_batch(topic.name, batch)
        if refused:
            loss.lost_queue_full += refused
            self.get_logger().warning(
                f'bag writer queue full ({self._params.core.queue_limit_mb} MiB): messages '
                f'are being lost, the disk is slower than the topics',
                throttle_duration_sec=1.0)
        return len(batch)

    # --- metadata from the parameter reader thread ------------------------------------------
    def record_parameters(self, snapshot: Snapshot) -> None:
        """Write the parameters of the nodes seen so far (each record complete: a reader
        takes the last one). Called from the parameter reader's thread."""
        namespace = self.get_namespace().rstrip('/')
        short = dict(self._base_parameters)
        for fqn, values in snapshot.items():
            if fqn.rsplit('/', 1)[0] == namespace:
                short[fqn.rsplit('/', 1)[1]] = json.dumps(own_parameters(values), sort_keys=True)
        self._bag.add_metadata(PARAMETERS_RECORD, short)
        self._bag.add_metadata(PARAMETERS_FQN_RECORD, {
            fqn: json.dumps(values, sort_keys=True) for fqn, values in snapshot.items()})

    # --- stop -----------------------------------------------------------------------------
    def drain(self, budget_s: float = DRAIN_BUDGET_S) -> None:
        """Take the messages DDS already delivered before the stop, for up to ``budget_s``
        (until three 20 ms waits in a row bring nothing)."""
        deadline = time.monotonic() + budget_s
        idle = 0
        while idle < 3 and time.monotonic() < deadline:
            idle = 0 if self.spin_once(timeout_s=0.02) else idle + 1

    def close(self) -> None:
        """Stop taking messages, then finish the bag (loss record, MCAP summary,
        metadata.yaml)."""
        if self._closed:
            return
        self._closed = True
        for topic in self._topics.values():
            self._take_lost_count(topic)
            if topic.subscription is not None:
                if not topic.registered:    # list every recorded topic, even without messages
                    self._register(topic)
                self._release(topic)
        losses = {t.name: t.loss for t in self._topics.values()}
        written = {t.name: t.loss.received - t.loss.lost_queue_full
                   for t in self._topics.values()}
        self._clock_seen = self._clock_seen or bool(written.get(topics.CLOCK))
        if self._written_clock_mode != ('sim' if self._clock_seen else 'wall'):
            self._write_run_record()
        self._bag.add_metadata(RECORDING_RECORD, recording_record(losses, written))
        self._bag.close()
        counts = ', '.join(f'{t}: {n}' for t, n in self._bag.writer.message_counts.items())
        log = self.get_logger()
        log.info(f'bag closed: {self._bag.writer.bag_dir} ({counts}); writer queue peak '
                 f'{self._bag.peak_bytes / 2**20:.1f} of {self._params.core.queue_limit_mb} MiB')
        (log.warning if any(x.lost for x in losses.values()) else log.info)(
            f'recording: {loss_summary(losses)}')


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


def _start_parameter_reader(node: RecorderNode) -> ParameterSnapshotReader | None:
    if not node.read_parameters:
        return None
    log = node.get_logger()
    return ParameterSnapshotReader(
        node.context, node.get_namespace(), {node.get_fully_qualified_name()},
        node.record_parameters, lambda text: log.warning(text, throttle_duration_sec=1.0))


def main(args: list[str] | None = None) -> None:
    """Run the recorder until SIGINT/SIGTERM; exit status 2 if it refuses to start, 1 if
    the bag cannot be written."""
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:            # e.g. a --ros-args value rcl cannot parse
        print(f'recorder cannot start: {exc}', file=sys.stderr)
        raise SystemExit(2) from None
    stop = _StopSignals()
    node: RecorderNode | None = None
    reader: ParameterSnapshotReader | None = None
    status = 0
    try:
        try:
            node = RecorderNode()
        except (BagError, ValueError, ParameterException) as exc:
            rclpy.logging.get_logger('recorder').fatal(f'recorder cannot start: {exc}')
            raise SystemExit(2) from None
        stop.wake = node.wake
        reader = _start_parameter_reader(node)
        while not stop.event.is_set() and rclpy.ok():
            node.spin_once()
        node.get_logger().info(f'stopping on {stop.name}')
        node.drain()
    except ExternalShutdownException:
        pass
    except BagError as exc:             # the disk filled up or went away mid-run
        rclpy.logging.get_logger('recorder').fatal(str(exc))
        status = 1
    finally:
        if reader is not None:
            reader.close()
        if node is not None:
            try:
                node.close()
            except (BagError, OSError) as exc:
                rclpy.logging.get_logger('recorder').fatal(f'closing the bag failed: {exc}')
                status = 1
            finally:
                node.destroy_node()
        stop.restore()
        rclpy.try_shutdown()
    if status:
        raise SystemExit(status)


if __name__ == '__main__':
    main()
