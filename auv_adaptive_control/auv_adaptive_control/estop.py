"""The e-stop (pure): the latch and its release, and the hold after a start until every
latched e-stop publisher has been heard.

The latch is set by any ``true`` and a ``false`` never clears it. A release is refused
while any publisher may still say ``true``: a transient-local publisher whose kept
samples say so (the node reads them at the release with a new subscription, which every
such publisher answers with what it keeps: one publisher's ``false`` cannot hide
another's ``true``), or any publisher that said ``true`` within ``ESTOP_RECENT_S`` (a
volatile publisher's present state cannot be read back, only what it sends).

After a start, a latched e-stop published before it reaches the node only once DDS has
discovered its publisher, which takes up to the participants' announcement period when
the first announcements are missed: :class:`StartupHold` keeps the first command back
for ``listen`` seconds, then until the transient-local subscription has matched every
latched publisher the graph shows and heard one sample after each new match.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

ESTOP_RECENT_S = 2.0        # a true this recent, from any publisher, refuses a release
SAMPLE_WAIT_S = 1.0         # after a new latched publisher matched: how long its sample is awaited


@dataclass
class EstopLatch:
    latched: bool = False
    reason: str = ''
    last_true: dict[str, float] = field(default_factory=dict)    # by subscription

    def message(self, source: str, value: bool, now: float) -> bool:
        """A message on the subscription ``source``; True if it latched just now."""
        if not value:
            return False
        self.last_true[source] = now
        if self.latched:
            return False
        self.latched, self.reason = True, f'e-stop latched by a true on {source}'
        return True

    def release(self, now: float, latched_values: Sequence[bool] = (),
                unread: str | None = None) -> tuple[bool, str]:
        """(released, why). ``latched_values``: what the transient-local publishers keep,
        read at this moment; ``unread``: why some of them could not be read (refuses)."""
        trues = sum(1 for v in latched_values if v)
        if trues:
            return False, (f'a transient-local e-stop publisher still says true ({trues} of '
                           f'{len(latched_values)} kept samples): publish false there, or stop '
                           'it, then release')
        if unread:
            return False, f'the latched e-stop publishers could not all be read: {unread}'
        for source, t in sorted(self.last_true.items()):
            if 0.0 <= now - t <= ESTOP_RECENT_S:
                return False, (f'{source} said true {now - t:.1f} s ago (a release needs '
                               f'{ESTOP_RECENT_S:g} s without one)')
        if not self.latched:
            return True, 'e-stop was not latched'
        self.latched, self.reason = False, ''
        return True, 'e-stop released'


@dataclass
class StartupHold:
    """Why the first command after a start waits for the e-stop, or nothing once it has
    been heard. Times: seconds on the steady clock (discovery and delivery are)."""

    until: float                    # end of the listen window
    listen: float                   # its length, for the reason
    matched: int = 0                # latched publishers the transient-local subscription has
    in_graph: int = 0               # latched (reliable, transient-local) publishers listed
    sample_due: float | None = None  # a newly matched publisher's sample awaited until then
    done: bool = False

    def set_matched(self, count: int, now: float) -> None:
        if count > self.matched:
            self.sample_due = now + SAMPLE_WAIT_S
        self.matched = count

    def sample(self) -> None:
        """A message arrived on the transient-local subscription."""
        self.sample_due = None

    def reason(self, now: float) -> str | None:
        if self.done:
            return None
        if now < self.until:
            return (f'listening {self.listen:g} s after the start for a latched e-stop before '
                    'the first command')
        if self.in_graph > self.matched:
            return (f'the e-stop subscription has matched {self.matched} of the '
                    f'{self.in_graph} latched e-stop publishers listed: waiting for the rest')
        if self.sample_due is not None and now < self.sample_due:
            return 'waiting for the last message of a latched e-stop publisher just matched'
        self.done = True
        return None
