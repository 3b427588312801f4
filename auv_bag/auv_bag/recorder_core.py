"""What the recorder decides without ROS: which topics, with which QoS, and what was lost.

Pure (stdlib only), so the rules are tested without DDS. Topic names and QoS arrive as
plain strings: absolute topic names, and the rosbag2 QoS names of ``bag.writer``
(``reliable`` / ``best_effort``, ``transient_local`` / ``volatile``).
"""
from __future__ import annotations

import fnmatch
import json
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping, Sequence

GLOB_CHARACTERS = frozenset('*?[')
# the recorder's MCAP metadata records
RUN_RECORD = 'auv_run'                               # the run and the recorder's facts
PARAMETERS_RECORD = 'auv_node_parameters'            # node short name -> JSON values
PARAMETERS_FQN_RECORD = 'auv_node_parameters_fqn'    # fully qualified name -> JSON values
RECORDING_RECORD = 'auv_recording'                   # topic -> JSON counts of loss
FAILURE_RECORD = 'auv_recording_failure'             # why writing stopped, and when


# parameters every rclpy/rclcpp node has: they describe ROS, not the node's configuration
ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service')
ROS_PARAMETER_PREFIXES = ('qos_overrides.',)


def own_parameters(values: Mapping[str, object]) -> dict[str, object]:
    """``values`` without the parameters every ROS node has."""
    return {k: v for k, v in values.items()
            if k not in ROS_PARAMETERS and not k.startswith(ROS_PARAMETER_PREFIXES)}


def is_pattern(name: str) -> bool:
    return any(c in GLOB_CHARACTERS for c in name)


@dataclass(frozen=True)
class TopicSelection:
    """Absolute topic names and glob patterns to record.

    ``*`` in a pattern matches across ``/`` (``/auv/*`` includes ``/auv/reference/pose``).
    Hidden topics (a path element starting with ``_``) are recorded only when named
    exactly, as ``ros2 bag record`` does.
    """

    names: frozenset[str]
    patterns: tuple[str, ...]

    @classmethod
    def build(cls, entries: Sequence[str], resolve: Callable[[str], str],
              namespace: str) -> TopicSelection:
        """``entries`` as given: relative names resolve through ``resolve`` (ROS rules,
        remappings included), relative patterns are taken under ``namespace``."""
        names: set[str] = set()
        patterns: list[str] = []
        for entry in entries:
            text = entry.strip()
            if not text:
                raise ValueError(f'topics: empty entry in {list(entries)}')
            if is_pattern(text):
                patterns.append(text if text.startswith('/') else
                                f"{namespace.rstrip('/')}/{text}")
            else:
                names.add(resolve(text))
        return cls(frozenset(names), tuple(patterns))

    def matches(self, topic: str) -> bool:
        if topic in self.names:
            return True
        if any(part.startswith('_') for part in topic.split('/')):
            return False
        return any(fnmatch.fnmatchcase(topic, p) for p in self.patterns)


@dataclass(frozen=True)
class RequestedQos:
    """Reliability and durability a recording subscription requests."""

    reliable: bool
    transient_local: bool


RELIABLE_VOLATILE = RequestedQos(True, False)


def requested_qos(offered: Iterable[tuple[str, str]], force_best_effort: bool = False,
                  when_none: RequestedQos = RELIABLE_VOLATILE) -> RequestedQos:
    """The strongest request every offered (reliability, durability) pair matches: a
    reliable request gets nothing from a best-effort publisher, a transient-local one
    nothing from a volatile publisher. No publisher yet: ``when_none`` (what the topic's
    publishers are expected to offer)."""
    pairs = list(offered)
    if not pairs:
        return RequestedQos(when_none.reliable and not force_best_effort,
                            when_none.transient_local)
    reliable = not force_best_effort and all(r == 'reliable' for r, _d in pairs)
    transient_local = all(d == 'transient_local' for _r, d in pairs)
    return RequestedQos(reliable, transient_local)


@dataclass
class TopicLoss:
    """What the recorder took off DDS for one topic and what went missing on the way.

    The publication sequence number of each sample counts per publisher from 1, so
    while a topic has one publisher they tell what never arrived: a first sample with
    number n means n - 1 were sent before the recorder matched the publisher
    (``lost_before_match``: a recorder that joined late, a restarted publisher), a jump
    from n to n + k + 1 means k were lost between (``lost_sequence``). The message info
    names no publisher, so with several publishers at once neither is counted
    (``several_publishers`` says so). ``lost_dds`` is the middleware's own count of
    samples it knows it lost; Fast DDS reports a loss both ways, so ``lost`` takes the
    larger view. ``lost_queue_full``: taken but refused because the writer's queue had
    reached its memory limit; ``lost_write``: taken but not in the file because
    writing failed (disk full, file size limit, I/O error), set when the bag is closed.
    """

    received: int = 0
    lost_dds: int = 0
    lost_sequence: int = 0
    lost_before_match: int = 0
    lost_queue_full: int = 0
    lost_write: int = 0
    several_publishers: bool = False
    _last_sequence: int | None = field(default=None, repr=False)
    _seen: bool = field(default=False, repr=False)

    @property
    def lost(self) -> int:
        on_the_way = max(self.lost_dds, self.lost_sequence + self.lost_before_match)
        return on_the_way + self.lost_queue_full + self.lost_write

    def observe_sequence(self, sequence: int, single_publisher: bool) -> int:
        """Account for one sample's publication sequence number (0: the middleware gives
        none); the messages it shows missing before it."""
        first, self._seen = not self._seen, True
        if not single_publisher:
            self.several_publishers = True
            self._last_sequence = None      # which publisher stays is not known
            return 0
        if sequence <= 0:
            return 0
        last, self._last_sequence = self._last_sequence, sequence
        if last is None:
            if not first:                   # one publisher left of several: no baseline
                return 0
        elif sequence > last:
            gap = sequence - last - 1
            self.lost_sequence += gap
            return gap
        # the topic's first sample, or a new publisher (a restart counts from 1 again)
        self.lost_before_match += sequence - 1
        return sequence - 1

    def as_dict(self, written: int) -> dict[str, int | bool]:
        return {'received': self.received, 'written': written, 'lost': self.lost,
                'lost_dds': self.lost_dds, 'lost_sequence': self.lost_sequence,
                'lost_before_match': self.lost_before_match,
                'lost_queue_full': self.lost_queue_full, 'lost_write': self.lost_write,
                'several_publishers': self.several_publishers}


@dataclass(frozen=True)
class WriteFailure:
    """Why the recorder stopped writing and which span of log time is missing: from the
    last message in the file to the last one received (nanoseconds of log time)."""

    reason: str
    written_until_ns: int
    lost_until_ns: int

    def as_record(self) -> dict[str, str]:
        return {'reason': self.reason, 'written_until_ns': str(self.written_until_ns),
                'lost_until_ns': str(self.lost_until_ns),
                'lost_span_s': f'{max(0, self.lost_until_ns - self.written_until_ns) / 1e9:.3f}'}


def recording_record(losses: Mapping[str, TopicLoss], written: Mapping[str, int]
                     ) -> dict[str, str]:
    """The ``auv_recording`` metadata record: topic -> JSON of its counts."""
    return {topic: json.dumps(loss.as_dict(written.get(topic, 0)), sort_keys=True)
            for topic, loss in sorted(losses.items())}


def _causes(x: TopicLoss) -> str:
    parts = {'before the recorder matched': x.lost_before_match,
             'sequence gaps': x.lost_sequence, 'middleware': x.lost_dds,
             'queue full': x.lost_queue_full, 'not written': x.lost_write}
    return ', '.join(f'{what} {n}' for what, n in parts.items() if n)


def recording_status(losses: Mapping[str, TopicLoss], failure: str | None
                     ) -> tuple[str, str]:
    """Level ('OK', 'WARN', 'ERROR') and message of the recorder's status: ERROR once the
    bag cannot be written (the reason), WARN once something was lost, else OK."""
    if failure is not None:
        return 'ERROR', f'cannot write the bag: {failure}'
    lost = sum(x.lost for x in losses.values())
    if lost:
        return 'WARN', f'recording, {lost} messages lost: {loss_summary(losses)}'
    return 'OK', 'recording, nothing lost'


def loss_summary(losses: Mapping[str, TopicLoss]) -> str:
    """One line for the log: 'nothing lost' or the topics that lost messages."""
    lossy = {t: loss for t, loss in losses.items() if loss.lost}
    if not lossy:
        return 'nothing lost'
    return 'lost ' + ', '.join(f'{t}: {x.lost} ({_causes(x)})' for t, x in sorted(lossy.items()))


__all__ = ['FAILURE_RECORD', 'PARAMETERS_FQN_RECORD', 'PARAMETERS_RECORD', 'RECORDING_RECORD',
           'RUN_RECORD', 'RELIABLE_VOLATILE', 'RequestedQos',
           'TopicLoss', 'TopicSelection', 'WriteFailure', 'is_pattern', 'loss_summary',
           'own_parameters', 'recording_record', 'recording_status', 'requested_qos']
