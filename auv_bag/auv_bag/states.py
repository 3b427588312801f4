"""The controller's supervisor states over a recorded run, from its /diagnostics: which
spans of time it was ACTIVE (commanding from the law) and why it was not otherwise.

Each status of the controller (named ``<node>: adaptive control``) carries its state and
reason (keys ``state``, ``reason``) and is stamped with the controller's clock, the clock
of the odometry stamps it answers (sim time in a simulation), so the segments select
samples by their stamps. A state holds from its first status to the first status of the
next state; the last segment ends at the last status.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np

from auv_common.core.timebase import stamp_to_ns

from .reader import TopicMessages, decode

CONTROLLER_STATUS_SUFFIX = ': adaptive control'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
ACTIVE = 'ACTIVE'


@dataclass(frozen=True)
class Segment:
    state: str
    start_ns: int
    end_ns: int
    reason: str

    def as_dict(self, origin_ns: int = 0) -> dict[str, object]:
        return {'state': self.state, 'start_s': (self.start_ns - origin_ns) / 1e9,
                'end_s': (self.end_ns - origin_ns) / 1e9, 'reason': self.reason}


def controller_statuses(diagnostics: Iterable[object]) -> list[tuple[int, str, str]]:
    """(stamp ns, state, reason) of every controller status in DiagnosticArray messages,
    in stamp order."""
    out = []
    for array in diagnostics:
        t = stamp_to_ns(array.header.stamp)
        for status in array.status:
            if not status.name.endswith(CONTROLLER_STATUS_SUFFIX):
                continue
            values = {kv.key: kv.value for kv in status.values}
            state = values.get('state', '').upper()
            if state:
                out.append((t, state, values.get('reason', '')))
    out.sort(key=lambda s: s[0])
    return out


def segments(statuses: Sequence[tuple[int, str, str]]) -> list[Segment]:
    """Consecutive statuses of one state as one segment, its reason the first one's."""
    found: list[Segment] = []
    for t, state, reason in statuses:
        if found and found[-1].state == state:
            continue
        if found:
            last = found[-1]
            found[-1] = Segment(last.state, last.start_ns, t, last.reason)
        found.append(Segment(state, t, t, reason))
    if found and statuses:
        last = found[-1]
        found[-1] = Segment(last.state, last.start_ns, statuses[-1][0], last.reason)
    return found


def active_mask(stamps_ns: np.ndarray, found: Sequence[Segment]) -> np.ndarray:
    """Which ``stamps_ns`` fall in an ACTIVE segment (start included, end excluded, the
    last segment's end included)."""
    mask = np.zeros(len(stamps_ns), dtype=bool)
    for k, seg in enumerate(found):
        if seg.state != ACTIVE:
            continue
        upper = stamps_ns <= seg.end_ns if k == len(found) - 1 else stamps_ns < seg.end_ns
        mask |= (stamps_ns >= seg.start_ns) & upper
    return mask


def recorded_segments(messages: TopicMessages) -> list[Segment]:
    """The segments of a bag's /diagnostics messages (``BagReader.messages_by_topic``);
    a message that does not decode is left out."""
    decoded = []
    for raw in messages.data:
        try:
            decoded.append(decode(DIAGNOSTICS_TYPE, raw))
        except Exception:       # noqa: BLE001 - a malformed status is no state
            continue
    return segments(controller_statuses(decoded))
