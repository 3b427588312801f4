"""Benchmark 1: the real-time loop over DDS (trajectory, plant, controller and recorder as
separate processes), the plant stepping on a wall timer every dt, at several rates.

Per rate: achieved rate, share of cycles whose command was published before the next
odometry, odometry -> command latency p50/p99, CPU (cores) and RSS of every process
during the loop, total CPU.

    python bench/realtime_loop.py [--rates 100,200,500,1000] [--duration 10]
                                  [--cpu-affinity auto|off|SPEC] [--rt-priority auto|off|N]
                                  [--json FILE]

Plant and controller get SCHED_FIFO as auv-sim gives them (--rt-priority auto: priority
40 where this user may set it, else normal scheduling, said in the output).
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

from common import DOMAIN, RESULTS, loadavg, setup_paths, write_json

setup_paths()

from dds_loop import loop_timing, process_table, run_loop  # noqa: E402


def dt_of(rate_hz: int) -> float:
    dt = 1.0 / rate_hz
    ns = round(dt * 1e9)
    if ns * rate_hz != 1_000_000_000:
        raise ValueError(f'rate {rate_hz} Hz has no whole-nanosecond period')
    return dt


def bench_rate(rate_hz: int, duration: float, domain_id: int, executor: str,
               loop_reliability: str = 'reliable', affinity: str = 'auto',
               priority: str = 'auto') -> dict:
    from auv_bringup.processes import cpu_affinity, permitted_rt_priority
    from auv_bringup.scenario import SimConfig
    cpus = cpu_affinity(affinity, clock='realtime')
    fifo, refusal = permitted_rt_priority(priority)      # as auv-sim --rt-priority decides
    dt = dt_of(rate_hz)
    # start on the reference: the loop's timing, not the transient, is what is measured
    config = SimConfig(clock='realtime', dt=dt, duration=duration, start='reference',
                       loop_reliability=loop_reliability)
    work = Path(tempfile.mkdtemp(prefix='auv-bench-rt-'))
    bag = work / 'bag'
    result: dict = {'rate_hz': rate_hz, 'dt_s': dt, 'duration_s': duration,
                    'executor': executor, 'loop_reliability': loop_reliability,
                    'cpu_affinity': affinity, 'cpus': {n: sorted(c) for n, c in cpus.items()},
                    'rt_priority_mode': priority, 'rt_priority': fifo,
                    'rt_priority_refused': refusal,
                    'domain_id': domain_id, 'loadavg_before': loadavg()}
    try:
        run = run_loop(config, bag, domain_id=domain_id,
                       extra_env={'AUV_EXECUTOR': executor}, cpus=cpus, rt_priority=fifo)
        result.update(status=run.status, exit_codes=run.exit_codes,
                      wall_time_s=run.wall_time_s)
        if run.status != 'done':
            result['error'] = f'run {run.status}'
            result['logs'] = run.logs
        if (bag / 'metadata.yaml').exists():
            timing = loop_timing(bag)
            result.update(timing)
            if 'first_odom_wall_ns' in timing:
                result.update(process_table(run, timing['first_odom_wall_ns'],
                                            timing['last_odom_wall_ns']))
                result['expected_samples'] = round(duration * rate_hz) + 1
        else:
            result.setdefault('error', 'no bag written')
            result['logs'] = run.logs
    except Exception as exc:                 # one failed rate must not end the suite
        result['error'] = f'{type(exc).__name__}: {exc}'
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rates', default='100,200,500,1000')
    ap.add_argument('--duration', type=float, default=10.0, help='simulated = wall s per rate')
    ap.add_argument('--executor', default='single', choices=('single', 'events'),
                    help='AUV_EXECUTOR of the three project nodes (the recorder has its own)')
    ap.add_argument('--loop-reliability', default='reliable', choices=('reliable', 'best_effort'),
                    help='what the loop subscriptions of controller, plant and recorder request')
    ap.add_argument('--cpu-affinity', default='auto',
                    help='placement of the node processes (auv-sim --cpu-affinity)')
    ap.add_argument('--rt-priority', default='auto',
                    help='SCHED_FIFO priority of plant and controller (auv-sim --rt-priority: '
                    'auto = 40 where permitted)')
    ap.add_argument('--domain-id', type=int, default=None)
    ap.add_argument('--json', type=Path, default=RESULTS / 'realtime.json')
    args = ap.parse_args(argv)
    domain = args.domain_id if args.domain_id is not None else \
        DOMAIN['realtime_best_effort' if args.loop_reliability == 'best_effort' else
               'realtime' if args.executor == 'single' else 'realtime_events']
    runs = []
    for rate in (int(r) for r in args.rates.split(',') if r):
        t = time.monotonic()
        r = bench_rate(rate, args.duration, domain, args.executor, args.loop_reliability,
                       args.cpu_affinity, args.rt_priority)
        runs.append(r)
        lat = (r.get('latency_ms') or {})
        print(f'realtime {rate:5d} Hz: rate {r.get("achieved_rate_hz") or 0:7.1f} Hz, '
              f'on time {100 * (r.get("on_time_share") or 0):5.1f} %, '
              f'latency p50 {lat.get("p50") or float("nan"):.3f} ms '
              f'p99 {lat.get("p99") or float("nan"):.3f} ms, '
              f'cpu {r.get("cpu_cores_total") or float("nan"):.2f} cores, '
              f'FIFO {r.get("rt_priority") or "off"} '
              f'({time.monotonic() - t:.0f} s){"  ERROR " + r["error"] if "error" in r else ""}',
              flush=True)
        if r.get('rt_priority_refused'):
            print(f'    no real-time priority: {r["rt_priority_refused"]}', flush=True)
    write_json(args.json, {'executor': args.executor, 'cpu_affinity': args.cpu_affinity,
                           'rt_priority': args.rt_priority, 'runs': runs})
    return 0 if all('error' not in r for r in runs) else 1


if __name__ == '__main__':
    sys.exit(main())
