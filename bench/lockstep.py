"""Benchmark 2: lockstep simulation over DDS (the plant steps when the command for the
current step has arrived). Simulated steps per wall second from short runs (the median
of --repeats, every rate kept), CPU per process, and the paper's Case 1 (700 s at
dt = 0.01 s, 70,000 steps) end to end: measured with --case1, otherwise extrapolated from
the short run (and labelled so).

    python bench/lockstep.py [--duration 100] [--repeats 3] [--case1]
                             [--cpu-affinity auto|off|SPEC] [--rt-priority auto|off|N]
                             [--loop-reliability auto|reliable|best_effort] [--json FILE]
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from common import DOMAIN, RESULTS, loadavg, setup_paths, write_json

setup_paths()

from dds_loop import loop_timing, process_table, run_loop  # noqa: E402

CASE1_DURATION = 700.0
CASE1_DT = 0.01


def bench_lockstep(duration: float, domain_id: int, label: str, affinity: str,
                   loop_reliability: str = 'reliable', priority: str = 'auto') -> dict:
    from auv_bringup.processes import cpu_affinity, loop_batch, permitted_rt_priority
    from auv_bringup.scenario import SimConfig
    config = SimConfig(clock='lockstep', dt=CASE1_DT, duration=duration,   # Case 1 set-up
                       loop_reliability=loop_reliability)
    cpus = cpu_affinity(affinity, clock='lockstep')
    fifo, _ = permitted_rt_priority(priority, 'lockstep')   # as auv-sim --rt-priority decides
    batch = fifo is None and loop_batch(priority, 'lockstep')
    work = Path(tempfile.mkdtemp(prefix='auv-bench-ls-'))
    bag = work / 'bag'
    result: dict = {'label': label, 'duration_s': duration, 'dt_s': CASE1_DT,
                    'steps': round(duration / CASE1_DT), 'domain_id': domain_id,
                    'cpu_affinity': affinity, 'loop_reliability': loop_reliability,
                    'rt_priority_mode': priority, 'rt_priority': fifo, 'sched_batch': batch,
                    'cpus': {n: sorted(c) for n, c in cpus.items()},
                    'loadavg_before': loadavg()}
    try:
        run = run_loop(config, bag, domain_id=domain_id, sample_period=0.05, cpus=cpus,
                       rt_priority=fifo, batch=batch)
        result.update(status=run.status, exit_codes=run.exit_codes,
                      end_to_end_wall_s=run.wall_time_s)
        if run.status != 'done':
            result['error'] = f'run {run.status}'
            result['logs'] = run.logs
        if (bag / 'metadata.yaml').exists():
            t = loop_timing(bag)
            keep = ('topic_counts', 'odom_samples', 'odom_repeats', 'commands',
                    'missing_commands', 'odom_span_s', 'latency_ms', 'odom_period_ms',
                    'odom_to_recorder_ms')
            result.update({k: t[k] for k in keep if k in t})
            if t.get('odom_span_s'):
                result['steps_per_wall_s'] = (t['odom_samples'] - 1) / t['odom_span_s']
                # everything that is not stepping: process start, discovery, the stop
                # and the bag's close
                result['fixed_overhead_s'] = run.wall_time_s - t['odom_span_s']
                result.update(process_table(run, t['first_odom_wall_ns'],
                                            t['last_odom_wall_ns']))
        else:
            result.setdefault('error', 'no bag written')
            result['logs'] = run.logs
    except Exception as exc:
        result['error'] = f'{type(exc).__name__}: {exc}'
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return result


def median_run(runs: list[dict]) -> dict:
    """The run of median steps per wall second (a failed run counts as the slowest),
    with every run's rate beside it: this machine's speed varies from minute to minute,
    and one short run can land in a slow minute."""
    ranked = sorted(runs, key=lambda r: r.get('steps_per_wall_s') or 0.0)
    median = dict(ranked[(len(ranked) - 1) // 2])
    median['repeats_steps_per_wall_s'] = [r.get('steps_per_wall_s') for r in runs]
    if any('error' in r for r in runs):
        median.setdefault('error', 'a repeat failed: ' + '; '.join(
            r['error'] for r in runs if 'error' in r))
    return median


def case1_extrapolation(short: dict) -> dict | None:
    rate, overhead = short.get('steps_per_wall_s'), short.get('fixed_overhead_s')
    if not rate or overhead is None:
        return None
    steps = round(CASE1_DURATION / CASE1_DT)
    return {'end_to_end_wall_s': overhead + steps / rate, 'steps': steps,
            'from': f'{short["steps"]} steps at {rate:.0f} steps/s + {overhead:.1f} s fixed',
            'extrapolated': True}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # 10,000 steps: the first two thousand of a run cost about twice the CPU per step of
    # the rest (a suite's 2000-step run: controller 405 us per step, its Case 1: 199 us)
    ap.add_argument('--duration', type=float, default=100.0,
                    help='simulated s of the short run')
    ap.add_argument('--repeats', type=int, default=3,
                    help='short runs, one after the other; the median is reported')
    ap.add_argument('--case1', action='store_true', help='also run the full Case 1 (700 s)')
    ap.add_argument('--no-short', action='store_true', help='only the full Case 1')
    ap.add_argument('--cpu-affinity', default='auto',
                    help='placement of the node processes (auv-sim --cpu-affinity)')
    ap.add_argument('--rt-priority', default='auto',
                    help='scheduling of plant and controller (auv-sim --rt-priority): auto '
                    'is SCHED_BATCH in lockstep, off normal scheduling')
    ap.add_argument('--loop-reliability', default='auto',
                    choices=('auto', 'reliable', 'best_effort'),
                    help='what the loop subscriptions of controller, plant and recorder '
                    'request; auto: as auv-sim decides for lockstep (best_effort)')
    ap.add_argument('--domain-id', type=int, default=None,
                    help='ROS_DOMAIN_ID of the run (default: the suite\'s lockstep or case1 one)')
    ap.add_argument('--json', type=Path, default=RESULTS / 'lockstep.json')
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error(f'--repeats must be at least 1, got {args.repeats}')
    from auv_bringup.cli import loop_reliability
    args.loop_reliability = loop_reliability(args.loop_reliability, 'lockstep')
    doc: dict = {}
    short: dict = {}
    if not args.no_short:
        domain = DOMAIN['lockstep'] if args.domain_id is None else args.domain_id
        runs = []
        for _ in range(args.repeats):
            run = bench_lockstep(args.duration, domain, 'short', args.cpu_affinity,
                                 args.loop_reliability, args.rt_priority)
            print(f'lockstep {args.duration:.0f} s: {run.get("steps_per_wall_s") or 0:.0f} '
                  f'steps/s, {run.get("end_to_end_wall_s") or 0:.1f} s end to end'
                  f'{"  ERROR " + run["error"] if "error" in run else ""}', flush=True)
            runs.append(run)
        short = median_run(runs)
        doc = {'short': short, 'case1_extrapolated': case1_extrapolation(short)}
    if args.case1:
        domain = DOMAIN['case1'] if args.domain_id is None else args.domain_id
        case1 = bench_lockstep(CASE1_DURATION, domain, 'case1', args.cpu_affinity,
                               args.loop_reliability, args.rt_priority)
        case1['extrapolated'] = False
        doc['case1'] = case1
        print(f'lockstep Case 1: {case1.get("end_to_end_wall_s") or 0:.1f} s end to end, '
              f'{case1.get("steps_per_wall_s") or 0:.0f} steps/s'
              f'{"  ERROR " + case1["error"] if "error" in case1 else ""}', flush=True)
    write_json(args.json, doc)
    return 0 if all('error' not in d for d in (short, doc.get('case1') or {})) else 1


if __name__ == '__main__':
    sys.exit(main())
