"""The runs of a sweep as auv-sim runs them offline: each checked by auv-sim's own parser
and configuration before any run, those the batch engine takes grouped into batches, and
a task (a batch, or one run) simulated on a worker into one record per run.

A record is ``{"id", "argv", "summary", "error"}``: ``summary`` is what ``auv-sim ARGV
--summary FILE`` writes, without its ``run`` block (wall-clock timings of one machine), or
null with ``error`` saying why the run did not run (what auv-sim refuses, a run that
diverged). A batch's runs equal their offline runs to 1e-9 (test_batch.py); a run that
diverges in a batch is run alone, so its record is the offline run's in every case.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

from auv_common.core.metrics import summarize

from ..batch import run_batch, unsupported
from ..cli import RefusedArgv, offline_config, refusing_parser
from ..offline import SimulationDiverged, run_offline
from ..scenario import SimConfig
from .spec import Run
from .store import encode

MAX_BATCH = 500             # runs per task: past a few hundred a batch gains little per run
Task = list[tuple[int, list[str]]]      # (run id, argv) of each run of one task


def record(run_id: int, argv: Sequence[str], summary: dict[str, Any] | None = None,
           error: str | None = None) -> dict[str, Any]:
    return {'id': run_id, 'argv': list(argv), 'summary': summary, 'error': error}


@dataclass(frozen=True)
class Finished:
    """A finished task as its worker returns it: the records already encoded (the
    worker's time, not the client's), their ids and how many failed."""

    ids: list[int]
    failed: int
    lines: bytes


def finished_task(task: Task) -> Finished:
    """:func:`run_task`, encoded for runs.jsonl (what a worker runs)."""
    records = run_task(task)
    return Finished([r['id'] for r in records], sum(r['error'] is not None for r in records),
                    encode(records))


def with_config(summary: dict[str, Any], config: SimConfig) -> dict[str, Any]:
    """auv-sim's summary of an offline run of ``config`` (its ``run`` block left out)."""
    summary.pop('run', None)
    # as JSON has it (lists, not tuples), so that a record compares with a summary file
    summary['config'] = json.loads(json.dumps({**config.as_dict(), 'transport': 'offline'}))
    return summary


@dataclass
class Checked:
    """The runs of a sweep checked before any run: groups of runs the batch engine
    simulates together, runs it does not take (run one by one), and the records of the
    runs auv-sim refuses."""

    groups: list[Task] = field(default_factory=list)
    singles: Task = field(default_factory=list)
    refused: list[dict[str, Any]] = field(default_factory=list)

    @property
    def runnable(self) -> int:
        return len(self.singles) + sum(map(len, self.groups))

    def tasks(self, threads: int, max_batch: int = MAX_BATCH) -> list[Task]:
        """Each group in batches of at most ``max_batch`` runs (about one per worker
        thread for a small sweep), each single run a task of its own; by first run id."""
        tasks: list[Task] = [[run] for run in self.singles]
        for members in self.groups:
            size = max(1, min(max_batch, math.ceil(len(members) / max(1, threads))))
            tasks += [members[i:i + size] for i in range(0, len(members), size)]
        return sorted(tasks, key=lambda task: task[0][0])


def check(runs: Iterable[Run]) -> Checked:
    """Every run through auv-sim's parser and configuration, and into a batch group."""
    parser = refusing_parser()
    out = Checked()
    firsts: list[SimConfig] = []        # the first configuration of each group
    for run in runs:
        entry = (run.id, list(run.argv))
        try:
            config = offline_config(run.argv, parser)
        except RefusedArgv as exc:
            out.refused.append(record(run.id, run.argv, error=str(exc)))
            continue
        if unsupported([config]) is not None:
            out.singles.append(entry)
            continue
        for first, members in zip(firsts, out.groups):
            if unsupported([first, config]) is None:
                members.append(entry)
                break
        else:
            firsts.append(config)
            out.groups.append([entry])
    return out


def run_task(task: Task) -> list[dict[str, Any]]:
    """The records of one task's runs (on a worker): a batch, or each run alone."""
    parser = refusing_parser()
    configs: list[SimConfig | None] = []
    out: dict[int, dict[str, Any]] = {}
    for run_id, argv in task:
        try:
            configs.append(offline_config(argv, parser))
        except RefusedArgv as exc:
            out[run_id] = record(run_id, argv, error=str(exc))
            configs.append(None)
    ready = [(run, c) for run, c in zip(task, configs) if c is not None]
    batched = len(ready) > 1 and unsupported([c for _, c in ready]) is None
    if batched:
        result = run_batch([c for _, c in ready])
        for ((run_id, argv), config), summary, diverged in zip(ready, result.summaries,
                                                               result.diverged.tolist()):
            out[run_id] = (run_alone(run_id, argv, config) if diverged
                           else record(run_id, argv, with_config(summary, config)))
    else:
        for (run_id, argv), config in ready:
            out[run_id] = run_alone(run_id, argv, config)
    return [out[run_id] for run_id, _ in task]


def run_alone(run_id: int, argv: Sequence[str], config: SimConfig) -> dict[str, Any]:
    """The record of one offline run, as auv-sim runs it."""
    try:
        return record(run_id, argv, with_config(summarize(run_offline(config)), config))
    except (SimulationDiverged, ValueError) as exc:     # auv-sim's exit 1 and 2
        return record(run_id, argv, error=str(exc))
