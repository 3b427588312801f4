"""Benchmark 3: the offline simulator (the three cores in one process, no DDS).

One run: the paper's Case 1 (700 s at 0.01 s, 70,001 samples) with
``auv_bringup.offline.run_offline``, end to end (set-up, the run, the RunLog): the
closed loop of auv_sim_plant/loop.py on floats, with the ControllerCore as the node runs
it. Batch: N runs, the same loop on arrays stacked over runs
(``auv_bringup.batch.run_batch``), split over worker processes (one numpy batch per
worker): a sweep of alpha_hat(0) = alpha0 x alpha, alpha0 ~ U(0.25, 1.5), and a Monte
Carlo over noise seeds (pose 1 cm / 2 mrad, twist 1 cm/s / 2 mrad/s). run-steps per
second = N x samples per run / wall time from handing the configurations to the pool
to having every summary back (set-up of each run included; the pool is started and
warmed before the clock starts); each batch is run --batch-repeats times and the median
reported, with every repeat's rate.

    python bench/offline_batch.py [--batch 1,10,100,1000] [--run-duration 60]
                                  [--batch-repeats 3] [--json FILE]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from common import RESULTS, loadavg, proc_cpu_s, setup_paths, system_busy_s, write_json

setup_paths()

CASE1_DURATION = 700.0
NOISE = {'noise_pose_std': (0.01, 0.01, 0.01, 0.002),
         'noise_twist_std': (0.01, 0.01, 0.01, 0.002)}


def _warm(_job: int) -> int:
    from auv_bringup.batch import run_batch
    from auv_bringup.scenario import SimConfig
    run_batch([SimConfig(duration=1.0)] * 2)     # imports and first-call costs, per worker
    time.sleep(0.05)            # so that every worker takes a share of the warm-up
    return os.getpid()


def run_chunk(kwargs_list: list[dict]) -> tuple[int, float, float, int]:
    """(run-steps, loop wall s, largest final position error, diverged runs) of one
    vectorised batch, built from SimConfig keyword arguments."""
    from auv_bringup.batch import run_batch
    from auv_bringup.scenario import SimConfig
    result = run_batch([SimConfig(**kw) for kw in kwargs_list])
    worst = max(max(s['final_abs_error'][a] for a in ('x', 'y', 'z'))
                for s in result.summaries)
    return result.runs * (result.steps + 1), result.wall_time_s, worst, int(result.diverged.sum())


def single(repeats: int) -> dict:
    from auv_bringup.offline import run_offline
    from auv_bringup.scenario import SimConfig
    out: dict = {'duration_s': CASE1_DURATION, 'dt_s': 0.01, 'repeats': repeats, 'engines': {}}
    for engine in ('offline',):          # one engine (the key keeps the results' layout)
        runs = []
        for _ in range(repeats):
            t = time.perf_counter()
            log = run_offline(SimConfig(duration=CASE1_DURATION))
            end_to_end = time.perf_counter() - t
            runs.append({'loop_s': log.info['wall_time_s'], 'end_to_end_s': end_to_end,
                         'samples': len(log.t_ns)})
        runs.sort(key=lambda r: r['end_to_end_s'])
        med = runs[len(runs) // 2]
        out['samples'] = med['samples']
        out['engines'][engine] = {
            'end_to_end_s_median': med['end_to_end_s'],
            'end_to_end_s_best': runs[0]['end_to_end_s'],
            'loop_s_median': med['loop_s'],
            'steps_per_s_median': med['samples'] / med['end_to_end_s'],
            'real_time_factor_median': CASE1_DURATION / med['end_to_end_s'], 'runs': runs}
        e = out['engines'][engine]
        print(f'offline Case 1: {e["end_to_end_s_median"]:.2f} s end to end, '
              f'{e["steps_per_s_median"]:.0f} steps/s, real-time factor '
              f'{e["real_time_factor_median"]:.0f}', flush=True)
    return out


def _experiments(n: int, run_duration: float, rng) -> dict[str, list[dict]]:
    return {
        'sweep': [{'duration': run_duration, 'alpha0': float(a)}
                  for a in rng.uniform(0.25, 1.5, n)],
        'monte-carlo': [{'duration': run_duration, 'seed': int(s), **NOISE}
                        for s in rng.integers(0, 2**31 - 1, n)],
    }


def _timed_batch(pool, chunks: list[list[dict]], pids: set[int]) -> dict:
    """One batch handed to the pool and every summary back, timed, with the workers' CPU."""
    cpu0 = {p: proc_cpu_s(p) for p in pids}
    busy0 = system_busy_s()
    t = time.perf_counter()
    res = list(pool.map(run_chunk, chunks))
    wall = time.perf_counter() - t
    busy1 = system_busy_s()
    cpu1 = {p: proc_cpu_s(p) for p in pids}
    workers_cpu = sum(cpu1[p] - cpu0[p] for p in pids
                      if cpu0[p] is not None and cpu1[p] is not None)
    run_steps = sum(r[0] for r in res)
    return {'run_steps': run_steps, 'wall_s': wall, 'run_steps_per_s': run_steps / wall,
            'loop_run_steps_per_s': run_steps / max(r[1] for r in res),
            'workers_cpu_cores': workers_cpu / wall,
            'machine_busy_cores': (busy1 - busy0) / wall
            if busy0 is not None and busy1 is not None else None,
            'final_error_m_max': max(r[2] for r in res),
            'diverged': sum(r[3] for r in res)}


def batch(sizes: list[int], run_duration: float, workers: int, seed: int,
          monte_carlo_sizes: set[int], batch_repeats: int = 3) -> dict:
    import numpy as np
    rng = np.random.default_rng(seed)
    out = {'run_duration_s': run_duration, 'dt_s': 0.01, 'workers': workers, 'seed': seed,
           'engine': 'auv_bringup.batch.run_batch (the offline loop on numpy arrays '
                     'stacked over runs), one batch per worker process',
           'experiments': {'sweep': 'alpha0 ~ U(0.25, 1.5); paper-circle, paper plant and law',
                           'monte-carlo': 'noise seeds; pose 1 cm / 2 mrad, twist 1 cm/s / '
                                          '2 mrad/s; paper-circle, paper plant and law'},
           'sizes': []}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        t = time.perf_counter()
        pids = set(pool.map(_warm, range(workers * 2)))
        out['pool_start_s'] = time.perf_counter() - t
        out['worker_pids'] = len(pids)
        for n in sizes:
            for name, jobs in _experiments(n, run_duration, rng).items():
                if name == 'monte-carlo' and n not in monte_carlo_sizes:
                    continue
                parts = min(workers, n)
                chunks = [jobs[i::parts] for i in range(parts)]
                repeats = [_timed_batch(pool, chunks, pids) for _ in range(batch_repeats)]
                ranked = sorted(repeats, key=lambda r: r['run_steps_per_s'])
                median = ranked[(len(ranked) - 1) // 2]
                out['sizes'].append({'n': n, 'experiment': name, 'processes': parts, **median,
                                     'repeats_run_steps_per_s':
                                         [r['run_steps_per_s'] for r in repeats]})
                wall, run_steps = median['wall_s'], median['run_steps']
                rates = ', '.join(f'{r["run_steps_per_s"]:.0f}' for r in repeats)
                print(f'offline batch N = {n:5d} {name:11s}: {run_steps / wall:10.0f} '
                      f'run-steps/s ({wall:.1f} s, {parts} processes; median of {rates})',
                      flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--batch', default='1,10,100,1000')
    ap.add_argument('--run-duration', type=float, default=60.0,
                    help='simulated s of each batch run (dt 0.01 s)')
    ap.add_argument('--monte-carlo', default='1000',
                    help='batch sizes that also run the Monte Carlo over noise seeds')
    ap.add_argument('--repeats', type=int, default=3, help='repeats of the single Case 1 run')
    ap.add_argument('--batch-repeats', type=int, default=3,
                    help='repeats of each batch, one after the other; the median is reported')
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--seed', type=int, default=20140101)
    ap.add_argument('--json', type=Path, default=RESULTS / 'offline.json')
    args = ap.parse_args(argv)
    if args.batch_repeats < 1:
        ap.error(f'--batch-repeats must be at least 1, got {args.batch_repeats}')
    doc = {'loadavg_before': loadavg()}
    doc['single'] = single(args.repeats)
    doc['batch'] = batch([int(n) for n in args.batch.split(',') if n], args.run_duration,
                         args.workers, args.seed,
                         {int(n) for n in args.monte_carlo.split(',') if n},
                         args.batch_repeats)
    write_json(args.json, doc)
    return 0


if __name__ == '__main__':
    sys.exit(main())
