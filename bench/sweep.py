"""Benchmark: auv-sweep on a local Dask cluster against run_batch's process pool.

The same 1000 runs (alpha0 ~ U(0.25, 1.5), the paper's circle, 60 s at dt 0.01 s), from
one spec: (a) run_batch over a process pool of W processes, one batch per process, as
bench/offline_batch.py runs it; (b) the sweep's engine on a local cluster of W workers
(one thread each): its tasks handed out by the windowed loop, every record appended to
a runs.jsonl and fsynced, at the default batch size and at a smaller one; the two
interleaved, repeat by repeat, on warm workers (pool and cluster start not timed);
(c) ``auv-sweep`` end to end, once (cluster start, the check, the runs, the report).
Beside it the costs that bound a sweep on many workers: the loop's per-task overhead
(no-op tasks through the same loop), the check of a run before the sweep, a record's
append. The scaling to many workers is derived from those measurements.

    python bench/sweep.py [--runs 1000] [--workers 2] [--repeats 3]
                          [--json FILE] [--doc docs/performance.md] [--from-json FILE]
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import yaml
from common import (
    RESULTS,
    loadavg,
    machine_info,
    proc_cpu_s,
    setup_paths,
    write_between_markers,
    write_json,
)

setup_paths()

MARKER = 'sweep'
RUN_DURATION = 60.0
SMALL_BATCH = 250
NOOP_TASKS = 300
SPEC = {'base': {'duration': RUN_DURATION},
        'samples': {'n': 1000, 'seed': 20140101, 'vary': {'alpha0': {'uniform': [0.25, 1.5]}}}}
WORKERS_ON_PAPER = (2, 8, 32, 128, 512)


def pool_batch(argvs: list[list[str]]) -> int:
    """One process's share: its runs' configurations from their argv, one batch."""
    from auv_bringup.batch import run_batch
    from auv_bringup.cli import offline_config, refusing_parser
    parser = refusing_parser()
    return run_batch([offline_config(a, parser) for a in argvs]).runs


def noop_task(task: list):
    from auv_bringup.sweep.execution import Finished
    return Finished([], 0, b'')


def timed(function, *args) -> float:
    t = time.perf_counter()
    function(*args)
    return time.perf_counter() - t


def worker_pid(_: object = None) -> int:
    time.sleep(0.05)            # so that every process of a pool takes one
    return os.getpid()


class CpuClock:
    """Wall time and the CPU seconds of this process and of ``pids`` over a block."""

    def __init__(self, pids: set[int]) -> None:
        self.pids = pids

    def cpu(self) -> float:
        return time.process_time() + sum(proc_cpu_s(p) or 0.0 for p in self.pids)

    def __call__(self, function) -> tuple[float, float]:
        cpu, t = self.cpu(), time.perf_counter()
        function()
        return time.perf_counter() - t, self.cpu() - cpu


def measure(runs: int, workers: int, repeats: int) -> dict:
    from auv_bringup.cli import offline_config, refusing_parser
    from auv_bringup.sweep import cluster
    from auv_bringup.sweep.execution import check, run_task
    from auv_bringup.sweep.spec import auv_sim_options, parse_spec
    from auv_bringup.sweep.store import RunsFile, encode

    doc = dict(SPEC, samples=dict(SPEC['samples'], n=runs))
    spec = parse_spec(doc, auv_sim_options(refusing_parser()))
    t = time.perf_counter()
    checked = check(spec.runs())
    check_s = time.perf_counter() - t
    argvs = [argv for group in checked.groups for _, argv in group]
    assert len(argvs) == runs and not checked.singles and not checked.refused
    out: dict = {'runs': runs, 'workers': workers, 'run_duration_s': RUN_DURATION,
                 'run_samples': int(RUN_DURATION / 0.01) + 1, 'repeats': repeats,
                 'check_s_per_run': check_s / runs, 'loadavg_before': loadavg()}
    parser = refusing_parser()
    out['parser_s'] = min(timed(refusing_parser) for _ in range(20))
    out['argv_to_config_s'] = min(timed(offline_config, argvs[0], parser) for _ in range(50))
    sizes = {'default': checked.tasks(workers), 'small': checked.tasks(workers, SMALL_BATCH)}
    out['batch_sizes'] = {k: len(v[0]) for k, v in sizes.items()}
    out['tasks'] = {k: len(v) for k, v in sizes.items()}
    chunks = [argvs[i::workers] for i in range(workers)]
    walls: dict[str, list[float]] = {'pool': [], 'default': [], 'small': []}
    cpus: dict[str, list[float]] = {name: [] for name in walls}
    with tempfile.TemporaryDirectory() as scratch, \
            ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context('spawn')) as pool, \
            cluster.connect(None, workers) as client:
        list(pool.map(pool_batch, [argvs[:2]] * workers))                  # warm
        cluster.run_tasks(client, checked.tasks(workers, 2)[:2 * workers], lambda f: None,
                          lambda: False, lambda: None)                      # warm
        clocks = {'pool': CpuClock(set(pool.map(worker_pid, range(2 * workers)))),
                  'sweep': CpuClock(set(client.run(os.getpid).values()))}
        for i in range(repeats):
            wall, cpu = clocks['pool'](lambda: list(pool.map(pool_batch, chunks)))
            walls['pool'].append(wall)
            cpus['pool'].append(cpu)
            for name, tasks in sizes.items():
                runs_file = RunsFile(Path(scratch) / f'{name}-{i}')
                runs_file.path.parent.mkdir()
                outcome = None

                def sweep() -> None:
                    nonlocal outcome
                    outcome = cluster.run_tasks(
                        client, tasks, lambda f: runs_file.append_lines(f.lines, f.ids),
                        lambda: False, lambda: None)
                wall, cpu = clocks['sweep'](sweep)
                walls[name].append(wall)
                cpus[name].append(cpu)
                assert outcome.finished == len(tasks) and not outcome.failures
                assert sum(1 for _ in runs_file.scan()) == runs
            print(f'repeat {i + 1}: ' + ', '.join(
                f'{k} {v[-1]:.2f} s ({cpus[k][-1]:.1f} CPU s)' for k, v in walls.items()),
                flush=True)
        # no-op tasks through the same loop: its wall time per task at this window, and the
        # CPU time of this process (client and scheduler) per task, which bounds many workers
        wall, cpu = CpuClock(set())(lambda: cluster.run_tasks(
            client, [[]] * NOOP_TASKS, lambda f: None, lambda: False, lambda: None, noop_task))
        out['task_overhead_s'], out['task_client_cpu_s'] = wall / NOOP_TASKS, cpu / NOOP_TASKS
        # the client's share of a task of 500 records of real runs: one write and fsync
        records = run_task(sizes['default'][0][:2]) * 250
        data, ids = encode(records), [r['id'] for r in records]
        runs_file = RunsFile(Path(scratch))
        out['append_500_s'] = statistics.median(timed(runs_file.append_lines, data, ids)
                                                for _ in range(5))
        out['encode_500_s'] = statistics.median(timed(encode, records) for _ in range(5))
    for name in walls:
        wall, cpu = statistics.median(walls[name]), statistics.median(cpus[name])
        out[name] = {'wall_s': wall, 'runs_per_s': runs / wall,
                     'run_steps_per_s': runs * out['run_samples'] / wall, 'repeats_s': walls[name],
                     'cpu_s': cpu, 'cpu_s_per_run': cpu / runs, 'repeats_cpu_s': cpus[name]}
    for name in ('default', 'small'):
        # repeat by repeat (each beside its pool run, under the same load), the median
        out[name]['ratios_to_pool'] = [p / s for p, s in zip(walls['pool'], walls[name])]
        out[name]['ratio_to_pool'] = statistics.median(out[name]['ratios_to_pool'])
        # the same on CPU time: what the ratio is where each process has a CPU of its own
        out[name]['cpu_ratio_to_pool'] = statistics.median(
            p / s for p, s in zip(cpus['pool'], cpus[name]))
    out['end_to_end'] = end_to_end(doc, workers)
    out['loadavg_after'] = loadavg()
    return out


def end_to_end(doc: dict, workers: int) -> dict:
    """``auv-sweep`` as a user runs it, once: start to exit."""
    with tempfile.TemporaryDirectory() as scratch:
        spec = Path(scratch) / 'spec.yaml'
        spec.write_text(yaml.safe_dump(doc))
        cmd = [str(Path(sys.executable).with_name('auv-sweep')), str(spec), '--out',
               str(Path(scratch) / 'out'), '--workers', str(workers)]
        t = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
        wall = time.perf_counter() - t
    if done.returncode != 0:
        return {'error': f'exit status {done.returncode}: {done.stdout[-500:]}{done.stderr[-500:]}'}
    return {'wall_s': wall, 'runs_per_s': doc['samples']['n'] / wall}


def on_paper(m: dict) -> list[dict]:
    """Throughput on W workers from the measured costs: each worker a CPU of its own at
    the measured CPU time per run (the whole local cluster's, client and scheduler
    included), the client and scheduler handing out at most one task of the default
    batch size per (their CPU time per task + its append) seconds, the check before the
    sweep once per run."""
    per_worker = 1.0 / m['default']['cpu_s_per_run']
    batch = m['batch_sizes']['default']
    client_bound = batch / (m['task_client_cpu_s'] + m['append_500_s'] * batch / 500)
    out = []
    for w in WORKERS_ON_PAPER:
        rate = min(w * per_worker, client_bound)
        out.append({'workers': w, 'runs_per_s': rate,
                    'bound': 'workers' if w * per_worker < client_bound
                    else 'client and scheduler',
                    'hours_100k': (1e5 / rate + 1e5 * m['check_s_per_run']) / 3600})
    return out


def ratios(pool: dict, sweep: dict, key: str) -> str:
    return ', '.join(f'{a / b:.2f}' for a, b in zip(pool.get(key, []), sweep.get(key, [])))


def section(m: dict) -> str:
    d, p, e = m['default'], m['pool'], m['end_to_end']

    def row(name: str, tasks: str, r: dict) -> list[str]:
        return [name, tasks, f'{r["wall_s"]:.2f}', f'{r["runs_per_s"]:.0f}',
                f'{r.get("ratio_to_pool", 1.0):.2f}', f'{1e3 * r["cpu_s_per_run"]:.1f}',
                f'{r.get("cpu_ratio_to_pool", 1.0):.2f}']
    w = m['workers']
    rows = [row(f'run_batch, process pool of {w}', '1 batch per process', p),
            *(row(f'auv-sweep engine, local cluster of {w}',
                  f'{m["tasks"][k]} tasks of {m["batch_sizes"][k]}' + label, m[k])
              for k, label in (('default', ' (default)'), ('small', f' (--batch {SMALL_BATCH})'))),
            ['auv-sweep command, end to end', 'default',
             f'{e["wall_s"]:.2f}' if 'wall_s' in e else e.get('error', '-'),
             f'{e["runs_per_s"]:.0f}' if 'runs_per_s' in e else '-', '-', '-', '-']]
    table = ['| engine | tasks | wall s | runs / s | x pool | CPU ms per run | x pool, CPU |',
             '|---|---|---|---|---|---|---|']
    table += ['| ' + ' | '.join(r) + ' |' for r in rows]
    costs = ['| cost (measured) | value |', '|---|---|',
             f'| per task, the loop of no-op tasks ({NOOP_TASKS}): wall time | '
             f'{1e3 * m["task_overhead_s"]:.2f} ms |',
             f'| per task, the same: CPU time of the client and its scheduler | '
             f'{1e3 * m["task_client_cpu_s"]:.2f} ms |',
             f'| check of a run before the sweep (parser, configuration, batch group) | '
             f'{1e3 * m["check_s_per_run"]:.2f} ms |',
             f'| append of a task of 500 records (one write, fsync) | '
             f'{1e3 * m["append_500_s"]:.1f} ms |',
             f'| on a worker, per task of 500 runs: their records as JSON lines | '
             f'{1e3 * m["encode_500_s"]:.1f} ms |',
             f'| on a worker, per task: auv-sim\'s parser | {1e3 * m["parser_s"]:.2f} ms |',
             f'| on a worker, per run: argv to configuration | '
             f'{1e3 * m["argv_to_config_s"]:.2f} ms |']
    paper = ['| workers | runs / s | bound by | 100,000 runs of 60 s, h |', '|---|---|---|---|']
    paper += [f'| {r["workers"]} | {r["runs_per_s"]:.0f} | {r["bound"]} | '
              f'{r["hours_100k"]:.2f} |' for r in on_paper(m)]
    met = lambda ratio: 'met' if ratio >= 0.8 else 'not met'      # noqa: E731
    return '\n'.join([
        '## Sweeps on a Dask cluster (bench/sweep.py)', '',
        f'Generated by `python bench/sweep.py --doc docs/performance.md` on '
        f'{m["machine"]["nproc"]} x {m["machine"]["cpu_model"]} (load average '
        f'{m["loadavg_before"]} before, {m["loadavg_after"]} after), '
        f'{m["started_utc"]} UTC. {m["runs"]} runs of {m["run_duration_s"]:g} s (alpha0 '
        f'~ U(0.25, 1.5), the paper\'s circle), the same runs for every engine; medians of '
        f'{m["repeats"]} repeats, interleaved; pool and cluster started and warm before the '
        'clock starts (the end-to-end row includes the cluster\'s start, the check and the '
        'report). x pool: the median of each repeat\'s ratio to the pool run beside it, in '
        'wall time and in CPU time (of every process of the engine: the pool\'s, or the '
        'workers\' and the client\'s with its scheduler); the CPU ratio is the wall ratio of '
        'a machine where each process has a CPU of its own, which a shared machine\'s wall '
        'time is not. A batch of fewer runs costs more per run: the engine\'s numpy calls '
        'of a step are shared by the runs of its batch.', '', *table, '',
        f'Target: the sweep on a local cluster of {w} workers at >= 0.8 x the process '
        f'pool: {d["ratio_to_pool"]:.2f} in wall time ({met(d["ratio_to_pool"])}), '
        f'{d["cpu_ratio_to_pool"]:.2f} in CPU time ({met(d["cpu_ratio_to_pool"])}). Each '
        f'repeat\'s ratio, wall: {ratios(p, d, "repeats_s")}; CPU: '
        f'{ratios(p, d, "repeats_cpu_s")}.', '',
        *costs, '',
        'On paper (derived from the measured numbers above, not measured): W workers, '
        'each on a CPU of its own, run W / (the CPU time per run) runs per second, until the '
        'client and scheduler bound it: they hand out one task per (their CPU time per task '
        f'+ its records\' append), {m["batch_sizes"]["default"]} runs per task; the check of '
        'every run before the sweep adds its time once, on the client '
        f'({1e5 * m["check_s_per_run"]:.0f} s for 100,000 runs: the most of the hours below '
        'beyond a few dozen workers). A worker on another machine adds '
        'the network\'s round trip to the per-task overhead, and the records\' transfer '
        '(about 3 kB a run) to the client.', '', *paper])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=1000)
    ap.add_argument('--workers', type=int, default=2)
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--json', type=Path, default=RESULTS / 'sweep.json')
    ap.add_argument('--doc', type=Path, help='write the section between the page\'s '
                    f'<!-- {MARKER}:begin --> and <!-- {MARKER}:end --> markers')
    ap.add_argument('--from-json', type=Path, metavar='FILE',
                    help='measure nothing: the section of a JSON this command wrote')
    args = ap.parse_args(argv)
    if args.runs < args.workers or args.workers < 1 or args.repeats < 1:
        ap.error('need --workers >= 1, --runs >= --workers and --repeats >= 1')
    if args.from_json:
        m = json.loads(args.from_json.read_text())
    else:
        started = time.strftime('%Y-%m-%d %H:%M', time.gmtime())
        m = measure(args.runs, args.workers, args.repeats)
        m.update(machine=machine_info(), started_utc=started, on_paper=on_paper(m))
        write_json(args.json, m)
    text = section(m)
    print(text)
    if args.doc:
        write_between_markers(args.doc, MARKER, text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
