"""The controller's supervisor states over a recorded run, from its /diagnostics: which
spans of time it was ACTIVE (commanding from the law) and why it was not otherwise.

Each status of the controller (named ``<node>: adaptive control``) carries its state and
reason (keys ``state``, ``reason``) and is stamped with the controller's clock, the clock
of the odometry stamps it answers (sim time in a simulation), so the segments select
samples by their stamps. A state holds from its first status to the first status of the
next state; the last segment ends at the last status.

Statuses come every second and soon after a change, so a change happened somewhere
between the last status of one state and the first of the next. The law's samples (an
odometry stamp answered by a command and an estimate) exist only while the controller
commands, so a sample in such a gap next to an ACTIVE segment is ACTIVE time, and so is
one stamped like the status at its ends (a status published in the same instant as the
first or last command: the stamps of a simulation's first step are all 0); so are
samples before the first status if it says ACTIVE, and after the last if it does. A
sample inside a non-ACTIVE segment (an e-stop, the controller inactive) is not.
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
    start_ns: int                   # its first status
    end_ns: int                     # the next state's first status (the last: its last)
    reason: str
    last_status_ns: int | None = None   # its last status (None: its end)

    @property
    def last_ns(self) -> int:
        return self.end_ns if self.last_status_ns is None else self.last_status_ns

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
    runs: list[list] = []           # [state, first stamp, last stamp, reason]
    for t, state, reason in statuses:
        if runs and runs[-1][0] == state:
            runs[-1][2] = t
        else:
            runs.append([state, t, t, reason])
    return [Segment(state, first, runs[k + 1][1] if k + 1 < len(runs) else last, reason,
                    last)
            for k, (state, first, last, reason) in enumerate(runs)]


def active_mask(stamps_ns: np.ndarray, found: Sequence[Segment]) -> np.ndarray:
    """Which ``stamps_ns`` are ACTIVE time: an ACTIVE segment from the last status of
    the state before it (or from the start) to the first status of the next (or to the
    end), both included; see the module docstring."""
    mask = np.zeros(len(stamps_ns), dtype=bool)
    for k, seg in enumerate(found):
        if seg.state != ACTIVE:
            continue
        after = stamps_ns >= found[k - 1].last_ns if k > 0 else True
        before = stamps_ns <= found[k + 1].start_ns if k + 1 < len(found) else True
        mask |= after & before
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
