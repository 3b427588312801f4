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

    Two views of the same loss on the way from the publishers: ``lost_dds``, the
    middleware's message-lost count, and ``lost_sequence``, gaps in the publication
    sequence numbers (counted while the topic has exactly one publisher: the message info
    carries no publisher id to tell several apart; what a publisher sent before the
    recorder's first sample from it cannot be told from what it sent before the recorder
    joined, and is not counted). Fast DDS reports both for a reliable reader whose
    publisher dropped samples from its history; ``lost`` takes the larger, so one loss is
    not counted twice. ``lost_queue_full``: taken but not written because the writer's
    queue had reached its memory limit.
    """

    received: int = 0
    lost_dds: int = 0
    lost_sequence: int = 0
    lost_queue_full: int = 0
    _last_sequence: int | None = field(default=None, repr=False)

    @property
    def lost(self) -> int:
        return max(self.lost_dds, self.lost_sequence) + self.lost_queue_full

    def observe_sequence(self, sequence: int, single_publisher: bool) -> int:
        """Account for one message's publication sequence number; the gap before it."""
        last, self._last_sequence = self._last_sequence, (sequence if single_publisher
                                                          else None)
        if not single_publisher or last is None or sequence <= 0:
            return 0
        if sequence <= last:        # a restarted publisher counts from 1 again
            return 0
        gap = sequence - last - 1
        self.lost_sequence += gap
        return gap

    def as_dict(self, written: int) -> dict[str, int]:
        return {'received': self.received, 'written': written, 'lost': self.lost,
                'lost_dds': self.lost_dds, 'lost_sequence': self.lost_sequence,
                'lost_queue_full': self.lost_queue_full}


def recording_record(losses: Mapping[str, TopicLoss], written: Mapping[str, int]
                     ) -> dict[str, str]:
    """The ``auv_recording`` metadata record: topic -> JSON of its counts."""
    return {topic: json.dumps(loss.as_dict(written.get(topic, 0)), sort_keys=True)
            for topic, loss in sorted(losses.items())}


def loss_summary(losses: Mapping[str, TopicLoss]) -> str:
    """One line for the log: 'nothing lost' or the topics that lost messages."""
    lossy = {t: loss for t, loss in losses.items() if loss.lost}
    if not lossy:
        return 'nothing lost'
    return 'lost ' + ', '.join(
        f'{t}: {x.lost} of {x.received + max(x.lost_dds, x.lost_sequence)} (middleware '
        f'{x.lost_dds}, sequence gaps {x.lost_sequence}, queue full {x.lost_queue_full})'
        for t, x in sorted(lossy.items()))


__all__ = ['RELIABLE_VOLATILE', 'RequestedQos', 'TopicLoss', 'TopicSelection', 'is_pattern',
           'loss_summary', 'recording_record', 'requested_qos']
