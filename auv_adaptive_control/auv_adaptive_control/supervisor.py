"""The controller's safety supervisor (pure): one state with one reason, from which the
node decides what goes out on cmd_wrench.

States, highest precedence first (when several apply, the first one wins):
  ESTOP     the e-stop is latched                              -> safe output (zero)
  FAULT     the law or estimate went non-finite / overflowed   -> safe output
  INACTIVE  the lifecycle is not active (the reason says why if the node
            deactivated itself: the e-stop)                    -> safe output
  CONFLICT  more than one odometry/reference source            -> safe output
  NAVIGATION the odometry is not followed: it jumped, crept or chattered,
            or its roll or pitch is beyond the bound (admission.py) -> safe output
  STALE     no command went out for output_timeout (inputs stopped, stale or
            rejected: the reason says which)                   -> safe output (or,
            with watchdog_action hold, the last command as it was, for hold_timeout)
  WAITING   active, but no command has gone out yet            -> safe output
  ACTIVE    commands from the law (the reason says so while they hold the pose of an
            activation until the first reference)
Times are seconds on the node's timeout clock (steady, or sim time when the node runs
on sim time); the node feeds events in and asks :meth:`Supervisor.decide`.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from .estop import EstopLatch

ESTOP, FAULT, INACTIVE, CONFLICT, NAVIGATION, STALE, WAITING, ACTIVE = (
    'ESTOP', 'FAULT', 'INACTIVE', 'CONFLICT', 'NAVIGATION', 'STALE', 'WAITING', 'ACTIVE')
PRECEDENCE = (ESTOP, FAULT, INACTIVE, CONFLICT, NAVIGATION, STALE, WAITING, ACTIVE)
# states in which the law may still compute a command for a fresh, valid sample (the
# command then makes the state ACTIVE); in the others nothing is computed
MAY_COMMAND = (STALE, WAITING, ACTIVE)
INPUTS = ('odometry', 'reference')
WARN_WINDOW_S = 1.0       # rejections this recent make an ACTIVE status WARN


@dataclass
class Supervisor:
    output_timeout: float
    input_timeout: float
    lifecycle: str = 'unconfigured'
    lifecycle_note: str = ''            # why the lifecycle is where it is, if not asked for
    fault: str | None = None
    last_input: dict[str, float] = field(default_factory=dict)   # accepted, by input
    last_command: float | None = None
    publishers: dict[str, int] = field(default_factory=lambda: dict.fromkeys(INPUTS, 0))
    regression: tuple[float, str] | None = None     # (when, what) of the last one
    source_conflicts: int = 0
    rejected: Counter = field(default_factory=Counter)           # since the start
    rejected_since_command: Counter = field(default_factory=Counter)
    last_rejection: float | None = None
    estop: EstopLatch = field(default_factory=EstopLatch)
    startup_hold: str | None = None     # why no first command yet, besides the inputs
    navigation: str | None = None       # why the odometry is not followed (admission)
    holding: str | None = None          # ACTIVE's reason while the activation hold commands

    # --- events ----------------------------------------------------------------------
    def accepted(self, what: str, now: float) -> None:
        self.last_input[what] = now

    def reject(self, reason: str, now: float) -> int:
        """Count a rejected message; returns the count of ``reason`` so far."""
        self.rejected[reason] += 1
        self.rejected_since_command[reason] += 1
        self.last_rejection = now
        return self.rejected[reason]

    def commanded(self, now: float) -> None:
        self.last_command = now
        self.rejected_since_command.clear()

    def set_publishers(self, what: str, count: int) -> bool:
        """The number of publishers on an input; True when a second source appeared.
        Strict: the controller cannot tell which publisher a sample came from, so two
        are a conflict even when one of them is a source that died without leaving the
        graph (its DDS lease has not expired yet); the reason says so."""
        before = self._too_many(what)
        self.publishers[what] = count
        if self._too_many(what) and not before:
            self.source_conflicts += 1
            return True
        return False

    def _too_many(self, what: str) -> bool:
        return self.publishers[what] > 1

    def stamp_regression(self, what: str, detail: str, now: float) -> None:
        self.regression = (now, f'{what} stamps went back ({detail})')
        self.source_conflicts += 1

    def set_fault(self, reason: str) -> None:
        if self.fault is None:
            self.fault = reason

    def restart(self) -> None:
        """A new start (activation, estimate reset): no command yet, no fault."""
        self.fault = None
        self.last_command = None
        self.rejected_since_command.clear()

    # --- decision --------------------------------------------------------------------
    def decide(self, now: float) -> tuple[str, str]:
        """(state, reason) at ``now``, by precedence."""
        if self.estop.latched:
            return ESTOP, self.estop.reason
        if self.fault is not None:
            return FAULT, self.fault
        if self.lifecycle != 'active':
            note = f': {self.lifecycle_note}' if self.lifecycle_note else ''
            return INACTIVE, f'lifecycle {self.lifecycle}{note}'
        conflict = self._conflict(now)
        if conflict:
            return CONFLICT, conflict
        if self.navigation is not None:
            return NAVIGATION, self.navigation
        if self.last_command is None:
            return WAITING, self.startup_hold or self._waiting_reason(now)
        age = now - self.last_command
        if age > self.output_timeout:       # whatever the cause: the reason says which
            return STALE, f'no command for {age:.2f} s: ' + self._details(now)
        return ACTIVE, self.holding or 'commanding'

    def holds(self, now: float, hold_timeout: float) -> bool:
        """Whether STALE's output may still be the last command (watchdog_action hold):
        for ``hold_timeout`` after it went out, never longer."""
        return self.last_command is not None and now - self.last_command <= hold_timeout

    def recent_rejections(self, now: float) -> bool:
        return self.last_rejection is not None and now - self.last_rejection <= WARN_WINDOW_S

    def _conflict(self, now: float) -> str | None:
        many = [f'{n} {what} publishers (a source that died stays listed until its '
                'DDS lease expires)' for what, n in self.publishers.items()
                if self._too_many(what)]
        if self.regression is not None and now - self.regression[0] <= self.input_timeout:
            many.append(self.regression[1])
        return ', '.join(many) or None

    def _late_inputs(self, now: float, timeout: float) -> list[str]:
        late = []
        for what in INPUTS:
            t = self.last_input.get(what)
            if t is None:
                late.append(f'no {what}')
            elif now - t > timeout:
                late.append(f'no {what} accepted for {now - t:.2f} s')
        return late

    def _rejections(self) -> str:
        if not self.rejected_since_command:
            return ''
        n = sum(self.rejected_since_command.values())
        kinds = ', '.join(sorted(self.rejected_since_command))
        return f'{n} samples rejected ({kinds})'

    def _details(self, now: float) -> str:
        parts = [*self._late_inputs(now, self.output_timeout), self._rejections()]
        return ', '.join(p for p in parts if p) or 'inputs fresh, no sample answered'

    def _waiting_reason(self, now: float) -> str:
        parts = [*self._late_inputs(now, self.input_timeout), self._rejections()]
        return 'no command yet: ' + (', '.join(p for p in parts if p) or 'inputs arriving')

