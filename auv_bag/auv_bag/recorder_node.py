"""Recorder node: topics of the graph, received raw, into a rosbag2 MCAP bag.

Raw (``raw=True``) subscriptions hand over the CDR bytes exactly as sent, so nothing is
deserialized and the file holds what was on the wire; the callback's message info gives
the send time and the publication sequence number. Nothing waits for anything: the loop
topics (types known) are subscribed at once, so a plant that waits for the recorder's
odometry subscription can start; every ``rescan_period`` the graph is read again and
each new topic that ``topics`` selects is subscribed with its discovered type and a QoS
its publishers can match (best effort for a best-effort publisher, transient local when
every publisher is, so a latched e-stop is caught). A topic whose publishers change what
they offer is subscribed anew. The controller node (``controller``) is asked which
topics it subscribes to and publishes: those are recorded too, remapped or not, and the
bag says which one is the odometry, reference, command and estimate (roles.py).

The publication sequence number of the newest odometry sample taken goes out on
``recorder/progress`` (std_msgs/UInt64) at least every RECORDER_PROGRESS_EVERY samples:
a lockstep plant with ``recorder_lag_limit`` waits on it rather than outrun the recording.

Log times are the node clock's, as rosbag2 records them: the receive time, or sim time
with ``use_sim_time`` (a simulated run's bag then lasts its simulated duration).

Three threads. The executor's (rclpy's SingleThreadedExecutor: the EventsExecutor of
this rclpy cannot pass the message info) runs the callbacks, the graph scans and the
parameter services; a callback only queues the bytes. The bag writer thread
(writer_thread) writes, compresses and flushes; its queue is bounded in memory and a
message that does not fit is counted lost, never waited for. The parameter reader
thread (parameter_snapshot) reads the parameters of every node in the namespace and
writes them as metadata.

What is lost is counted per topic (the middleware's message-lost events, the publication
sequence numbers: what a late recorder missed and gaps, a full queue, a failed write),
logged (throttled) and written at the end as the ``auv_recording`` metadata record and
in metadata.yaml's custom data. /diagnostics carries the recorder's status every second:
OK, WARN once something was lost, ERROR with the reason when the bag cannot be written
(disk full, file size limit, I/O error); then the recorder stops, the bag finished if
the disk allows (writing stops while there is room to finish it), else left for
``auv-bag repair``, and exits 1. SIGINT or SIGTERM stop cleanly: what DDS already
delivered is taken, the MCAP file is finished, metadata.yaml written, exit 0.
"""
from __future__ import annotations

import json
import signal
import socket
import sys
import time
from types import FrameType
from typing import Any, Callable, Mapping

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import UInt64

from auv_common.ros import qos, topics
from auv_common.ros.ros_parameters import declare

from . import __version__
from .parameter_snapshot import ParameterSnapshotReader, Snapshot, own_parameters
from .reader import BagError, message_class
from .recorder_config import RECORDER_PARAMETERS
from .recorder_core import (
    FAILURE_RECORD,
    PARAMETERS_FQN_RECORD,
    PARAMETERS_RECORD,
    RECORDING_RECORD,
    RELIABLE_VOLATILE,
    RUN_RECORD,
    RequestedQos,
    TopicLoss,
    TopicSelection,
    WriteFailure,
    loss_summary,
    recording_record,
    recording_status,
    requested_qos,
)
from .roles import CONTROLLER_KEY, ROLES_RECORD, roles_of
from .writer import (
    BagWriteError,
    BagWriter,
    message_definition,
    qos_profile_map,
    type_hash,
    write_metadata_yaml,
)
from .writer_thread import ThreadedBagWriter

WAIT_S = 0.1            # longest wait of the loop: how soon a stop request is seen
DRAIN_BUDGET_S = 0.5    # at stop, time allowed to take messages DDS already delivered
STATUS_PERIOD_S = 1.0   # the recorder's status on /diagnostics
ACK_TIMEOUT_S = 2.0     # the last status's delivery before the recorder goes
LOG_PERIOD_S = 1.0      # a warning that can fire per message: at most this often per kind
# topics of the controller that are not recorded for it: its log
NOT_RECORDED = frozenset({'/rosout'})
STATUS_LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
                 'ERROR': DiagnosticStatus.ERROR}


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


class RecorderNode(Node):
    """Records the topics ``topics`` selects into ``bag_dir``; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('recorder', **kwargs)
        self._params = declare(self, RECORDER_PARAMETERS)
        cfg = self._params.core
        self._selection = TopicSelection.build(cfg.topics, self._resolve, self.get_namespace())
        self._controller = self._node_name(cfg.controller) if cfg.controller else None
        self._topics: dict[str, _RecordedTopic] = {}
        self._refused: set[str] = set()       # selected topics whose type cannot be recorded
        self._closed = False
        self._clock_seen = False
        self._written_clock_mode = ''
        self._roles: dict[str, str] = {}
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._now = self.get_clock().now
        self.taken = 0                        # messages taken off DDS so far
        self.failure: str | None = None       # why the bag cannot be written
        self._last_received_ns = 0
        self._next_warning: dict[str, float] = {}
        self._status_pub = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS, 10,
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        # how far the odometry is taken, for a lockstep plant that waits on it
        self._odom_name = self.resolve_topic_name(topics.ODOM)
        self._progress_pub = self.create_publisher(
            UInt64, topics.RECORDER_PROGRESS, qos.PROGRESS,
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        self._reported = 0
        self._bag = ThreadedBagWriter(BagWriter(cfg.bag_dir), cfg.queue_limit_mb * 2**20)
        self._base_parameters = dict(cfg.run_metadata.get(PARAMETERS_RECORD, {}))
        self.read_parameters = cfg.read_parameters
        try:
            for name, record in cfg.run_metadata.items():
                if name != RUN_RECORD:
                    self._bag.add_metadata(name, record)
            # the loop topics have known types and QoS: subscribed before any publisher
            # exists, transient local where the project publishes them so, so what was
            # sent before a publisher was matched still arrives; odometry volatile, as a
            # vehicle driver offers it (a simulated plant waits for this subscription)
            for rel, type_name in topics.TYPES.items():
                name = self.resolve_topic_name(rel)
                if name in self._selection.names:
                    self._add_topic(name, type_name, RELIABLE_VOLATILE if rel == topics.ODOM
                                    else requested_qos([_qos_names(qos.TOPIC_QOS[rel])]))
            self._rescan()              # writes auv_run if /clock is published already
            if not self._written_clock_mode:
                self._written_clock_mode = self._write_run_record()
        except BaseException:
            self._bag.close()           # leave a valid (empty) bag, not a bare header
            raise
        steady = Clock(clock_type=ClockType.STEADY_TIME)     # sim time may stand still
        self.create_timer(cfg.rescan_period, self._rescan, clock=steady)
        self.create_timer(STATUS_PERIOD_S, self.publish_status, clock=steady)
        # the loop waits without a timeout (a timeout costs a timer per wait): this one
        # ends a wait at least every WAIT_S, so a stop request is seen
        self.create_timer(WAIT_S, lambda: None, clock=steady)
        patterns = ', '.join(self._selection.patterns) or 'none'
        self.get_logger().info(
            f'recorder ready: recording {len(self._topics)} topics '
            f'({", ".join(self._topics)}) to {self._bag.writer.bag_dir}; '
            f'watching the graph for {", ".join(sorted(self._selection.names))}, the '
            f'patterns {patterns} and the topics of {self._controller or "no controller"}')

    # --- set-up ---------------------------------------------------------------------------
    def _resolve(self, name: str) -> str:
        try:
            return self.resolve_topic_name(name)
        except Exception as exc:        # rclpy raises RuntimeError for an invalid name
            raise ValueError(f'topics: invalid topic name {name!r}: {exc}') from None

    def _node_name(self, name: str) -> tuple[str, str]:
        """(name, namespace) of a node given relative to the recorder's namespace."""
        full = name if name.startswith('/') else \
            f"{self.get_namespace().rstrip('/')}/{name}"
        namespace, _, short = full.rpartition('/')
        if not short:
            raise ValueError(f'controller: {name!r} is not a node name')
        return short, namespace or '/'

    def _run_record(self) -> dict[str, str]:
        """``auv_run``: what the caller passed, plus what the recorder knows itself: the
        clock mode (sim once /clock has a publisher) and what the log times are."""
        record = dict(self._params.core.run_metadata.get(RUN_RECORD, {}))
        record.update(package_version=__version__, host=socket.gethostname(),
                      clock_mode='sim' if self._clock_seen else 'wall',
                      log_time='sim' if self._sim_time else 'receive')
        return record

    def _write_run_record(self) -> str:
        """Queue ``auv_run``; the clock mode written."""
        record = self._run_record()
        self._bag.add_metadata(RUN_RECORD, record)
        return record['clock_mode']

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
        if not offered and topic.subscription is not None:
            return      # publishers gone (or not yet back): what is in flight is still taken
        wanted = requested_qos(offered, self._params.core.loop_reliability == 'best_effort',
                               topic.expected)
        current = topic.requested
        if current is not None and topic.loss.received:
            # once messages flow, only give up what a publisher cannot match: asking for
            # more would mean a gap (new subscription) or the latched history twice
            wanted = RequestedQos(wanted.reliable and current.reliable,
                                  wanted.transient_local and current.transient_local)
        if wanted == current:
            return
        first = topic.subscription is None
        if not first:       # what the old one still held shows as a sequence gap
            self.destroy_subscription(topic.subscription)
        profile = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=self._params.core.history_depth,
            reliability=(ReliabilityPolicy.RELIABLE if wanted.reliable
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if wanted.transient_local
                        else DurabilityPolicy.VOLATILE))
        # no default handlers (incompatible QoS and type): the rescan adapts the QoS, and
        # every handler is one more entity in each wait of the executor
        events = SubscriptionEventCallbacks(
            message_lost=lambda status: self._on_message_lost(topic, status),
            use_default_callbacks=False)
        topic.subscription = self.create_subscription(
            message_class(topic.type_name), topic.name, self._on_message_callback(topic),
            profile, raw=True, event_callbacks=events)
        topic.requested = wanted
        how = (f'{"reliable" if wanted.reliable else "best effort"}, '
               f'{"transient local" if wanted.transient_local else "volatile"}')
        self.get_logger().info(f'{"recording" if first else "resubscribed"} {topic.name} '
                               f'[{topic.type_name}] ({how})')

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

    # --- messages -------------------------------------------------------------------------
    def _on_message_callback(self, topic: _RecordedTopic) -> Callable[[bytes, Any], None]:
        """The raw callback of ``topic``: account, stamp, queue; nothing else."""
        loss, put, key, now, sim = topic.loss, self._bag.put, topic.name, self._now, \
            self._sim_time
        progress = self._report_progress if topic.name == self._odom_name else None

        def on_message(data: bytes, info: Any) -> None:
            sub = topic.subscription
            missed = loss.observe_sequence(info['publication_sequence_number'],
                                           sub is None or sub.get_publisher_count() <= 1)
            received = now().nanoseconds if sim else \
                (info['received_timestamp'] or time.time_ns())
            loss.received += 1
            self.taken += 1
            self._last_received_ns = received
            if missed:
                self._say_missed(topic, missed)
            if not topic.registered:    # first message: publishers are known by now
                self._register(topic)
            if not put(key, data, received, info['source_timestamp'] or received):
                self._refused_message(topic)
            if progress is not None:
                progress(info['publication_sequence_number'])

        return on_message

    def _report_progress(self, sequence: int) -> None:
        """Publish the odometry sample taken, once per RECORDER_PROGRESS_EVERY."""
        every = topics.RECORDER_PROGRESS_EVERY
        if sequence // every != self._reported // every:
            self._reported = sequence
            self._progress_pub.publish(UInt64(data=sequence))

    def _warn(self, kind: str, text: Callable[[], str]) -> None:
        """Log ``text()`` at most once per LOG_PERIOD_S per ``kind``. Checked here, not by
        the logger's throttle: a logger call inspects the caller's frame first, too slow
        for every message of a burst of losses."""
        now = time.monotonic()
        if now >= self._next_warning.get(kind, 0.0):
            self._next_warning[kind] = now + LOG_PERIOD_S
            self.get_logger().warning(text())

    def _say_missed(self, topic: _RecordedTopic, missed: int) -> None:
        loss = topic.loss
        self._warn(f'missed {topic.name}', lambda: (
            f'{topic.name}: {missed} messages never reached the recorder (so far '
            f'{loss.lost_before_match} sent before it matched the publisher, '
            f'{loss.lost_sequence} in gaps)'))

    def _refused_message(self, topic: _RecordedTopic) -> None:
        if self._bag.error is not None:
            return              # not written: counted at the close, said by the status
        topic.loss.lost_queue_full += 1
        self._warn('queue full', lambda: (
            f'bag writer queue full ({self._params.core.queue_limit_mb} MiB): messages '
            'are being lost, the disk is slower than the topics'))

    def _on_message_lost(self, topic: _RecordedTopic, status: Any) -> None:
        if status.total_count_change:
            topic.loss.lost_dds += status.total_count_change
            self._warn(f'lost {topic.name}', lambda: (
                f'{topic.name}: the middleware lost {status.total_count_change} messages '
                f'({topic.loss.lost_dds} so far)'))

    # --- the graph ------------------------------------------------------------------------
    def _controller_topics(self) -> dict[str, str]:
        """Topic -> type of every topic the controller subscribes to or publishes (empty
        while it is not in the graph); the roles they play are written when they change."""
        if self._controller is None:
            return {}
        name, namespace = self._controller
        try:
            subscribed = self.get_subscriber_names_and_types_by_node(name, namespace)
            published = self.get_publisher_names_and_types_by_node(name, namespace)
        except Exception:               # NodeNameNonExistentError: not (yet) there
            return {}
        roles, notes = roles_of(subscribed, published)
        if roles and roles != self._roles:
            self._roles = roles
            for note in notes:
                self.get_logger().warning(note)
            self._bag.add_metadata(ROLES_RECORD, {
                CONTROLLER_KEY: f"{namespace.rstrip('/')}/{name}", **roles})
            self.get_logger().info('topic roles: ' + ', '.join(
                f'{role} {topic}' for role, topic in roles.items()))
        return {t: types[0] for t, types in [*subscribed, *published]
                if types and t not in NOT_RECORDED}

    def _rescan(self) -> None:
        """New topics the selection or the controller wants, changed publishers."""
        for name, type_name in self._controller_topics().items():
            if name not in self._topics and name not in self._refused:
                self._add_topic(name, type_name)
        for name, types in self.get_topic_names_and_types():
            if name == topics.CLOCK and self.count_publishers(name):
                self._clock_seen = True
            topic = self._topics.get(name)
            if topic is not None:
                self._update_subscription(topic, self._offered(name))
            elif (name not in self._refused and name != self._progress_pub.topic_name
                  and self._selection.matches(name)):
                if len(types) > 1:
                    self.get_logger().warning(
                        f'{name} has several types ({", ".join(types)}): recording '
                        f'{types[0]}', throttle_duration_sec=1.0)
                self._add_topic(name, types[0])
        if self._clock_seen and self._written_clock_mode != 'sim':
            self._written_clock_mode = self._write_run_record()

    # --- status ---------------------------------------------------------------------------
    def check_writer(self) -> bool:
        """True while the bag can be written; at the first failure, the reason is kept,
        logged and published as an ERROR status."""
        error = self._bag.error
        if error is None or self.failure is not None:
            return self.failure is None
        self.failure = str(error) if isinstance(error, BagError) else \
            f'writing the bag failed: {error}'
        self.get_logger().error(f'{self.failure}: recording stops')
        self.publish_status()
        return False

    def status(self) -> DiagnosticStatus:
        """The recorder's status (recorder_core.recording_status), the counts as values."""
        losses = {t.name: t.loss for t in self._topics.values()}
        level, message = recording_status(losses, self.failure)
        status = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: recording',
                                  hardware_id='auv', level=STATUS_LEVELS[level],
                                  message=message)
        values = {'bag': str(self._bag.writer.bag_dir), 'topics': str(len(losses)),
                  'received': str(sum(x.received for x in losses.values())),
                  'lost': str(sum(x.lost for x in losses.values())),
                  'queue_mib': f'{self._bag.queued_bytes / 2**20:.1f}',
                  'reason': self.failure or ''}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return status

    def publish_status(self) -> None:
        diag = DiagnosticArray(status=[self.status()])
        diag.header.stamp = self._now().to_msg()
        self._status_pub.publish(diag)

    def wait_status_delivered(self) -> None:
        """Until every subscriber of /diagnostics has the last status (a bounded wait)."""
        try:
            self._status_pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        except Exception:       # noqa: BLE001 - a context being shut down
            pass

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
    def _loss_records(self, written: Mapping[str, int]) -> dict[str, dict[str, str]]:
        """The loss record (and the failure record, if writing failed), with what was not
        written counted as lost."""
        for t in self._topics.values():
            t.loss.lost_write = max(0, t.loss.received - t.loss.lost_queue_full
                                    - written.get(t.name, 0))
        records = {RECORDING_RECORD: recording_record(
            {t.name: t.loss for t in self._topics.values()}, written)}
        if self.failure is not None:
            records[FAILURE_RECORD] = WriteFailure(
                self.failure, self._bag.writer.end_time_ns,
                self._last_received_ns).as_record()
        return records

    def close(self) -> None:
        """Stop taking messages, then finish the bag (loss record, MCAP summary,
        metadata.yaml with the loss as custom data), also after writing stopped for want
        of room. BagWriteError if the file could not be finished (a write failed: it then
        holds what reached the disk, for ``auv-bag repair``, and metadata.yaml says what
        did not)."""
        if self._closed:
            return
        self._closed = True
        for topic in self._topics.values():
            if topic.subscription is not None:
                if not topic.registered:    # list every recorded topic, even without messages
                    self._register(topic)
                self.destroy_subscription(topic.subscription)
                topic.subscription = None
        log = self.get_logger()
        self._bag.stop()                    # the queue written (or dropped, after a failure)
        if not self.check_writer():         # said before the recorder goes
            self.wait_status_delivered()
        written = self._bag.writer.message_counts
        self._clock_seen = self._clock_seen or bool(written.get(topics.CLOCK))
        records = self._loss_records(written)
        if self._written_clock_mode != ('sim' if self._clock_seen else 'wall'):
            records[RUN_RECORD] = self._run_record()
        try:        # finished even after writing stopped: room was kept for this
            self._bag.writer.close(records, _custom_data(records))
        except (BagWriteError, OSError) as exc:         # a write failed: not finished
            durable = self._bag.writer.durable_counts   # what reached the disk
            records = self._loss_records(durable)
            try:
                write_metadata_yaml(self._bag.writer.bag_dir,
                                    self._bag.writer.bag_metadata(_custom_data(records)))
            except OSError:
                log.error('metadata.yaml could not be written either: the loss is only '
                          'in this log')
            log.error(f'bag left as far as it got ({exc}): run `auv-bag repair '
                      f'{self._bag.writer.bag_dir}`')
            raise BagWriteError(str(exc)) from None
        finally:
            losses = {t.name: t.loss for t in self._topics.values()}
            counts = ', '.join(f'{t}: {n}' for t, n in self._bag.writer.durable_counts.items())
            log.info(f'bag closed: {self._bag.writer.bag_dir} ({counts}); writer queue '
                     f'peak {self._bag.peak_bytes / 2**20:.1f} of '
                     f'{self._params.core.queue_limit_mb} MiB')
            (log.warning if any(x.lost for x in losses.values()) else log.info)(
                f'recording: {loss_summary(losses)}')


def _custom_data(records: Mapping[str, Mapping[str, str]]) -> dict[str, str]:
    """metadata.yaml's custom data: each record as one JSON string (rosbag2 keeps string
    pairs), so what was lost is known even when the MCAP file could not be finished."""
    return {name: json.dumps(record, sort_keys=True) for name, record in records.items()}


class _StopSignals:
    """SIGINT and SIGTERM request a clean stop (a flag the loop checks after each wait).

    rclpy's own handlers are not installed: they shut the context down at once, and the
    messages DDS had already delivered could no longer be taken.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old = {s: signal.signal(s, self._handler) for s in (signal.SIGINT, signal.SIGTERM)}
        if hasattr(signal, 'SIGXFSZ'):
            # past the file size limit a write fails (EFBIG) instead of killing the process
            self._old[signal.SIGXFSZ] = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        self.signum = signum

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum else 'shutdown'

    def restore(self) -> None:
        for s, handler in self._old.items():
            signal.signal(s, handler)


def _start_parameter_reader(node: RecorderNode) -> ParameterSnapshotReader | None:
    if not node.read_parameters:
        return None
    log = node.get_logger()
    return ParameterSnapshotReader(
        node.context, node.get_namespace(), {node.get_fully_qualified_name()},
        node.record_parameters, lambda text: log.warning(text, throttle_duration_sec=1.0))


def drain(executor: SingleThreadedExecutor, node: RecorderNode,
          budget_s: float = DRAIN_BUDGET_S) -> None:
    """Take the messages DDS already delivered before the stop, for up to ``budget_s``
    (until five 20 ms waits in a row bring no message)."""
    deadline = time.monotonic() + budget_s
    idle = 0
    while idle < 5 and time.monotonic() < deadline and node.check_writer():
        before = node.taken
        executor.spin_once(timeout_sec=0.02)
        idle = 0 if node.taken > before else idle + 1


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
    executor = SingleThreadedExecutor()
    status = 0
    try:
        try:
            node = RecorderNode()
        except (BagError, ValueError, ParameterException) as exc:
            rclpy.logging.get_logger('recorder').fatal(f'recorder cannot start: {exc}')
            raise SystemExit(2) from None
        executor.add_node(node)
        reader = _start_parameter_reader(node)
        while stop.signum is None and rclpy.ok() and node.check_writer():
            executor.spin_once()
        if node.failure is None:
            node.get_logger().info(f'stopping on {stop.name}')
            drain(executor, node)
    except ExternalShutdownException:
        pass
    finally:
        if reader is not None:
            reader.close()
        if node is not None:
            try:
                node.close()
            except (BagError, OSError):
                status = 1
            finally:
                status = 1 if node.failure is not None else status
                executor.shutdown(timeout_sec=0)
                node.destroy_node()
        stop.restore()
        rclpy.try_shutdown()
    if status:
        raise SystemExit(status)


if __name__ == '__main__':
    main()
