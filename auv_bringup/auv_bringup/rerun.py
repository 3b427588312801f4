"""Replays a bag's odometry and reference through the controller core, offline, and compares
the commands it computes with the recorded ones.

This is how a new gain set or law is judged on a log from the real vehicle before it goes
to sea: same inputs, same code as controller_node (``ControllerCore``), only the
parameters differ. With the recorded parameters the rerun reproduces the recorded
commands exactly (a check that the log and the code agree).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS, ControllerNodeConfig
from auv_adaptive_control.controller_core import ControllerCore
from auv_bag import bulk
from auv_bag.reader import BagError, BagReader, TopicInfo
from auv_bag.roles import ROLES, recorded_roles
from auv_common.core.metrics import AXES
from auv_common.core.reference import ReferenceSample
from auv_common.ros import topics

INPUTS = (topics.ODOM, topics.REFERENCE, topics.CMD_WRENCH)


@dataclass
class RerunResult:
    """Recorded and rerun commands on the stamps that have both, plus what was skipped."""

    t_ns: np.ndarray                 # (N,) compared stamps
    recorded: np.ndarray             # (N, 4) body-frame [X, Y, Z, N] as recorded
    rerun: np.ndarray                # (N, 4) as the core computes it now
    parameters: dict[str, Any]       # every controller parameter of the rerun
    overrides: dict[str, Any]        # what differs from the recorded parameters
    steps: int = 0                   # odometry samples the core was stepped on
    skipped: dict[str, int] = field(default_factory=dict)
    ignored_recorded: list[str] = field(default_factory=list)   # unknown to this version

    def differences(self) -> dict[str, dict[str, float | None]]:
        """Per axis max |rerun - recorded| and its RMS (None without compared samples)."""
        if len(self.t_ns) == 0:
            empty = {a: None for a in AXES}
            return {'max_abs': dict(empty), 'rms': dict(empty)}
        d = self.rerun - self.recorded
        return {'max_abs': {a: float(v) for a, v in zip(AXES, np.max(np.abs(d), axis=0))},
                'rms': {a: float(v) for a, v in zip(AXES, np.sqrt(np.mean(d ** 2, axis=0)))}}

    def summary(self, bag: str) -> dict[str, Any]:
        return {'bag': bag, 'law': self.parameters.get('law'), 'overrides': self.overrides,
                'parameters': self.parameters, 'samples_compared': int(len(self.t_ns)),
                'steps': self.steps, 'skipped': dict(self.skipped),
                'ignored_recorded_parameters': list(self.ignored_recorded),
                'difference': self.differences(),
                'units': {'x': 'N', 'y': 'N', 'z': 'N', 'psi': 'N m'}}


def parse_param(text: str) -> tuple[str, Any]:
    """'name=value', value parsed as JSON (numbers, lists, true/false), else as text."""
    name, sep, raw = text.partition('=')
    if not sep or not name.strip():
        raise ValueError(f'--param expects NAME=VALUE, got {text!r}')
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return name.strip(), value


def recorded_parameters(metadata: Mapping[str, Mapping[str, str]]) -> dict[str, Any] | None:
    """The controller's parameters as recorded in the bag (None if not recorded)."""
    text = metadata.get('auv_node_parameters', {}).get('controller')
    if text is None:
        return None
    try:
        values = json.loads(text)
    except json.JSONDecodeError as exc:
        raise BagError(f'recorded controller parameters are not JSON: {exc}') from None
    if not isinstance(values, dict):
        raise BagError(f'recorded controller parameters are not a JSON object: {text!r}')
    return values


def build_config(recorded: Mapping[str, Any], overrides: Mapping[str, Any]
                 ) -> tuple[ControllerNodeConfig, dict[str, Any], list[str]]:
    """Config and full parameter values of recorded + overrides, and the recorded names
    this controller no longer has (a bag from an older version: they are left out and
    reported). ValueError if a value is invalid or an override is unknown."""
    known = {s.name for s in CONTROLLER_PARAMETERS.specs}
    ignored = sorted(k for k in recorded if k not in known and k not in overrides)
    merged = {**{k: v for k, v in recorded.items() if k in known}, **overrides}
    values = CONTROLLER_PARAMETERS.values(merged)
    return CONTROLLER_PARAMETERS.build(values), values, ignored


def select_topics(recorded: Mapping[str, TopicInfo], namespace: str | None,
                  metadata: Mapping[str, Mapping[str, str]] | None = None) -> dict[str, str]:
    """Leaf (odom, reference, cmd_wrench) -> recorded topic of the project's type: the
    topic the bag names for that role (remapped or not), else by name; BagError if
    missing or ambiguous (a topic of another type is not a candidate)."""
    roles = {ROLES[role].default: topic for role, topic in recorded_roles(metadata or {}).items()}
    out: dict[str, str] = {}
    available = list(recorded)
    for leaf in INPUTS:
        if namespace is not None:
            wanted = topics.resolve(leaf, namespace)
            found = [t for t in available if t == wanted]
        elif leaf in roles:
            found = [t for t in available if t == roles[leaf]]
        else:
            found = [t for t in available if topics.leaf(t) == leaf]
        found = [t for t in found if recorded[t].type == topics.TYPES[leaf]]
        if not found:
            where = f' under namespace {namespace!r}' if namespace is not None else ''
            raise BagError(f'no {leaf} topic{where} in the bag (topics: '
                           f'{", ".join(available) or "none"}): not a controller log')
        if len(found) > 1:
            raise BagError(f'several {leaf} topics ({", ".join(found)}): choose one '
                           'with --namespace')
        out[leaf] = found[0]
    return out


def _read(reader: BagReader, names: dict[str, str],
          progress: Callable[[int, int], None] | None
          ) -> tuple[bulk.Decoded, bulk.Windows, bulk.Decoded]:
    """Odometry states in recorded order, the valid reference windows and the commands,
    decoded a topic at a time (bulk.py)."""
    msgs = reader.messages_by_topic(list(names.values()), progress)
    return (bulk.odometry_states(msgs[names[topics.ODOM]].data),
            bulk.reference_windows(msgs[names[topics.REFERENCE]].data),
            bulk.wrench_commands(msgs[names[topics.CMD_WRENCH]].data))


def rerun_controller(bag: str | Path, overrides: Mapping[str, Any], *,
                     namespace: str | None = None, every_sample: bool = False,
                     progress: Callable[[int, int], None] | None = None) -> RerunResult:
    """Step a fresh ControllerCore on the bag's odometry and compare with its commands.

    As controller_node does: each odometry stamp is used once, in recorded order, only
    if it is finite, newer than the last one used, and a recorded reference window
    covers it (the last-starting such window, as the bag analysis takes it). By default
    only the samples the recorded controller answered (a recorded command has their
    stamp) are used: the estimate then integrates over the same steps as it did live
    (in realtime the node skips a sample that came before its reference, or a stale
    one). ``every_sample`` uses all of them, e.g. for a log of another controller.
    Raises BagError for an unreadable or foreign bag, ValueError for invalid parameters.
    """
    with BagReader(Path(bag)) as reader:
        metadata = reader.metadata()
        names = select_topics(reader.topics(), namespace, metadata)
        recorded = recorded_parameters(metadata)
        config, values, ignored = build_config(recorded or {}, overrides)
        odom, windows, cmd = _read(reader, names, progress)
    if not len(odom.stamp_ns):
        raise BagError(f'{bag}: no odometry messages recorded'
                       + (f' that decode ({len(odom.malformed)} malformed)'
                          if odom.malformed else ''))
    cmd_t, cmd_first = np.unique(cmd.stamp_ns, return_index=True)     # first per stamp
    commands = dict(zip(cmd_t.tolist(), cmd.values[cmd_first]))
    cover = windows.covering(odom.stamp_ns)
    covered = cover >= 0
    desired = [np.zeros((len(cover), 4)) for _ in range(3)]
    if covered.any():
        for out, column in zip(desired, windows.sample(odom.stamp_ns[covered], cover[covered])):
            out[covered] = column
    core = ControllerCore(config)
    skipped = {'no_reference': 0, 'non_finite': 0, 'repeated_or_older': 0,
               'not_answered_when_recorded': 0, 'no_recorded_command': 0,
               'invalid_reference': len(windows.malformed),
               'malformed_odometry': len(odom.malformed),
               'malformed_command': len(cmd.malformed)}
    t_out: list[int] = []
    rec_out: list[np.ndarray] = []
    new_out: list[np.ndarray] = []
    last: int | None = None
    steps = 0
    for k, (t_ns, row) in enumerate(zip(odom.stamp_ns.tolist(), odom.values)):
        eta, eta_dot = row[:4], row[4:]
        if not (np.all(np.isfinite(eta)) and np.all(np.isfinite(eta_dot))):
            skipped['non_finite'] += 1
            continue
        if last is not None and t_ns <= last:
            skipped['repeated_or_older'] += 1
            continue
        recorded_tau = commands.get(t_ns)
        if recorded_tau is None and not every_sample:
            skipped['not_answered_when_recorded'] += 1
            continue
        if not covered[k]:
            skipped['no_reference'] += 1
            continue
        tau = core.step(t_ns, eta, eta_dot, ReferenceSample(desired[0][k], desired[1][k],
                                                            desired[2][k]))
        last = t_ns
        steps += 1
        if recorded_tau is None:
            skipped['no_recorded_command'] += 1
            continue
        t_out.append(t_ns)
        rec_out.append(recorded_tau)
        new_out.append(tau)
    known = {s.name for s in CONTROLLER_PARAMETERS.specs}
    base = CONTROLLER_PARAMETERS.values({k: v for k, v in (recorded or {}).items()
                                         if k in known})
    changed = {k: v for k, v in values.items() if base.get(k) != v}
    return RerunResult(t_ns=np.array(t_out, dtype=np.int64),
                       recorded=np.array(rec_out).reshape(-1, 4),
                       rerun=np.array(new_out).reshape(-1, 4),
                       parameters=values, overrides=changed, steps=steps, skipped=skipped,
                       ignored_recorded=ignored)


def _cell(v: float | None) -> str:
    return f'{v:12.4g}' if v is not None and math.isfinite(v) else f'{"-":>12}'


def format_result(result: RerunResult) -> str:
    """A short table for the terminal."""
    d = result.differences()
    lines = [f'controller rerun: law {result.parameters.get("law")}, '
             f'{result.steps} samples stepped, {len(result.t_ns)} compared with the '
             'recorded commands']
    if result.overrides:
        lines.append('  changed parameters: ' + ', '.join(
            f'{k}={json.dumps(v)}' for k, v in result.overrides.items()))
    else:
        lines.append('  parameters: as recorded')
    if result.ignored_recorded:
        lines.append('  recorded parameters unknown to this controller, left out: '
                     + ', '.join(result.ignored_recorded))
    skipped = {k: v for k, v in result.skipped.items() if v}
    if skipped:
        lines.append('  skipped: ' + ', '.join(f'{k} {v}' for k, v in skipped.items()))
    lines.append(f'  {"axis":<5} {"max |diff|":>12} {"RMS diff":>12}  unit')
    units = {'x': 'N', 'y': 'N', 'z': 'N', 'psi': 'N m'}
    for a in AXES:
        mx, rms = d['max_abs'][a], d['rms'][a]
        lines.append(f'  {a:<5} {_cell(mx)} {_cell(rms)}  {units[a]}')
    return '\n'.join(lines)


__all__ = ['RerunResult', 'build_config', 'format_result', 'parse_param',
           'recorded_parameters', 'rerun_controller', 'select_topics']
