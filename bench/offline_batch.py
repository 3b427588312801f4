"""Benchmark 3: the offline simulator (the three cores in one process, no DDS).

One run: the paper's Case 1 (700 s at 0.01 s, 70,001 samples) with
``auv_sim_plant.offline.run_offline``: wall time, steps per second, real-time factor.
Batch: N runs of a short Case 1 (Monte Carlo over alpha_hat(0) = alpha0 * alpha, alpha0
drawn uniformly from [0.25, 1.5] with a fixed seed) spread over worker processes with
concurrent.futures; run-steps per second = N * samples per run / wall time of the batch
(the pool is started and warmed before the clock starts). The runs are process-parallel:
a simulator vectorised over runs in numpy would be a package change (see the report).

    python bench/offline_batch.py [--batch 1,10,100,1000] [--run-duration 10] [--json FILE]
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


def _warm(_job: int) -> int:
    one_run((0.1, 0.5))         # imports and first-call costs, once per worker
    time.sleep(0.05)            # so that every worker takes a share of the warm-up
    return os.getpid()


def one_run(job: tuple[float, float]) -> tuple[int, float, float]:
    """(samples, wall s, final position error norm) of one offline run."""
    import numpy as np

    from auv_sim_plant.offline import run_offline
    from auv_sim_plant.scenario import SimConfig
    duration, alpha0 = job
    t = time.perf_counter()
    log = run_offline(SimConfig(duration=duration, alpha0=alpha0))
    wall = time.perf_counter() - t
    err = float(np.linalg.norm(log.eta[-1, :3] - log.eta_d[-1, :3]))
    return len(log.t_ns), wall, err


def single(repeats: int) -> dict:
    from auv_sim_plant.offline import run_offline
    from auv_sim_plant.scenario import SimConfig
    runs = []
    for _ in range(repeats):
        t = time.perf_counter()
        log = run_offline(SimConfig(duration=CASE1_DURATION))
        end_to_end = time.perf_counter() - t
        runs.append({'wall_s': log.info['wall_time_s'], 'end_to_end_s': end_to_end,
                     'steps_per_s': log.info['steps_per_s'], 'samples': len(log.t_ns)})
    runs.sort(key=lambda r: r['wall_s'])
    med = runs[len(runs) // 2]
    return {'duration_s': CASE1_DURATION, 'dt_s': 0.01, 'samples': med['samples'],
            'repeats': repeats, 'wall_s_median': med['wall_s'], 'wall_s_best': runs[0]['wall_s'],
            'end_to_end_s_median': med['end_to_end_s'],
            'steps_per_s_median': med['steps_per_s'],
            'real_time_factor_median': CASE1_DURATION / med['wall_s'], 'runs': runs}


def batch(sizes: list[int], run_duration: float, workers: int, seed: int) -> dict:
    import numpy as np
    rng = np.random.default_rng(seed)
    out = {'run_duration_s': run_duration, 'workers': workers, 'seed': seed,
           'sweep': 'alpha0 ~ U(0.25, 1.5), paper-circle, paper plant and law', 'sizes': []}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        t = time.perf_counter()
        pids = set(pool.map(_warm, range(workers * 4)))
        out['pool_start_s'] = time.perf_counter() - t
        out['worker_pids'] = len(pids)
        for n in sizes:
            jobs = [(run_duration, float(a)) for a in rng.uniform(0.25, 1.5, n)]
            chunk = max(1, n // (workers * 8))
            cpu0 = {p: proc_cpu_s(p) for p in pids}
            busy0 = system_busy_s()
            t = time.perf_counter()
            res = list(pool.map(one_run, jobs, chunksize=chunk))
            wall = time.perf_counter() - t
            busy1 = system_busy_s()
            cpu1 = {p: proc_cpu_s(p) for p in pids}
            workers_cpu = sum(cpu1[p] - cpu0[p] for p in pids
                              if cpu0[p] is not None and cpu1[p] is not None)
            samples = sum(r[0] for r in res)
            per_run = sorted(r[1] for r in res)
            out['sizes'].append({
                'n': n, 'run_steps': samples, 'wall_s': wall,
                'run_steps_per_s': samples / wall,
                'run_wall_s_median': per_run[len(per_run) // 2],
                'workers_cpu_cores': workers_cpu / wall,
                'machine_busy_cores': (busy1 - busy0) / wall
                if busy0 is not None and busy1 is not None else None,
                'final_error_m_max': max(r[2] for r in res)})
            print(f'offline batch N = {n:5d}: {samples / wall:10.0f} run-steps/s '
                  f'({wall:.1f} s)', flush=True)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--batch', default='1,10,100,1000')
    ap.add_argument('--run-duration', type=float, default=5.0,
                    help='simulated s of each batch run (dt 0.01 s)')
    ap.add_argument('--repeats', type=int, default=3, help='repeats of the single Case 1 run')
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--seed', type=int, default=20140101)
    ap.add_argument('--json', type=Path, default=RESULTS / 'offline.json')
    args = ap.parse_args(argv)
    doc = {'loadavg_before': loadavg()}
    doc['single'] = single(args.repeats)
    s = doc['single']
    print(f'offline Case 1: {s["wall_s_median"]:.2f} s, {s["steps_per_s_median"]:.0f} steps/s, '
          f'real-time factor {s["real_time_factor_median"]:.0f}', flush=True)
    doc['batch'] = batch([int(n) for n in args.batch.split(',') if n], args.run_duration,
                         args.workers, args.seed)
    write_json(args.json, doc)
    return 0


if __name__ == '__main__':
    sys.exit(main())
