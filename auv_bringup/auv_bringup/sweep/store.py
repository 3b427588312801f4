"""A sweep's files in its output directory: DIR/runs.jsonl, one JSON record per finished
run, appended whole, and DIR/results.csv, one row per run, from it.

Appends are one ``write`` of whole lines to a file opened with O_APPEND, then fsync: a
sweep killed at any moment leaves whole records. If the OS still left part of a line at
the end (a write cut short), reading drops it and its run runs again.
"""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

RUNS_FILE = 'runs.jsonl'
RESULTS_FILE = 'results.csv'
REPORT_FILE = 'report.md'
RECORD_KEYS = ('id', 'argv', 'summary', 'error')


class RunsFileError(ValueError):
    """runs.jsonl holds something that is not a sweep's record (it is left as it is)."""


class RunsFile:
    """DIR/runs.jsonl: :meth:`scan` the records in it, :meth:`append` finished ones."""

    def __init__(self, directory: Path) -> None:
        self.path = directory / RUNS_FILE
        self.offsets: dict[int, int] = {}       # run id -> where its line starts
        self.repeated = 0                       # lines of an id seen before (ignored)
        self.dropped = 0                        # bytes of an unfinished last line

    def scan(self) -> Iterator[dict[str, Any]]:
        """Every record in the file, first occurrence of each id, in file order; an
        unfinished last line is cut off the file (so that appends start on a new line)."""
        self.offsets.clear()
        self.repeated = 0
        if not self.path.exists():
            return
        with open(self.path, 'rb') as f:
            offset = 0
            for number, line in enumerate(f, 1):
                if not line.endswith(b'\n'):
                    self.dropped = len(line)
                    break
                rec = parse_record(line, f'{self.path} line {number}')
                if rec['id'] in self.offsets:
                    self.repeated += 1
                else:
                    self.offsets[rec['id']] = offset
                    yield rec
                offset += len(line)
        if self.dropped:
            os.truncate(self.path, offset)

    def records_by_id(self) -> Iterator[dict[str, Any]]:
        """The records found by the last :meth:`scan`, in id order."""
        if not self.offsets:
            return
        with open(self.path, 'rb') as f:
            for run_id in sorted(self.offsets):
                f.seek(self.offsets[run_id])
                yield parse_record(f.readline(), f'{self.path} run {run_id}')

    def append(self, records: Iterable[dict[str, Any]]) -> None:
        records = list(records)
        self.append_lines(encode(records), [r['id'] for r in records])

    def append_lines(self, data: bytes, ids: list[int]) -> None:
        """Whole lines (the records of ``ids``, in order) in one write, then on disk
        (fsync)."""
        if not data:
            return
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            offset = os.fstat(fd).st_size
            written = os.write(fd, data)
            if written != len(data):
                raise OSError(f'{self.path}: wrote {written} of {len(data)} bytes')
            os.fsync(fd)
        finally:
            os.close(fd)
        for run_id, line in zip(ids, data.splitlines(keepends=True)):
            self.offsets.setdefault(run_id, offset)
            offset += len(line)


def encode(records: Iterable[dict[str, Any]]) -> bytes:
    """The records as runs.jsonl's lines: one compact JSON object a line."""
    return b''.join(json.dumps(r, separators=(',', ':')).encode() + b'\n' for r in records)


def parse_record(line: bytes, where: str) -> dict[str, Any]:
    try:
        rec = json.loads(line)
    except ValueError as exc:
        raise RunsFileError(f'{where} is not JSON ({exc})') from None
    if (not isinstance(rec, dict) or tuple(rec) != RECORD_KEYS
            or not isinstance(rec['id'], int) or not isinstance(rec['argv'], list)
            or not isinstance(rec['summary'], (dict, type(None)))
            or not isinstance(rec['error'], (str, type(None)))):
        raise RunsFileError(f'{where} is not a run record ({", ".join(RECORD_KEYS)})')
    return rec


# --- results.csv ---------------------------------------------------------------------------
def flat_numbers(summary: dict[str, Any], prefix: str = '') -> Iterator[tuple[str, Any]]:
    """(dotted key, value) of every number or null of a summary, its config left out."""
    for key, value in summary.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            if name != 'config':
                yield from flat_numbers(value, f'{name}.')
        elif value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            yield name, value


def write_results(path: Path, options: list[str],
                  rows: Callable[[], Iterable[tuple[dict, dict]]]) -> int:
    """results.csv of the (run options, record) pairs ``rows()`` gives in id order: the
    id, the options, the error, then every number of the summaries (the keys of all
    runs, in the order first seen: a 6-DOF run adds roll and pitch); rows written."""
    numbers: dict[str, None] = {}
    for _, rec in rows():
        if rec['summary'] is not None:
            numbers.update((k, None) for k, _ in flat_numbers(rec['summary']))
    tmp = path.with_name(path.name + '.tmp')
    count = 0
    with open(tmp, 'w', newline='') as f:
        out = csv.writer(f)
        out.writerow(['id', *options, 'error', *numbers])
        for values, rec in rows():
            found = dict(flat_numbers(rec['summary'])) if rec['summary'] else {}
            out.writerow([str(rec['id']), *(_cell(values.get(o)) for o in options),
                          rec['error'] or '', *(_cell(found.get(k)) for k in numbers)])
            count += 1
    tmp.replace(path)
    return count


def _cell(value: Any) -> str:
    if value is None:
        return ''
    if isinstance(value, list):
        return ','.join(map(_cell, value))
    return repr(value) if isinstance(value, float) else str(value)
