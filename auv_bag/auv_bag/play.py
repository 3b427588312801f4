"""Republishes a bag over DDS with its recorded timing, like ``ros2 bag play``.

For live tools (viewers, Foxglove) and for driving controller_node from a recorded
vehicle log. The recorded CDR bytes are published as they are (rclpy's
``Publisher.publish`` takes serialized bytes): nothing is decoded, so any recorded
type plays, the project's topics with the project's QoS (qos.py), others with the QoS
their publishers offered when recorded. Messages leave at the recorded log-time spacing
divided by ``rate``; a late message is sent at once, never dropped.
"""
from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any, Callable

import yaml

from auv_common.core.timebase import ns_to_stamp
from auv_common.ros import qos, topics
from auv_common.ros.ros_domain import check_domain_id

from .reader import BagError, BagReader, DamagedChunk, message_class
from .roles import ROLES, recorded_roles

# recorded: /clock as recorded; none: no /clock; log-time: /clock from the bag's log times
# (for a vehicle log without /clock: nodes with use_sim_time then see the log's time)
CLOCK_CHOICES = ('recorded', 'none', 'log-time')
CLOCK_PERIOD_NS = 1_000_000     # log-time: at most one /clock per millisecond of bag time
MAX_SLEEP_S = 0.05          # longest sleep between checks of the stop flag
SETTLE_S = 0.3              # after subscribers match, so both sides know each other
ACK_TIMEOUT_S = 5.0         # at the end, time allowed for reliable delivery of the tail


@dataclass(frozen=True)
class PlayOptions:
    rate: float = 1.0
    topics: tuple[str, ...] = ()          # empty: every recorded topic
    loop: bool = False
    clock: str = 'recorded'               # see CLOCK_CHOICES
    wait_for_subscribers: int = 0         # per played topic, before the first message
    wait_timeout: float = 30.0
    domain_id: int | None = None          # None: $ROS_DOMAIN_ID

    def __post_init__(self) -> None:
        if self.domain_id is not None:
            check_domain_id(self.domain_id, '--domain-id')
        if not (self.rate > 0.0 and self.rate < float('inf')):
            raise ValueError(f'--rate must be a positive number, got {self.rate}')
        if self.clock not in CLOCK_CHOICES:
            raise ValueError(f'--clock must be one of {", ".join(CLOCK_CHOICES)}, '
                             f'got {self.clock!r}')
        if self.wait_for_subscribers < 0:
            raise ValueError('--wait-for-subscribers must be >= 0')


@dataclass
class PlayReport:
    published: dict[str, int] = field(default_factory=dict)
    loops: int = 0
    wall_time_s: float = 0.0
    stopped: str | None = None            # the signal that ended it, if any
    damaged: list[DamagedChunk] = field(default_factory=list)   # chunks skipped


def project_topics(reader: BagReader) -> dict[str, str]:
    """Recorded topic -> the project's name of the part it plays (odom, cmd_wrench, ...):
    by the roles the bag names, else by the name's leaf."""
    found = {t: topics.leaf(t) for t in reader.topics() if topics.leaf(t) in topics.TYPES}
    found.update({topic: ROLES[role].default
                  for role, topic in recorded_roles(reader.metadata()).items()})
    return found


def select(reader: BagReader, options: PlayOptions,
           log: Callable[[str], None] = lambda _s: None) -> dict[str, str]:
    """Topic -> type to play; BagError for an unknown topic or a bag of no project topics.
    Of every recorded topic (no --topics), one whose type this installation does not
    know is left out and said; one named with --topics is an error."""
    recorded = reader.topics()
    project = project_topics(reader)
    if options.topics:
        missing = [t for t in options.topics if t not in recorded]
        if missing:
            raise BagError(f'--topics: {", ".join(missing)} not in the bag (it has '
                           f'{", ".join(recorded) or "no topics"})')
        chosen = {t: recorded[t].type for t in options.topics}
    else:
        if not any(t in project for t in recorded):
            raise BagError(f'{reader.bag_dir or reader.mcap_path}: no topic of this project '
                           f'(it has {", ".join(recorded) or "no topics"}); name the topics '
                           'to play with --topics')
        chosen = {t: info.type for t, info in recorded.items()}
    if options.clock != 'recorded':
        chosen.pop(topics.CLOCK, None)
    chosen = {t: ty for t, ty in chosen.items() if recorded[t].count > 0}
    if not options.topics:
        for topic, type_name in list(chosen.items()):
            try:
                message_class(type_name)
            except BagError as exc:
                log(f'left out {topic} ({recorded[topic].count} messages): {exc}')
                del chosen[topic]
    if not chosen:
        raise BagError('nothing to play: the selected topics have no messages')
    for type_name in set(chosen.values()):
        message_class(type_name)             # unknown type: BagError before ROS starts
    return chosen


def _recorded_qos(metadata: dict[str, str]) -> Any:
    """The first QoS profile the topic's publishers offered, as an rclpy QoSProfile."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    try:
        profiles = yaml.safe_load(metadata.get('offered_qos_profiles', '') or '') or []
        first = profiles[0] if isinstance(profiles, list) and profiles else {}
    except yaml.YAMLError:
        first = {}
    reliability = {'best_effort': ReliabilityPolicy.BEST_EFFORT}.get(
        first.get('reliability'), ReliabilityPolicy.RELIABLE)
    durability = {'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}.get(
        first.get('durability'), DurabilityPolicy.VOLATILE)
    depth = first.get('depth') if isinstance(first.get('depth'), int) and \
        first.get('depth') > 0 else 10
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


def qos_for(topic: str, channel_metadata: dict[str, str], part: str | None = None) -> Any:
    """Project topics (``part``: the project's name of what the topic plays, by default
    its leaf): the project's profile; others: what was offered when recorded."""
    part = part or topics.leaf(topic)
    return qos.TOPIC_QOS[part] if part in qos.TOPIC_QOS else _recorded_qos(channel_metadata)


class _Stop:
    """SIGINT/SIGTERM end the playback cleanly (the tail is still delivered)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        self.signum: int | None = None
        self._old: dict[int, Any] = {}
        if threading.current_thread() is threading.main_thread():
            for s in (signal.SIGINT, signal.SIGTERM):
                self._old[s] = signal.signal(s, self._handler)

    def _handler(self, signum: int, _frame: FrameType | None) -> None:
        self.signum = signum
        self.event.set()

    def sleep_until(self, deadline: float) -> bool:
        """Sleep until monotonic ``deadline``; False if a stop was requested."""
        while not self.event.is_set():
            left = deadline - time.monotonic()
            if left <= 0:
                return True
            self.event.wait(min(left, MAX_SLEEP_S))
        return False

    def restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def play(bag: str | Path, options: PlayOptions,
         progress: Callable[[int, int], None] | None = None,
         log: Callable[[str], None] = lambda _s: None) -> PlayReport:
    """Publish the bag's messages; returns what was published. BagError before any ROS
    start-up for a bag that cannot be played."""
    reader = BagReader(Path(bag))
    try:
        chosen = select(reader, options, log)
        channel_meta = reader.channel_metadata()
        parts = project_topics(reader)
        profiles = {t: qos_for(t, channel_meta.get(t, {}), parts.get(t)) for t in chosen}
        counts = reader.topics()
        total = sum(counts[t].count for t in chosen)
        report = _play(reader, chosen, profiles, total, options, progress, log)
        report.damaged = list(reader.damaged.values())
        for chunk in report.damaged:
            log(f'skipped a damaged {chunk.describe(reader.start_time_ns)}')
        return report
    finally:
        reader.close()


def _play(reader: BagReader, chosen: dict[str, str], profiles: dict[str, Any],
          total: int, options: PlayOptions, progress: Callable[[int, int], None] | None,
          log: Callable[[str], None]) -> PlayReport:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.signals import SignalHandlerOptions

    report = PlayReport(published={t: 0 for t in chosen})
    stop = _Stop()
    context = rclpy.Context()
    # our own handlers: rclpy's would shut the context down before the tail is acked
    rclpy.init(context=context, domain_id=options.domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    node = None
    t_wall0 = time.monotonic()
    try:
        node = rclpy.create_node('auv_bag_player', context=context,
                                 start_parameter_services=False)
        pubs = {t: node.create_publisher(message_class(ty), t, profiles[t])
                for t, ty in chosen.items()}
        clock_pub = None
        if options.clock == 'log-time':
            from rosgraph_msgs.msg import Clock
            clock_pub = node.create_publisher(Clock, topics.CLOCK,
                                              qos.TOPIC_QOS[topics.CLOCK])
            report.published[topics.CLOCK] = 0
        every = {**pubs, **({topics.CLOCK: clock_pub} if clock_pub is not None else {})}
        if options.wait_for_subscribers and not _wait_for_subscribers(
                every, options.wait_for_subscribers, options.wait_timeout, stop, log):
            if stop.signum is None:
                lacking = [t for t, p in every.items()
                           if p.get_subscription_count() < options.wait_for_subscribers]
                raise BagError(f'timed out after {options.wait_timeout} s waiting for '
                               f'{options.wait_for_subscribers} subscriber(s) on '
                               f'{", ".join(lacking)}')
        t_wall0 = time.monotonic()
        while stop.signum is None:
            if not _play_once(reader, pubs, clock_pub, report, options.rate, total, stop,
                              progress):
                break
            report.loops += 1
            if not options.loop:
                break
        report.wall_time_s = time.monotonic() - t_wall0
        # reliable topics: let the last messages arrive before the publishers go (the
        # acknowledgements can take up to a DDS heartbeat period, about 3 s)
        for pub in every.values():
            pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
    finally:
        report.wall_time_s = report.wall_time_s or time.monotonic() - t_wall0
        report.stopped = signal.Signals(stop.signum).name if stop.signum else None
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        stop.restore()
    return report


def _wait_for_subscribers(pubs: dict[str, Any], n: int, timeout: float, stop: _Stop,
                          log: Callable[[str], None]) -> bool:
    log(f'waiting for {n} subscriber(s) on each of {len(pubs)} topics')
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(p.get_subscription_count() >= n for p in pubs.values()):
            return stop.sleep_until(time.monotonic() + SETTLE_S)
        if not stop.sleep_until(time.monotonic() + 0.05):
            return False
    return False


def _play_once(reader: BagReader, pubs: dict[str, Any], clock_pub: Any, report: PlayReport,
               rate: float, total: int, stop: _Stop,
               progress: Callable[[int, int], None] | None) -> bool:
    """One pass through the bag; False if stopped. With ``clock_pub``, each message is
    preceded by a /clock of its log time (at most one per CLOCK_PERIOD_NS)."""
    t_bag0: int | None = None
    last_clock: int | None = None
    clock_msg = None
    if clock_pub is not None:
        from rosgraph_msgs.msg import Clock
        clock_msg = Clock()
    t_wall0 = time.monotonic()
    for i, m in enumerate(reader.messages(topics=list(pubs)), 1):
        if t_bag0 is None:
            t_bag0 = m.log_time_ns
        due = t_wall0 + (m.log_time_ns - t_bag0) / 1e9 / rate
        if due > time.monotonic() and not stop.sleep_until(due):
            return False
        if stop.event.is_set():
            return False
        if clock_msg is not None and (last_clock is None or
                                      m.log_time_ns - last_clock >= CLOCK_PERIOD_NS):
            last_clock = m.log_time_ns
            ns_to_stamp(m.log_time_ns, clock_msg.clock)
            clock_pub.publish(clock_msg)
            report.published[topics.CLOCK] += 1
        pubs[m.topic].publish(m.data)
        report.published[m.topic] += 1
        if progress is not None:
            progress(i, total)
    return True


def describe(report: PlayReport) -> str:
    n = sum(report.published.values())
    head = (f'played {n} messages on {len(report.published)} topics in '
            f'{report.wall_time_s:.2f} s' + (f' ({report.loops} loops)' if report.loops > 1
                                             else ''))
    if report.stopped:
        head += f', stopped by {report.stopped}'
    if report.damaged:
        head += f'; skipped {len(report.damaged)} damaged chunks (run `auv-bag repair`)'
    width = max((len(t) for t in report.published), default=0)
    return '\n'.join([head] + [f'  {t:<{width}}  {c:>9}' for t, c in report.published.items()])


__all__ = ['CLOCK_CHOICES', 'PlayOptions', 'PlayReport', 'describe', 'play',
           'project_topics', 'qos_for', 'select']

