#!/usr/bin/env python3
"""Bag analysis speed: ``auv-bag analyze`` of a Case 1 bag (700 s, dt 0.01 s) beside the
raw read of the same file by the ``mcap`` library, and the share of the summary in an
``auv-sim --transport dds`` run.

    python bench/bag_analysis.py [--bag DIR | --dds] [--duration 700] [--repeats 3]

The bag: ``--bag DIR`` as given; ``--dds`` recorded by ``auv-sim --scenario
paper-circle --plant paper --law paper --gamma paper --alpha0 0.5 --start origin
--transport dds --clock lockstep`` (also timing that command and the summary step it
reports); otherwise written from the offline run of the same configuration
(auv_bringup.offline_bag). Reported, medians of ``--repeats``:

- raw: ``mcap.reader.make_reader(f).iter_messages()`` over every message, messages/s;
- analyze: the ``auv-bag analyze BAG --quiet --summary FILE`` command end to end
  (interpreter start, imports, reading, decoding, summary), messages of the bag / s;
- in-process: ``run_data_from_bag`` + ``summarize`` alone, what auv-sim spends after the
  loop; and the ratio analyze / raw (the figure of merit: above 1, the analysis reads
  the bag faster than the library alone iterates it).

Rates only, no targets asserted; the suite's run_all.py compares them with the targets.
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import DOMAIN, RESULTS, check_domain, dds_env, setup_paths, write_json

setup_paths()

CASE1 = ['--scenario', 'paper-circle', '--plant', 'paper', '--law', 'paper', '--gamma',
         'paper', '--alpha0', '0.5', '--start', 'origin']


def raw_read(mcap_path: Path) -> tuple[int, float]:
    """(messages, seconds) of iterating every message with the mcap library."""
    from mcap.reader import make_reader
    t = time.perf_counter()
    with open(mcap_path, 'rb') as f:
        n = sum(1 for _ in make_reader(f).iter_messages())
    return n, time.perf_counter() - t


def analyze_command(bag: Path, out: Path) -> float:
    """Seconds of the auv-bag analyze command, end to end."""
    t = time.perf_counter()
    subprocess.run([sys.executable, '-m', 'auv_bag.cli', 'analyze', str(bag),
                    '--quiet', '--summary', str(out)], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def in_process(bag: Path) -> float:
    from auv_bag.analysis import run_data_from_bag
    from auv_common.core.metrics import summarize
    t = time.perf_counter()
    summarize(run_data_from_bag(bag).log)
    return time.perf_counter() - t


def offline_bag(bag: Path, duration: float) -> None:
    from auv_bringup.offline import run_offline
    from auv_bringup.offline_bag import write_offline_bag
    from auv_bringup.scenario import SimConfig
    config = SimConfig(scenario='paper-circle', plant='paper', law='paper', gamma='paper',
                       alpha0=0.5, start='origin', duration=duration)
    write_offline_bag(config, run_offline(config), bag)


def dds_bag(bag: Path, duration: float, domain_id: int, summary: Path) -> dict:
    """Record the bag with auv-sim over DDS; its wall time and its summary step."""
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, '-m', 'auv_bringup.cli', *CASE1,
                           '--duration', f'{duration}', '--transport', 'dds', '--clock',
                           'lockstep', '--bag', str(bag), '--summary', str(summary),
                           '--quiet'], env=dds_env(domain_id), capture_output=True,
                          text=True)
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        return {'error': f'auv-sim exit status {proc.returncode}: {proc.stderr[-2000:]}'}
    run = json.loads(summary.read_text())['run']
    return {'command_wall_s': wall, 'summary_s': run['summary_s'],
            'summary_share': run['summary_s'] / wall, 'loop_wall_s': run['wall_time_s']}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    source = ap.add_mutually_exclusive_group()
    source.add_argument('--bag', type=Path, help='analyse this bag (default: write one)')
    source.add_argument('--dds', action='store_true',
                        help='record the bag with auv-sim over DDS (and time its summary)')
    ap.add_argument('--duration', type=float, default=700.0, help='simulated s of the bag')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--domain-id', type=int, default=DOMAIN['bag_analysis'])
    ap.add_argument('--json', type=Path, default=RESULTS / 'bag_analysis.json')
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error('--repeats must be at least 1')
    check_domain(args.domain_id)
    work = Path(tempfile.mkdtemp(prefix='auv-bench-bag-'))
    doc: dict = {'duration_s': args.duration, 'repeats': args.repeats}
    try:
        bag = args.bag
        if bag is None:
            bag = work / 'bag'
            if args.dds:
                doc['source'] = 'auv-sim --transport dds --clock lockstep'
                doc['dds'] = dds_bag(bag, args.duration, args.domain_id, work / 'run.json')
                if 'error' in doc['dds']:
                    write_json(args.json, doc)
                    print(f'bag analysis: {doc["dds"]["error"]}', flush=True)
                    return 1
            else:
                doc['source'] = 'written from the offline run (auv_bringup.offline_bag)'
                offline_bag(bag, args.duration)
        else:
            doc['source'] = str(bag)
        mcap_path = next(Path(bag).glob('*.mcap'))
        doc['bag_bytes'] = mcap_path.stat().st_size
        raw, analyze, inproc = [], [], []
        for _ in range(args.repeats):
            n, seconds = raw_read(mcap_path)
            raw.append(seconds)
            analyze.append(analyze_command(Path(bag), work / 'summary.json'))
            inproc.append(in_process(Path(bag)))
        doc['messages'] = n
        doc['raw_mcap_s'] = statistics.median(raw)
        doc['analyze_command_s'] = statistics.median(analyze)
        doc['in_process_s'] = statistics.median(inproc)
        doc['repeats_analyze_command_s'] = analyze
        doc['raw_mcap_msgs_per_s'] = n / doc['raw_mcap_s']
        doc['analyze_msgs_per_s'] = n / doc['analyze_command_s']
        doc['in_process_msgs_per_s'] = n / doc['in_process_s']
        doc['ratio_analyze_to_raw'] = doc['analyze_msgs_per_s'] / doc['raw_mcap_msgs_per_s']
        doc['ratio_in_process_to_raw'] = doc['in_process_msgs_per_s'] / doc['raw_mcap_msgs_per_s']
    finally:
        shutil.rmtree(work, ignore_errors=True)
    write_json(args.json, doc)
    print(f'bag analysis: {doc["messages"]} messages ({doc["source"]}); raw mcap read '
          f'{doc["raw_mcap_msgs_per_s"]:.0f} msg/s; auv-bag analyze '
          f'{doc["analyze_command_s"]:.2f} s end to end = {doc["analyze_msgs_per_s"]:.0f} '
          f'msg/s (ratio {doc["ratio_analyze_to_raw"]:.2f}); in process '
          f'{doc["in_process_s"]:.2f} s (ratio {doc["ratio_in_process_to_raw"]:.2f})'
          + (f'; auv-sim summary {doc["dds"]["summary_s"]:.2f} s of '
             f'{doc["dds"]["command_wall_s"]:.1f} s ({100 * doc["dds"]["summary_share"]:.1f} %)'
             if 'dds' in doc else ''), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
