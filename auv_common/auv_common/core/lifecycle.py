"""The standard ROS 2 lifecycle state machine (pure): rcl_lifecycle's default states,
transitions and labels, with every request checked before the node's callback runs, so
that an invalid one (activate while active, an unknown id or label) is answered as
refused and never raised.

A request runs as rcl_lifecycle runs it: the public transition (``configure`` ...) leads
to its transition state (``configuring`` ...), where the node's callback for it decides
the result: ``success`` to the goal state, ``failure`` back to where it started,
``error`` to ``errorprocessing``, whose callback then decides between ``unconfigured``
and ``finalized``. Every step is handed to ``on_step`` (the node publishes it as a
lifecycle_msgs/TransitionEvent).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

UNCONFIGURED, INACTIVE, ACTIVE, FINALIZED = 1, 2, 3, 4
CONFIGURING, CLEANINGUP, SHUTTINGDOWN, ACTIVATING, DEACTIVATING, ERRORPROCESSING = (
    10, 11, 12, 13, 14, 15)
STATE_LABELS: dict[int, str] = {
    0: 'unknown', UNCONFIGURED: 'unconfigured', INACTIVE: 'inactive', ACTIVE: 'active',
    FINALIZED: 'finalized', CONFIGURING: 'configuring', CLEANINGUP: 'cleaningup',
    SHUTTINGDOWN: 'shuttingdown', ACTIVATING: 'activating', DEACTIVATING: 'deactivating',
    ERRORPROCESSING: 'errorprocessing'}
CONFIGURE, CLEANUP, ACTIVATE, DEACTIVATE = 1, 2, 3, 4
UNCONFIGURED_SHUTDOWN, INACTIVE_SHUTDOWN, ACTIVE_SHUTDOWN = 5, 6, 7
SUCCESS, FAILURE, ERROR = 'success', 'failure', 'error'       # what a callback returns
RESULT_LABELS = {SUCCESS: 'transition_success', FAILURE: 'transition_failure',
                 ERROR: 'transition_error'}
# each transition state's callback, by the name the node registers it under
CALLBACKS = {CONFIGURING: 'configure', CLEANINGUP: 'cleanup', SHUTTINGDOWN: 'shutdown',
             ACTIVATING: 'activate', DEACTIVATING: 'deactivate', ERRORPROCESSING: 'error'}


@dataclass(frozen=True)
class Transition:
    id: int
    label: str
    start: int
    goal: int

    @property
    def start_label(self) -> str:
        return STATE_LABELS[self.start]

    @property
    def goal_label(self) -> str:
        return STATE_LABELS[self.goal]


def _results(base: int, state: int, success: int, failure: int, error: int
             ) -> tuple[Transition, ...]:
    return (Transition(base, RESULT_LABELS[SUCCESS], state, success),
            Transition(base + 1, RESULT_LABELS[FAILURE], state, failure),
            Transition(base + 2, RESULT_LABELS[ERROR], state, error))


# rcl_lifecycle's default graph, in its order (what ~/get_transition_graph lists)
GRAPH: tuple[Transition, ...] = (
    Transition(CONFIGURE, 'configure', UNCONFIGURED, CONFIGURING),
    *_results(10, CONFIGURING, INACTIVE, UNCONFIGURED, ERRORPROCESSING),
    Transition(CLEANUP, 'cleanup', INACTIVE, CLEANINGUP),
    *_results(20, CLEANINGUP, UNCONFIGURED, INACTIVE, ERRORPROCESSING),
    Transition(ACTIVATE, 'activate', INACTIVE, ACTIVATING),
    *_results(30, ACTIVATING, ACTIVE, INACTIVE, ERRORPROCESSING),
    Transition(DEACTIVATE, 'deactivate', ACTIVE, DEACTIVATING),
    *_results(40, DEACTIVATING, INACTIVE, ACTIVE, ERRORPROCESSING),
    Transition(UNCONFIGURED_SHUTDOWN, 'shutdown', UNCONFIGURED, SHUTTINGDOWN),
    Transition(INACTIVE_SHUTDOWN, 'shutdown', INACTIVE, SHUTTINGDOWN),
    Transition(ACTIVE_SHUTDOWN, 'shutdown', ACTIVE, SHUTTINGDOWN),
    *_results(50, SHUTTINGDOWN, FINALIZED, FINALIZED, ERRORPROCESSING),
    *_results(60, ERRORPROCESSING, UNCONFIGURED, FINALIZED, FINALIZED),
)
Callback = Callable[[str], str]        # (the state it starts from) -> SUCCESS/FAILURE/ERROR


class LifecycleMachine:
    """The node's lifecycle state; :meth:`request` runs a public transition.

    ``callbacks``: name in CALLBACKS -> callback (a missing one succeeds). A callback that
    raises, or returns anything but SUCCESS/FAILURE/ERROR, counts as ERROR."""

    def __init__(self, callbacks: Mapping[str, Callback],
                 on_step: Callable[[Transition], None] | None = None) -> None:
        self._callbacks = dict(callbacks)
        self.on_step = on_step
        self.state = UNCONFIGURED
        self.last_error: str | None = None     # what the last callback that raised said

    @property
    def label(self) -> str:
        return STATE_LABELS[self.state]

    def available(self) -> list[Transition]:
        """The transitions a request may ask for now (none while one is running)."""
        return [t for t in GRAPH if t.start == self.state and t.start not in CALLBACKS]

    def find(self, transition_id: int, label: str = '') -> Transition | None:
        """The available transition with ``label`` (if given: rclpy looks a label up
        first) or else ``transition_id``; None if there is none."""
        for t in self.available():
            if (t.label == label) if label else (t.id == transition_id):
                return t
        return None

    def refusal(self, transition_id: int, label: str = '') -> str | None:
        """Why a request for ``label`` / ``transition_id`` cannot run now, or None."""
        if self.find(transition_id, label) is not None:
            return None
        asked = repr(label) if label else f'id {transition_id}'
        offered = ', '.join(f'{t.label} [{t.id}]' for t in self.available()) or 'none'
        return f'transition {asked} is not available in state {self.label} ({offered})'

    def request(self, transition_id: int, label: str = '') -> tuple[bool, str]:
        """(success, what happened) of a requested transition; an unavailable one
        changes nothing and is refused with the reason."""
        refusal = self.refusal(transition_id, label)
        if refusal is not None:
            return False, refusal
        start = self.state
        transition = self.find(transition_id, label)
        self._step(transition)
        result = self._run_callback(start)
        if result == ERROR:
            self._step(self._result(ERROR))
            result_of_error = self._run_callback(start)
            self._step(self._result(result_of_error))
            return False, (f'{transition.label} failed with an error ({self.last_error}); '
                           f'now {self.label}')
        self._step(self._result(result))
        if result == SUCCESS:
            return True, f'{transition.label}: now {self.label}'
        return False, f'{transition.label} refused by the node; still {self.label}'

    def _run_callback(self, start: int) -> str:
        callback = self._callbacks.get(CALLBACKS[self.state])
        if callback is None:
            return SUCCESS
        try:
            result = callback(STATE_LABELS[start])
        except Exception as exc:        # noqa: BLE001 - a callback's fault is an ERROR result
            self.last_error = f'{type(exc).__name__}: {exc}'
            return ERROR
        if result not in RESULT_LABELS:
            self.last_error = f'callback returned {result!r}'
            return ERROR
        if result == ERROR:
            self.last_error = 'the callback returned error'
        return result

    def _result(self, result: str) -> Transition:
        label = RESULT_LABELS[result]
        return next(t for t in GRAPH if t.start == self.state and t.label == label)

    def _step(self, transition: Transition) -> None:
        self.state = transition.goal
        if self.on_step is not None:
            self.on_step(transition)
