"""What ``auv-bag info`` prints: a bag's time span in its own clock, its topics and their
rates, what the recording lost, which chunks are damaged, the run and every node's
parameters, each once and one per line.

Every chunk is read once (a damaged one is named with the messages it held and the
counts shown are what can be read). Times are the bag's log times: sim time for a
recorder that ran with ``use_sim_time`` (a simulated run lasts its simulated duration,
its rates are per simulated second), else the receive time on the recording computer.
"""
from __future__ import annotations

import datetime as _dt
import json
from typing import Any, Callable, Mapping

from .reader import EPOCH_STAMP_NS, BagReader
from .recorder_core import (
    FAILURE_RECORD,
    PARAMETERS_FQN_RECORD,
    PARAMETERS_RECORD,
    RECORDING_RECORD,
    RUN_RECORD,
    own_parameters,
)
from .repair import REPAIR_RECORD
from .roles import CONTROLLER_KEY, ROLES, ROLES_RECORD

SHOWN = {RUN_RECORD, PARAMETERS_RECORD, PARAMETERS_FQN_RECORD, RECORDING_RECORD,
         FAILURE_RECORD, ROLES_RECORD, REPAIR_RECORD}


def value_text(value: Any) -> str:
    """A parameter or JSON value on one line: numbers as they are, lists in brackets."""
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(', ', ': '))


def _json(text: str) -> Any:
    try:
        return json.loads(text)
    except (json.JSONDecodeError, TypeError):
        return text


def _clock(bag: BagReader, run: Mapping[str, str]) -> str:
    """'sim' if the log times are sim time, else 'wall'."""
    if run.get('log_time') == 'sim':
        return 'sim'
    if run.get('log_time') == 'receive':
        return 'wall'
    return 'wall' if bag.end_time_ns >= EPOCH_STAMP_NS else 'sim'


def _time(ns: int, clock: str) -> str:
    if clock == 'sim':
        return f'{ns / 1e9:.3f} s'
    stamp = _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.timezone.utc)
    return stamp.isoformat(timespec='milliseconds')


def _header(bag: BagReader, clock: str, damaged: bool) -> list[str]:
    size = bag.mcap_path.stat().st_size
    readable = bag.readable_counts()
    known = [n for n in readable.values() if n is not None]
    lines = [f'Bag:       {bag.bag_dir or bag.mcap_path}',
             f'File:      {bag.mcap_path.name} ({size / 2**20:.1f} MiB, {bag.chunk_count} '
             'chunks)']
    what = ('sim time: the recorder ran with use_sim_time; seconds are simulated'
            if clock == 'sim' else 'wall clock: when the recorder received each message')
    lines.append(f'Duration:  {bag.duration_ns / 1e9:.3f} s ({what})')
    if bag.message_count:
        lines.append(f'Span:      {_time(bag.start_time_ns, clock)} to '
                     f'{_time(bag.end_time_ns, clock)}')
    if damaged:
        lines.append(f'Messages:  {sum(known)} readable of {bag.message_count} '
                     f'(the rest in damaged chunks)')
    else:
        lines.append(f'Messages:  {bag.message_count}')
    return lines


def _topics(bag: BagReader, clock: str) -> list[str]:
    info, readable, spans = bag.topics(), bag.readable_counts(), bag.topic_times()
    unit = 'Hz, sim' if clock == 'sim' else 'Hz'
    rows = []
    for name, ti in info.items():
        n = readable.get(name)
        count = f'{n}' if n == ti.count else f'{"?" if n is None else n} of {ti.count}'
        first, last = spans.get(name, (0, 0))
        rate = f'{(ti.count - 1) / ((last - first) / 1e9):.1f}' \
            if ti.count > 1 and last > first else ''
        rows.append((name, ti.type, count, rate))
    head = ('topic', 'type', 'messages', f'rate ({unit})')
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(4)]
    lines = [f'Topics:    {len(rows)}']
    for r in [head, *rows]:
        lines.append(f'  {r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}  {r[2]:>{widths[2]}}  '
                     f'{r[3]:>{widths[3]}}'.rstrip())
    return lines


def _roles(meta: Mapping[str, Mapping[str, str]]) -> list[str]:
    record = meta.get(ROLES_RECORD)
    if not record:
        return ['Roles:     not recorded (the tools take the default topic names)']
    width = max(len(role) for role in ROLES)
    return [f'Roles:     the topics of {record.get(CONTROLLER_KEY, "the controller")}',
            *(f'  {role:<{width}}  {record[role]}' for role in ROLES if record.get(role))]


def _recording(meta: Mapping[str, Mapping[str, str]]) -> list[str]:
    record = meta.get(RECORDING_RECORD)
    lines = []
    if record is None:
        if 'host' in meta.get(RUN_RECORD, {}):      # the recorder's bag, never closed by it
            lines.append('Recording: no loss record (the recorder did not close this bag)')
    else:
        lossy = {}
        for topic, text in record.items():
            counts = _json(text)
            if isinstance(counts, dict) and counts.get('lost'):
                lossy[topic] = counts
        if not lossy:
            lines.append('Recording: nothing lost')
        else:
            lines.append('Recording: lost messages')
            for topic, c in sorted(lossy.items()):
                causes = ', '.join(f'{k[5:].replace("_", " ")} {v}' for k, v in c.items()
                                   if k.startswith('lost_') and v)
                lines.append(f'  {topic}: {c["lost"]} of {c.get("received", 0) + c["lost"]}'
                             f' ({causes})')
    failure = meta.get(FAILURE_RECORD)
    if failure:
        lines.append(f'  writing stopped: {failure.get("reason", "")}; '
                     f'{failure.get("lost_span_s", "?")} s of log time not in the file')
    return lines


def _damage(bag: BagReader, origin: int) -> list[str]:
    if not bag.damaged:
        return []
    where = bag.bag_dir or bag.mcap_path
    lines = [f'Damaged:   {len(bag.damaged)} of {bag.chunk_count} chunks cannot be read; '
             f'run `auv-bag repair {where}`']
    lines += [f'  {d.describe(origin)}' for d in bag.damaged.values()]
    return lines


def _repair(meta: Mapping[str, Mapping[str, str]]) -> list[str]:
    record = meta.get(REPAIR_RECORD)
    if not record:
        return []
    lost = _json(record.get('lost', '{}'))
    what = ', '.join(f'{t} {n}' for t, n in lost.items()) if isinstance(lost, dict) else ''
    return [f'Repaired:  from {record.get("original", "?")}; '
            f'{record.get("chunks_skipped", "0")} chunks skipped'
            + (f' (lost {what})' if what else '')]


def _run(meta: Mapping[str, Mapping[str, str]]) -> list[str]:
    run = meta.get(RUN_RECORD)
    if not run:
        return []
    lines = ['Run:']
    for key, value in run.items():
        doc = _json(value) if value[:1] in '{[' else value
        if isinstance(doc, dict):
            lines.append(f'  {key}:')
            lines += [f'    {k}: {value_text(v)}' for k, v in doc.items()]
        else:
            lines.append(f'  {key}: {value_text(doc)}')
    return lines


def _parameters(meta: Mapping[str, Mapping[str, str]]) -> list[str]:
    """Each node once: as read from it while recording (fully qualified), else as the
    run configured it."""
    read = {fqn: _json(text) for fqn, text in meta.get(PARAMETERS_FQN_RECORD, {}).items()}
    given = meta.get(PARAMETERS_RECORD, {})
    short = {fqn.rsplit('/', 1)[-1] for fqn in read}
    nodes = [(fqn, values, 'read from the node') for fqn, values in sorted(read.items())]
    nodes += [(name, _json(text), 'as configured') for name, text in sorted(given.items())
              if name not in short]
    if not nodes:
        return []
    lines = ['Parameters:']
    for name, values, source in nodes:
        lines.append(f'  {name} ({source}):')
        if not isinstance(values, dict):
            lines.append(f'    {value_text(values)}')
            continue
        for key, value in sorted(own_parameters(values).items()):
            lines.append(f'    {key}: {value_text(value)}')
    return lines


def _others(meta: Mapping[str, Mapping[str, str]]) -> list[str]:
    lines = []
    for name, record in meta.items():
        if name in SHOWN:
            continue
        lines.append(f'{name}:')
        for key, value in record.items():
            first, *more = value.splitlines() or ['']
            lines.append(f'  {key}: {first}')
            lines += [f'  {"":<{len(key)}}  {line}' for line in more]
    return lines


def describe(bag: BagReader, progress: Callable[[int, int], None] | None = None
             ) -> list[str]:
    """The lines of ``auv-bag info`` for an open bag (every chunk is read once)."""
    bag.verify(progress)
    meta = bag.metadata()
    clock = _clock(bag, meta.get(RUN_RECORD, {}))
    origin = 0 if clock == 'sim' else bag.start_time_ns
    return [*_header(bag, clock, bool(bag.damaged)), *_damage(bag, origin),
            *_topics(bag, clock), *_roles(meta), *_recording(meta), *_repair(meta),
            *_run(meta), *_parameters(meta), *_others(meta)]


__all__ = ['describe', 'value_text']
