"""auv-sweep: the runs of SPEC.yaml, each auv-sim's offline loop, on a Dask cluster (an
existing scheduler, or a local cluster of this machine's CPUs), into DIR/runs.jsonl,
DIR/results.csv and DIR/report.md.

The same command with the same --out resumes: the runs already in runs.jsonl are kept and
skipped. Ctrl-C stops cleanly (every finished run kept). A run auv-sim refuses, or one
that diverges, is a row with its error. Offline runs start no DDS. docs/sweeps.md.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any, Sequence, TextIO

from auv_common.core.outputs import missing_parent

from ..cli import refusing_parser
from ..progress import format_duration
from . import cluster
from .execution import MAX_BATCH, Checked, Finished, check
from .report import collect, write_report
from .spec import SpecError, SweepSpec, load_spec
from .store import REPORT_FILE, RESULTS_FILE, RUNS_FILE, RunsFile, RunsFileError, write_results

REFRESH_S = 0.5


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='auv-sweep', description=__doc__.split('\n\n')[0])
    p.add_argument('spec', type=Path, metavar='SPEC.yaml',
                   help='base, grid and samples of the runs (docs/sweeps.md)')
    p.add_argument('--out', type=Path, required=True, metavar='DIR',
                   help='where runs.jsonl, results.csv and report.md go; the same DIR '
                   'again resumes')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='an existing Dask scheduler, e.g. tcp://10.0.0.5:8786 (its '
                       'workers started from the project\'s environment)')
    where.add_argument('--workers', type=int, metavar='N',
                       help=f'a local cluster of N worker processes (default: the CPUs, '
                       f'{os.cpu_count()} here)')
    p.add_argument('--batch', type=int, default=MAX_BATCH, metavar='RUNS',
                   help=f'at most RUNS runs per task for the batch engine (default '
                   f'{MAX_BATCH}); a smaller task loses less when a worker is lost')
    return p


class Stop:
    """SIGINT or SIGTERM: the first asks the sweep to stop after what is in flight is
    cancelled; a second one stops at once (every finished run is on disk either way)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old = {s: signal.signal(s, self._on_signal)
                     for s in (signal.SIGINT, signal.SIGTERM)}

    def _on_signal(self, signum: int, _frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def __call__(self) -> bool:
        return self.signum is not None

    def restore(self) -> None:
        for s, handler in self._old.items():
            signal.signal(s, handler)


class Progress:
    """Runs done, failed, rate and ETA on one line of a terminal (nothing elsewhere)."""

    def __init__(self, total: int, before: int, stream: TextIO = sys.stderr) -> None:
        self.total, self.before, self.stream = total, before, stream
        self.done = self.failed = 0             # in this invocation
        self.shown = bool(getattr(stream, 'isatty', lambda: False)())
        self.t0 = time.monotonic()
        self.next = 0.0

    def add(self, done: int, failed: int) -> None:
        self.done += done
        self.failed += failed

    def tick(self, force: bool = False) -> None:
        now = time.monotonic()
        if not self.shown or (now < self.next and not force):
            return
        self.next = now + REFRESH_S
        text = f'auv-sweep: {self.before + self.done} / {self.total} runs'
        if self.failed:
            text += f' ({self.failed} failed)'
        rate = self.done / (now - self.t0) if now > self.t0 else 0.0
        if rate > 0:
            left = (self.total - self.before - self.done) / rate
            text += f', {rate:.3g} runs/s, ETA {format_duration(left)}'
        self.stream.write('\r' + text.ljust(70))
        self.stream.flush()

    def close(self) -> None:
        if self.shown:
            self.tick(force=True)
            self.stream.write('\n')
            self.stream.flush()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``auv-sweep``: 0 (every run has its row), 1 (tasks failed: runs left
    to a resume), 2 (usage, a bad spec or output directory), 130/143 when stopped."""
    try:
        return _main(argv)
    except KeyboardInterrupt:               # before the runs start, or a second Ctrl-C
        print('auv-sweep: stopped by SIGINT; every finished run is kept', file=sys.stderr)
        return 128 + signal.SIGINT


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error(f'--workers must be at least 1, got {args.workers}')
    if args.batch < 1:
        parser.error(f'--batch must be at least 1, got {args.batch}')
    try:
        spec = load_spec(args.spec, refusing_parser())
    except SpecError as exc:
        parser.error(f'{args.spec}: {exc}')
    problem = missing_parent(args.out / RUNS_FILE) if args.out.is_dir() else (
        f'{args.out} is not a directory' if args.out.exists() else missing_parent(args.out))
    if problem:
        parser.error(f'--out: {problem}')
    args.out.mkdir(exist_ok=True)
    runs_file = RunsFile(args.out)
    try:
        done = resume_check(runs_file, spec)
    except (RunsFileError, SpecError) as exc:
        parser.error(str(exc))
    if runs_file.dropped:
        print(f'auv-sweep: dropped an unfinished last line of {runs_file.path} (its run '
              'runs again)', file=sys.stderr)
    checked = check(r for r in spec.runs() if r.id not in done)
    if not done and not checked.runnable:
        parser.error(f'{args.spec}: auv-sim refuses every run; run '
                     f'{checked.refused[0]["id"]}: {checked.refused[0]["error"]}')
    runs_file.append(checked.refused)
    left = checked.runnable
    points = f'{spec.grid_points} grid point{"s" * (spec.grid_points != 1)}'
    print(f'auv-sweep: {len(spec)} runs ({points} x {spec.n}); '
          f'{len(done)} already in {runs_file.path}'
          + (f'; {len(checked.refused)} refused by auv-sim (rows with the reason)'
             if checked.refused else '')
          + (f'; {left} to run' if left else '; nothing to run'))
    status = _run(args, spec, checked, runs_file, len(done) + len(checked.refused)) if left else 0
    return status if status == 2 else _finish(args, spec, runs_file, status)


def resume_check(runs_file: RunsFile, spec: SweepSpec) -> set[int]:
    """The ids already in runs.jsonl, each checked to be the spec's run of that id."""
    done = set()
    for rec in runs_file.scan():
        if not 0 <= rec['id'] < len(spec) or tuple(rec['argv']) != spec.run_at(rec['id']).argv:
            raise SpecError(f'{runs_file.path} holds run {rec["id"]} with other options than '
                            'this spec gives it (another spec, or an edited one): give '
                            'another --out')
        done.add(rec['id'])
    return done


def _run(args: argparse.Namespace, spec: SweepSpec, checked: Checked, runs_file: RunsFile,
         before: int) -> int:
    """The checked runs on the cluster: the exit status."""
    stop = Stop()
    progress = Progress(len(spec), before)
    where = (f'the scheduler at {args.scheduler}' if args.scheduler else
             f'a local cluster of {args.workers or os.cpu_count()} workers')
    try:
        with cluster.connect(args.scheduler, args.workers or os.cpu_count() or 1) as client:
            if not cluster.wait_for_workers(
                    client, stop, lambda text: print(f'auv-sweep: {text}', file=sys.stderr)):
                return 128 + stop.signum
            for note in cluster.check_workers(client):
                print(f'auv-sweep: warning: {note}', file=sys.stderr)
            tasks = checked.tasks(cluster.threads(client), args.batch)
            print(f'auv-sweep: {checked.runnable} runs in {len(tasks)} tasks on {where}')

            def finished(task: Finished) -> None:
                runs_file.append_lines(task.lines, task.ids)
                progress.add(len(task.ids), task.failed)
            outcome = cluster.run_tasks(client, tasks, finished, stop, progress.tick)
    except cluster.ClusterError as exc:
        print(f'auv-sweep: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:               # a second Ctrl-C: no clean stop of the cluster
        progress.close()
        print(f'auv-sweep: stopped at once; every finished run is in {runs_file.path}',
              file=sys.stderr)
        return 128 + (stop.signum or signal.SIGINT)
    finally:
        stop.restore()
    progress.close()
    if outcome.stopped:
        print(f'auv-sweep: stopped by {signal.Signals(stop.signum).name}: {progress.done} '
              f'runs finished now, every one kept; the same command resumes', file=sys.stderr)
        return 128 + stop.signum
    if outcome.failures:
        print(f'auv-sweep: {outcome.undone} tasks failed ({outcome.failures[0]}); their runs '
              'are left to the same command, which runs them again', file=sys.stderr)
        return 1
    return 0


def _finish(args: argparse.Namespace, spec: SweepSpec, runs_file: RunsFile, status: int
            ) -> int:
    """results.csv and report.md from runs.jsonl as it is (every record in it: those it
    held, read by :func:`resume_check`, and those appended since), and the last lines."""
    def pairs():
        for rec in runs_file.records_by_id():
            yield spec.run_at(rec['id']).options, rec
    write_results(args.out / RESULTS_FILE, spec.option_names, pairs)
    runs = collect(pairs())
    write_report(args.out, spec, args.spec.name, runs)
    failed = len(runs.failed)
    print(f'auv-sweep: {len(runs.ids)} of {len(spec)} runs in {runs_file.path} '
          f'({len(runs.ids) - failed} done, {failed} failed)')
    print(f'auv-sweep: report {args.out / REPORT_FILE}, table {args.out / RESULTS_FILE}')
    if len(runs.ids) < len(spec):
        print('auv-sweep: to run the rest: the same command again')
    return status


if __name__ == '__main__':
    sys.exit(main())
