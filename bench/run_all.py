"""The benchmark suite in one command: real-time loop over DDS, lockstep over DDS, offline
single and batch runs, the recorder (bench/bench_recorder.py, if present), the bag
analysis (bench/bag_analysis.py) and the ping-pong floor, on the machine at hand. Prints
Markdown tables (machine, results, each target met or not) and writes everything to
bench/results/bench.json.

    python bench/run_all.py            # full: a few minutes (the full Case 1 over DDS
                                       #   when the short run predicts < 10 min)
    python bench/run_all.py --quick    # shorter runs, Case 1 over DDS extrapolated
    python bench/run_all.py --full     # always run the full Case 1 over DDS

Each part runs in its own process with a hard timeout; a part that fails is reported as
such and the others still run. These are benchmarks, not tests: nothing here fails on
speed. Every DDS process uses ROS_DOMAIN_ID 100-109 or 120-129 and LOCALHOST discovery.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from common import (
    BENCH,
    DOMAIN,
    RESULTS,
    loadavg,
    machine_info,
    run_json_script,
    setup_paths,
    stop_pid,
    write_json,
)

setup_paths()

CASE1_AUTO_LIMIT_S = 600.0
NODES = ('plant', 'controller', 'trajectory', 'recorder')


# --- running the parts ---------------------------------------------------------------------------
def _part(script: str, args: list[str], name: str, timeout: float) -> dict[str, Any]:
    out = RESULTS / f'{name}.json'
    t = time.monotonic()
    print(f'--- {name}: {script} {" ".join(args)}', flush=True)
    doc = run_json_script([str(BENCH / script), *args, '--json', str(out)], out, timeout,
                          log=RESULTS / f'{name}.log')
    doc['part_wall_s'] = time.monotonic() - t
    if 'error' in doc:
        print(f'    {name}: {doc["error"]} (log: {RESULTS / f"{name}.log"})', flush=True)
    else:
        log = (RESULTS / f'{name}.log').read_text(errors='replace').strip()
        if log:
            print('    ' + log.replace('\n', '\n    '), flush=True)
    return doc


def run_recorder(quick: bool, timeout: float) -> dict[str, Any] | None:
    """bench/bench_recorder.py (written separately) and its bench/results/recorder.json."""
    script = BENCH / 'bench_recorder.py'
    if not script.exists():
        return None
    out = RESULTS / 'recorder.json'
    args = []
    if quick:
        try:
            helptext = subprocess.run([sys.executable, str(script), '--help'], timeout=60,
                                      capture_output=True, text=True).stdout
        except subprocess.TimeoutExpired:
            helptext = ''
        if '--quick' in helptext:
            args.append('--quick')
    print(f'--- recorder: bench_recorder.py {" ".join(args)}', flush=True)
    if out.exists():
        out.unlink()
    log = RESULTS / 'recorder.log'
    t = time.monotonic()
    with open(log, 'w') as logf:
        p = subprocess.Popen([sys.executable, str(script), *args], stdout=logf,
                             stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             cwd=BENCH.parent)
        try:
            rc = p.wait(timeout)
        except subprocess.TimeoutExpired:
            stop_pid(p, grace=20.0)
            return {'error': f'timeout after {timeout:.0f} s', 'part_wall_s': time.monotonic() - t}
    try:
        doc = json.loads(out.read_text())
    except (OSError, ValueError) as exc:
        return {'error': f'exit status {rc}, no {out.name}: {exc}',
                'part_wall_s': time.monotonic() - t}
    if not isinstance(doc, dict):
        doc = {'result': doc}
    if rc != 0:
        doc.setdefault('error', f'exit status {rc}')
    doc['part_wall_s'] = time.monotonic() - t
    return doc


# the latency figure, where docs/performance.md shows it
FIGURE = BENCH.parent / 'docs' / 'figures' / 'latency.png'


# --- formatting ----------------------------------------------------------------------------------
def f(v: Any, fmt: str = '.3g', unit: str = '') -> str:
    if v is None:
        return '-'
    if isinstance(v, (int, float)):
        return f'{v:{fmt}}{unit}'
    return str(v)


def pct(v: float | None) -> str:
    return '-' if v is None else f'{100 * v:.1f} %'


def table(head: list[str], rows: list[list[str]]) -> str:
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    lines += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(lines)


def get(d: Any, *path: str) -> Any:
    for p in path:
        if not isinstance(d, dict):
            return None
        d = d.get(p)
    return d


def _flatten(d: Any, prefix: str = '') -> list[tuple[str, Any]]:
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _flatten(v, f'{prefix}.{k}' if prefix else str(k))
    elif isinstance(d, (int, float)) and not isinstance(d, bool):
        out.append((prefix, d))
    return out


# --- targets -------------------------------------------------------------------------------------
DEFAULT_EXECUTOR = 'events'     # the nodes' default (node_main.py, AUV_EXECUTOR)


def _rt(results: dict, rate: int) -> dict | None:
    """The real-time run at ``rate`` with auv-sim's defaults: the nodes' executor (else
    any), reliable subscriptions, placement by the scheduler, --rt-priority auto."""
    runs = [r for r in get(results, 'realtime', 'runs') or [] if r.get('rate_hz') == rate
            and r.get('loop_reliability', 'reliable') == 'reliable'
            and r.get('cpu_affinity', 'auto') == 'auto'
            and r.get('rt_priority_mode', 'auto') == 'auto']
    return next((r for r in runs if r.get('executor') == DEFAULT_EXECUTOR),
                runs[0] if runs else None)


def _single_case1(res: dict) -> dict:
    engines = get(res, 'offline', 'single', 'engines') or {}
    return engines.get('offline') or {}


def targets(res: dict) -> list[dict[str, Any]]:
    t: list[dict[str, Any]] = []

    def add(name: str, value: str, ok: bool | None, note: str = '') -> None:
        t.append({'target': name, 'measured': value,
                  'status': 'n/a' if ok is None else ('met' if ok else 'not met'), 'note': note})

    r500, r1k = _rt(res, 500), _rt(res, 1000)
    ot, p99 = get(r500, 'on_time_share'), get(r500, 'latency_ms', 'p99')
    add('real time 500 Hz: >= 99 % of cycles on time, latency p99 <= 2 ms',
        f'{pct(ot)}, p99 {f(p99, ".2f", " ms")}',
        None if ot is None or p99 is None else (ot >= 0.99 and p99 <= 2.0))
    ot = get(r1k, 'on_time_share')
    add('real time 1 kHz: >= 95 % of cycles on time', pct(ot), None if ot is None else ot >= 0.95)
    cpu = get(r500, 'cpu_cores_total')
    add('real time 500 Hz: total CPU under one core', f(cpu, '.2f', ' cores'),
        None if cpu is None else cpu < 1.0)

    def median_note(runs: list | None, fmt: str) -> str:
        return (f'median of {len(runs)} ({", ".join(f(v, fmt) for v in runs)})'
                if runs and len(runs) > 1 else '')

    short = get(res, 'lockstep', 'short') or {}
    ls = short.get('steps_per_wall_s')
    add('lockstep: >= 2000 steps/s', f(ls, '.0f', ' steps/s'), None if ls is None else ls >= 2000,
        median_note(short.get('repeats_steps_per_wall_s'), '.0f'))
    c1 = get(res, 'lockstep', 'case1')
    if c1 and 'error' not in c1 and c1.get('end_to_end_wall_s'):
        v, note = c1['end_to_end_wall_s'], 'measured'
    else:
        v = get(res, 'lockstep', 'case1_extrapolated', 'end_to_end_wall_s')
        note = 'extrapolated from the short run'
    add('lockstep: Case 1 (70,000 steps) end to end in under 40 s', f(v, '.1f', ' s'),
        None if v is None else v < 40.0, note)
    # the reliable setting, reported beside the default (best effort in lockstep)
    short = get(res, 'lockstep', 'short_reliable') or {}
    ls = short.get('steps_per_wall_s')
    if ls is not None:
        add('lockstep: >= 2000 steps/s, reliable subscriptions',
            f(ls, '.0f', ' steps/s'), ls >= 2000, '; '.join(x for x in (
                '--loop-reliability reliable',
                median_note(short.get('repeats_steps_per_wall_s'), '.0f')) if x))
    v = get(res, 'lockstep', 'case1_reliable', 'end_to_end_wall_s')
    if v is not None:
        add('lockstep: Case 1 end to end in under 40 s, reliable subscriptions',
            f(v, '.1f', ' s'), v < 40.0, 'measured; --loop-reliability reliable')
    off = _single_case1(res).get('end_to_end_s_median')
    add('offline: Case 1 (70,000 steps) in under 2 s, one run', f(off, '.2f', ' s'),
        None if off is None else off < 2.0,
        'end to end: the offline loop on floats with the ControllerCore as the node runs it')
    for exp in ('sweep', 'monte-carlo'):
        b = next((s for s in get(res, 'offline', 'batch', 'sizes') or []
                  if s['n'] == 1000 and s.get('experiment', 'sweep') == exp), None)
        v = get(b, 'run_steps_per_s')
        add(f'offline: batch of 1000 runs >= 2 million run-steps/s ({exp})',
            f(v, '.3g', ' run-steps/s'), None if v is None else v >= 2e6,
            '; '.join(x for x in (
                f'numpy-vectorised over runs, {f(get(b, "processes"), "d")} processes, '
                'set-up included', median_note(get(b, 'repeats_run_steps_per_s'), '.3g')) if x))
    ba = res.get('bag_analysis') or {}
    v = ba.get('analyze_command_s')
    add(f'bag analysis: 700 s Case 1 bag ({f(ba.get("messages"), "d")} messages) analysed '
        'in <= 3 s end to end', f(v, '.2f', ' s'), None if v is None else v <= 3.0,
        f'auv-bag analyze; {f(ba.get("ratio_analyze_to_raw"), ".2f")} x the raw mcap read rate')
    share = get(ba, 'dds', 'summary_share')
    add('auv-sim --transport dds: the summary adds <= 10 % to its wall time',
        pct(share), None if share is None else share <= 0.10,
        f'{f(get(ba, "dds", "summary_s"), ".2f", " s")} of '
        f'{f(get(ba, "dds", "command_wall_s"), ".1f", " s")}' if share is not None
        else 'full mode only (--dds)')
    loop = get(r500, 'latency_ms', 'p50')
    kind = get(r500, 'executor') or 'single'
    rtt = get(res, 'pingpong', 'executors', kind, 'rtt_ms', 'p50')
    ratio = loop / rtt if loop and rtt else None
    add('loop latency within 1.5 x the ping-pong floor (500 Hz loop p50 / ping-pong RTT p50, '
        f'same executor: {kind})', f'{f(loop, ".3f")} / {f(rtt, ".3f")} ms = {f(ratio, ".2f")}',
        None if ratio is None else ratio <= 1.5)
    return t


RECORDER_KEYS = ('rate_hz', 'achieved_step_rate_hz', 'sent', 'recorded', 'lost',
                 'written_msgs_per_s', 'recorder_cpu_percent', 'recorder_cpu_ms_per_1000_msgs',
                 'publisher_cpu_percent')


def recorder_section(rec: dict) -> str:
    """A table of recorder.json: its list of per-rate results (known columns first), or
    its numbers flattened; the best loss-free write rate and its CPU per 1000 messages."""
    rows_src = next((v for v in rec.values() if isinstance(v, list) and v
                     and all(isinstance(x, dict) for x in v)), None)
    lines = []
    if rows_src:
        cols = [k for k in RECORDER_KEYS if k in rows_src[0]] or \
            [k for k, v in rows_src[0].items() if isinstance(v, (int, float))][:10]
        lines.append(table(cols, [[str(r[c]) if isinstance(r.get(c), int) else f(r.get(c), '.4g')
                                   for c in cols] for r in rows_src]))
        clean = [r for r in rows_src if r.get('lost') == 0 and r.get('written_msgs_per_s')]
        if clean:
            best = max(clean, key=lambda r: r['written_msgs_per_s'])
            lines += ['', f'Written without loss: up to {best["written_msgs_per_s"]:.0f} msg/s '
                          f'(at {f(best.get("rate_hz"), "g")} Hz steps), recorder CPU '
                          f'{f(best.get("recorder_cpu_ms_per_1000_msgs"), ".0f")} ms per 1000 '
                          'messages.']
    else:
        flat = [(k, v) for k, v in _flatten(rec) if k != 'part_wall_s']
        lines.append(table(['result', 'value'], [[k, f(v, '.4g')] for k, v in flat[:24]])
                     if flat else '-')
    if 'error' in rec:
        lines += ['', f'ERROR {rec["error"]}']
    return '\n'.join(lines)


def _missing_where(r: dict) -> str:
    """Where a run's missing commands are, if many of them are together."""
    lead, longest = r.get('missing_before_first_command'), r.get('longest_missing_run')
    if not longest or longest < 10:
        return ''
    return f' ({lead} before the first, longest gap {longest})'


# --- report --------------------------------------------------------------------------------------
def realtime_variant(r: dict) -> str:
    """What sets a real-time run apart: executor, subscriptions, placement, scheduling
    (the table's row and the figure's legend say the same)."""
    return (r.get('executor', 'single')
            + ('' if r.get('loop_reliability', 'reliable') == 'reliable'
               else ', best-effort subscriptions')
            + {'pair': ', plant and controller on one CPU', 'off': ', unpinned'}.get(
                r.get('cpu_affinity', 'auto'), '')
            + (f', SCHED_FIFO {r["rt_priority"]}' if r.get('rt_priority')
               else ', normal scheduling'))


def report(doc: dict) -> str:
    m, res = doc['machine'], doc['results']
    skipped = set(doc.get('skipped') or ())

    def not_run(part: str, d: dict) -> str:
        return 'skipped (--skip)' if part in skipped else f'not run: {d.get("error", "-")}'

    out = ['# AUV benchmark', '',
           table(['machine', ''], [
               ['CPU', f'{m["nproc"]} x {m["cpu_model"]}'],
               ['memory', f(m.get('mem_total_mib'), 'd', ' MiB')],
               ['Python / numpy', f'{m["python"]} / {m.get("numpy")}'],
               ['rclpy / RMW', f'{m.get("rclpy")} / {m.get("rmw")}'],
               ['kernel', m.get('kernel', '-')],
               ['Python speed (1 million small float calls, best of 5)',
                f(m.get('python_reference_s'), '.2f', ' s')],
               ['load average start / end', f'{m.get("loadavg_at_start")} / '
                                            f'{doc.get("loadavg_at_end")}'],
               ['mode', doc['mode']], ['suite wall time', f(doc.get('wall_s'), '.0f', ' s')],
               ['date (UTC)', doc['started_utc']]]), '']

    rt = res.get('realtime') or {}
    rows = []
    for r in rt.get('runs') or []:
        per = r.get('per_process') or {}
        rows.append([
            f'{r["rate_hz"]} Hz ({realtime_variant(r)})',
            f(r.get('achieved_rate_hz'), '.1f', ' Hz'),
            pct(r.get('on_time_share')), pct(r.get('within_dt_share')),
            f(get(r, 'latency_ms', 'p50'), '.3f'), f(get(r, 'latency_ms', 'p99'), '.2f'),
            ' / '.join(f(get(per, n, 'cpu_cores'), '.2f') for n in NODES),
            f(r.get('cpu_cores_total'), '.2f'),
            ' / '.join(f(get(per, n, 'rss_mib_max'), '.0f') for n in NODES),
            f(r.get('other_busy_cores'), '.2f'),
            f(r.get('missing_commands'), 'd') + _missing_where(r),
            f(r.get('start_wait_s'), '.2f')
            + ('' if 'error' not in r else f' ERROR {r["error"]}')])
    out += ['## 1. Real-time loop over DDS (4 processes, plant on a wall timer)', '',
            table(['rate', 'achieved', 'on time', 'within dt', 'latency p50 ms', 'p99 ms',
                   'CPU cores plant / controller / trajectory / recorder', 'CPU total',
                   'RSS MiB plant / controller / trajectory / recorder',
                   'other load, cores', 'missing cmds', 'start wait s'], rows) if rows
            else not_run('realtime', rt), '',
            'On time: the command for odometry k was published before odometry k+1; within '
            'dt: less than one nominal period after odometry k. '
            'Latency: DDS source timestamp of cmd_wrench - that of the odometry it answers '
            '(of a resent sample, the copy sent last before the answer). Start wait: from '
            'the first t = 0 odometry to the copy the controller answered, when the '
            "plant's clock starts (not in the other columns). "
            'CPU and RSS sampled from /proc during the loop; "other load": the rest of the '
            'machine meanwhile.', '']

    ls = res.get('lockstep') or {}
    rows = []
    for key, label in (('short', 'short run'), ('short_unpinned', 'short run, unpinned'),
                       ('short_reliable', 'short run, reliable subscriptions'),
                       ('case1', 'Case 1, measured'),
                       ('case1_reliable', 'Case 1, measured, reliable subscriptions'),
                       ('case1_extrapolated', 'Case 1, extrapolated')):
        r = ls.get(key)
        if not r:
            continue
        rows.append([label, f(r.get('steps'), 'd'), f(r.get('steps_per_wall_s'), '.0f'),
                     f(r.get('end_to_end_wall_s'), '.1f'), f(r.get('fixed_overhead_s'), '.1f'),
                     f(get(r, 'latency_ms', 'p50'), '.3f'), f(r.get('cpu_cores_total'), '.2f'),
                     f(r.get('odom_repeats'), 'd') + (f' ERROR {r["error"]}' if 'error' in r
                                                      else ''),
                     ', '.join(f(v, '.0f') for v in r.get('repeats_steps_per_wall_s') or [])
                     or '-'])
    out += ['## 2. Lockstep over DDS (dt 0.01 s, Case 1 set-up)', '',
            table(['run', 'steps', 'steps / wall s', 'end to end s', 'fixed overhead s',
                   'latency p50 ms', 'CPU total', 'resends', 'repeats, steps / wall s'], rows)
            if rows else not_run('lockstep', ls), '',
            'End to end: first process started to last process stopped (start-up, discovery, '
            'run, stop, bag closed). Short runs: the median of the repeats '
            '(run one after the other; its row is that run\'s). Placement: --cpu-affinity '
            'auto (plant and controller on one CPU, trajectory and recorder on the other) '
            'unless "unpinned" (the scheduler places them); loop subscriptions best effort '
            '(auv-sim\'s lockstep default, --loop-reliability auto) unless "reliable".', '']

    fl = res.get('lockstep_floor') or {}
    rows = [[v.get('payload', '-'), 'one CPU' if v.get('pinned') else 'unpinned',
             f(v.get('round_trips'), 'd'), f(v.get('round_trips_per_s'), '.0f'),
             f(v.get('cpu_cores'), '.2f'), '-' if 'error' not in v else f'ERROR {v["error"]}']
            for v in fl.get('variants') or []]
    best = max((v.get('round_trips_per_s') or 0 for v in fl.get('variants') or []
                if v.get('payload') == 'raw'), default=0)
    ls_rate = get(ls, 'short', 'steps_per_wall_s')
    out += ['## 2b. Floor of lockstep: back-to-back ping-pong (bench/lockstep_floor.py)', '',
            table(['payload', 'placement', 'round trips', 'round trips / s', 'CPU cores',
                   'error'], rows) if rows else not_run('lockstep_floor', fl), '',
            'Odometry -> WrenchStamped, each sent as soon as the previous one is in, LOOP QoS, '
            'EventsExecutor: a lockstep step with no work in it. raw: CDR bytes both ways, as '
            f'the nodes send them. Lockstep reaches {f(ls_rate, ".0f")} steps/s of this '
            f'floor\'s {f(best or None, ".0f")}: the rest is the work of the nodes in the '
            'step (parsing, checks, law, RK4, the estimate, the recorder\'s share).', '']

    off = res.get('offline') or {}
    s = off.get('single') or {}
    rows = []
    for engine, e in (s.get('engines') or {}).items():
        rows.append([f'Case 1, one run ({engine})', f(s.get('samples'), 'd'),
                     f(e.get('end_to_end_s_median'), '.2f'), f(e.get('steps_per_s_median'), '.0f'),
                     f(e.get('real_time_factor_median'), '.0f'), '-', '-', '-'])
    b = off.get('batch') or {}
    for r in b.get('sizes') or []:
        rows.append([f'batch N = {r["n"]}, {r.get("experiment", "sweep")}',
                     f(r['run_steps'], 'd'), f(r['wall_s'], '.2f'),
                     f(r['run_steps_per_s'], '.0f'),
                     f(r['run_steps'] / (r['wall_s'] or 1) * 0.01, '.0f'),
                     f(r.get('workers_cpu_cores'), '.2f'), f(r.get('machine_busy_cores'), '.2f'),
                     ', '.join(f(v, '.3g') for v in r.get('repeats_run_steps_per_s') or [])
                     or '-'])
    experiments = b.get('experiments') or {}
    out += ['## 3. Offline (no DDS)', '',
            table(['run', 'run-steps', 'wall s', 'run-steps / s', 'real-time factor',
                   'workers CPU, cores', 'machine busy, cores', 'repeats, run-steps / s'],
                  rows)
            if rows else not_run('offline', off),
            '', f'Batch: {b.get("engine", "-")}; {f(b.get("run_duration_s"), "g")} s per run '
                f'at dt 0.01 s; sweep: {experiments.get("sweep", "-")}; Monte Carlo: '
                f'{experiments.get("monte-carlo", "-")}; up to {b.get("workers", "-")} worker '
                f'processes (pool start {f(b.get("pool_start_s"), ".2f")} s, not timed). Wall '
                'time from handing out the configurations to the last summary (set-up of each '
                'run included); a batch row is the median of its repeats (one after the '
                'other). Single run: median of the repeats, run_offline end to end '
                '(set-up, run, RunLog).', '']

    rec = res.get('recorder')
    out += ['## 4. Recorder (bench/bench_recorder.py, bench/results/recorder.json)', '']
    if 'recorder' in skipped:
        out += ['skipped (--skip)', '']
    elif rec is None:
        out += ['not run: bench/bench_recorder.py is not there', '']
    else:
        out += [recorder_section(rec), '']

    ba = res.get('bag_analysis') or {}
    out += ['## 4b. Bag analysis (bench/bag_analysis.py, bench/results/bag_analysis.json)', '']
    if 'bag_analysis' in skipped or 'messages' not in ba:
        out += [not_run('bag_analysis', ba), '']
    else:
        out += [table(['bag', 'messages', 'raw mcap read, msg/s', 'auv-bag analyze, s',
                       'analyze, msg/s', 'ratio', 'in process, s', 'auv-sim summary share'],
                      [[ba.get('source', '-'), f(ba['messages'], 'd'),
                        f(ba.get('raw_mcap_msgs_per_s'), '.0f'),
                        f(ba.get('analyze_command_s'), '.2f'),
                        f(ba.get('analyze_msgs_per_s'), '.0f'),
                        f(ba.get('ratio_analyze_to_raw'), '.2f'),
                        f(ba.get('in_process_s'), '.2f'),
                        pct(get(ba, 'dds', 'summary_share'))]]), '',
                'Raw: mcap.reader.make_reader(f).iter_messages() over the file. Analyze: '
                'the command end to end (start, imports, read, decode, summary). Ratio: '
                'analyze / raw messages per second. Medians of the repeats.', '']

    pp = res.get('pingpong') or {}
    rows = []
    for kind, r in (pp.get('executors') or {}).items():
        rows.append([kind, f(r.get('round_trips'), 'd'), f(get(r, 'rtt_ms', 'p50'), '.3f'),
                     f(get(r, 'rtt_ms', 'p99'), '.2f'), f(get(r, 'answer_ms', 'p50'), '.3f'),
                     f(get(r, 'answer_ms', 'p99'), '.2f'),
                     f(get(r, 'cpu_cores', 'ping'), '.2f') + ' / ' +
                     f(get(r, 'cpu_cores', 'pong'), '.2f'),
                     '-' if 'error' not in r else f'ERROR {r["error"]}'])
    kind = get(_rt(res, 500), 'executor') or 'single'
    loop500 = get(_rt(res, 500), 'latency_ms')
    rtt = get(pp, 'executors', kind, 'rtt_ms')
    ans = get(pp, 'executors', kind, 'answer_ms')
    ratio = lambda a, b: f(a / b, '.2f') if a and b else '-'      # noqa: E731
    out += ['## 5. Floor: rclpy ping-pong (Odometry -> WrenchStamped, LOOP QoS, two processes)',
            '', table(['executor', 'round trips', 'RTT p50 ms', 'RTT p99 ms', 'answer p50 ms',
                       'answer p99 ms', 'CPU ping / pong', 'error'], rows) if rows
            else not_run('pingpong', pp), '',
            f'Paced at {f(pp.get("rate_hz"), "g")} Hz. Answer: the loop\'s latency definition '
            f'without the law. Loop (500 Hz, {kind} executor) over the floor (same executor): '
            f'p50 latency / RTT p50 = {ratio(get(loop500, "p50"), get(rtt, "p50"))}, '
            f'p50 latency / answer p50 = {ratio(get(loop500, "p50"), get(ans, "p50"))}, '
            f'p99 latency / answer p99 = {ratio(get(loop500, "p99"), get(ans, "p99"))}.', '']

    nc = res.get('node_costs') or {}
    checks = nc.get('checks') or {}
    rows = [[name, f(v, '.1f')] for name, v in (nc.get('us_per_call') or {}).items()]
    out += ['## 6. Inside the nodes: one lockstep step, in one process (bench/node_costs.py)',
            '', table(['call', 'us per call'], rows) if rows else not_run('node_costs', nc),
            '', 'The lockstep loop of the default auv-sim run in one process: each '
            'callback called directly with the bytes the other node published (publishers '
            'replaced by sinks), median of blocks, warm caches; the reference window per '
            'window (one every half horizon); rclpy\'s own (de)serialisation of the same '
            'messages for comparison.'
            + (f' Checked: {checks.get("plant_steps")} plant steps, '
               f'{checks.get("commands_answered")} samples answered, '
               f'{checks.get("controller_rejected")} rejected.' if checks else ''), '']

    out += ['## Targets (2-core machine; benchmarks, not tests)', '',
            table(['target', 'measured', 'status', 'note'],
                  [[t['target'], t['measured'], t['status'], t['note']]
                   for t in doc['targets']]), '']
    return '\n'.join(out)


def latency_figure(res: dict, path: Path) -> str | None:
    """Odometry -> command latency distribution (CDF) of each real-time run, one curve per
    run (colour: rate; line: what the run changes), drawn to ``path``; its path, or None
    without data or matplotlib."""
    runs = [r for r in get(res, 'realtime', 'runs') or [] if r.get('latency_ms_quantiles')]
    if not runs:
        return None
    try:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    import numpy as np
    fig, ax = plt.subplots(figsize=(9.5, 5.2))
    share = np.linspace(0.0, 100.0, 201)
    rates = sorted({r['rate_hz'] for r in runs})
    colours = dict(zip(rates, plt.get_cmap('viridis')(np.linspace(0.0, 0.85, len(rates)))))
    variants = list(dict.fromkeys(realtime_variant(r) for r in runs))   # the default first
    dashes = dict(zip(variants, ('-', '--', ':', '-.', (0, (5, 1, 1, 1)), (0, (1, 3)))))
    for r in runs:
        q = r['latency_ms_quantiles']
        ax.plot(q, share[:len(q)], color=colours[r['rate_hz']],
                linestyle=dashes.get(realtime_variant(r), '-'), linewidth=1.3,
                label=f'{r["rate_hz"]} Hz, {realtime_variant(r)}: '
                      f'p99 {get(r, "latency_ms", "p99"):.2f} ms')
    ax.set_xscale('log')
    ax.axvline(2.0, color='grey', linestyle=':', linewidth=1)
    ax.set_xlabel('odometry -> command latency, ms (DDS source timestamps; log scale)')
    ax.set_ylabel('share of commands, %')
    ax.set_ylim(0, 100)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=7, loc='lower right')
    ax.set_title('Real-time loop over DDS, 4 processes (bench/run_all.py)', fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='short runs (about 2 minutes)')
    ap.add_argument('--full', action='store_true',
                    help='always run the full Case 1 over DDS (default: if predicted < 10 min)')
    ap.add_argument('--no-case1', action='store_true', help='never run the full Case 1 over DDS')
    ap.add_argument('--realtime-executors', default=DEFAULT_EXECUTOR,
                    help='executors of the real-time loop, e.g. events,single (events: '
                         'rclpy.experimental.EventsExecutor in the three project nodes, their '
                         'default; single: the SingleThreadedExecutor); the targets use events')
    ap.add_argument('--no-best-effort', action='store_true',
                    help='skip the real-time rows with best-effort loop subscriptions')
    ap.add_argument('--no-reliable-lockstep', action='store_true',
                    help='skip the lockstep rows with reliable loop subscriptions')
    ap.add_argument('--no-rt-priority', action='store_true',
                    help='skip the real-time rows without SCHED_FIFO for plant and controller '
                    '(--rt-priority off)')
    ap.add_argument('--no-placement', action='store_true',
                    help='skip the placement comparison rows (real time with --cpu-affinity '
                    'pair, lockstep with off)')
    ap.add_argument('--figure', type=Path, default=FIGURE,
                    help='where to draw the latency distributions of the real-time runs')
    ap.add_argument('--skip', default='', help='parts to skip: realtime,lockstep,'
                                               'lockstep_floor,node_costs,offline,recorder,'
                                               'bag_analysis,pingpong')
    ap.add_argument('--json', type=Path, default=RESULTS / 'bench.json')
    args = ap.parse_args(argv)
    skip = set(filter(None, args.skip.split(',')))
    q = args.quick
    t0 = time.monotonic()
    doc: dict[str, Any] = {
        'mode': 'quick' if q else 'full', 'machine': machine_info(),
        'started_utc': dt.datetime.now(dt.timezone.utc).strftime('%Y-%m-%d %H:%M:%S'),
        'argv': sys.argv[1:], 'skipped': sorted(skip), 'results': {}}
    res = doc['results']
    RESULTS.mkdir(parents=True, exist_ok=True)

    if 'pingpong' not in skip:
        count = 1000 if q else 3000
        res['pingpong'] = _part('pingpong.py', ['--count', str(count), '--rate', '500'],
                                'pingpong', 120 + 2 * 2 * count / 500)
    if 'realtime' not in skip:
        dur = 4.0 if q else 10.0
        runs = []
        for kind in filter(None, args.realtime_executors.split(',')):
            name = f'realtime-{kind}'
            part = _part('realtime_loop.py', ['--duration', f'{dur}', '--executor', kind],
                         name, 4 * (dur + 120))
            runs += part.get('runs') or []
            if 'error' in part and not part.get('runs'):
                res.setdefault('realtime', {})['error'] = part['error']
        # beside the defaults, one lever changed at a time, at the two high rates
        levers = (
            # the opt-in lever (loop_reliability: best_effort)
            (args.no_best_effort, ['--loop-reliability', 'best_effort'],
             'realtime-best-effort'),
            # the scheduling lever: the same without real-time priority for the pair
            (args.no_rt_priority, ['--rt-priority', 'off', '--domain-id',
                                   str(DOMAIN['realtime_normal'])],
             'realtime-normal-scheduling'),
            # the placement lever: in real time auv-sim leaves placement to the
            # scheduler (--cpu-affinity auto); the same with the lockstep placement
            (args.no_placement, ['--cpu-affinity', 'pair', '--domain-id',
                                 str(DOMAIN['realtime_pair'])], 'realtime-pair'))
        for skipped_lever, extra, name in levers:
            if not skipped_lever:
                part = _part('realtime_loop.py', ['--duration', f'{dur}', '--executor',
                                                  DEFAULT_EXECUTOR, '--rates', '500,1000',
                                                  *extra], name, 2 * (dur + 120))
                runs += part.get('runs') or []
        res.setdefault('realtime', {})['runs'] = runs
    if 'lockstep' not in skip:
        dur = 30.0 if q else 100.0       # steps: 3000 or 10,000 (see lockstep.py)
        short = ['--duration', f'{dur}', '--repeats', '1' if q else '3']
        ls = _part('lockstep.py', short, 'lockstep', 600)
        if not args.no_placement:
            un = _part('lockstep.py', short + ['--cpu-affinity', 'off',
                                               '--domain-id', str(DOMAIN['lockstep_unpinned'])],
                       'lockstep-unpinned', 600)
            ls['short_unpinned'] = un.get('short') or {'error': un.get('error', 'no result')}
        if not args.no_reliable_lockstep:
            rel = _part('lockstep.py', short + ['--loop-reliability', 'reliable', '--domain-id',
                                                str(DOMAIN['lockstep_reliable'])],
                        'lockstep-reliable', 600)
            ls['short_reliable'] = rel.get('short') or {'error': rel.get('error', 'no result')}
        predicted = get(ls, 'case1_extrapolated', 'end_to_end_wall_s')
        want = args.full or (not q and not args.no_case1 and predicted is not None
                             and predicted < CASE1_AUTO_LIMIT_S)
        if args.no_case1:
            want = False
        ls['case1_decision'] = ('run' if want else 'skipped') + \
            f' (predicted {f(predicted, ".0f", " s")}; --full forces, --quick/--no-case1 skip)'
        if want:
            c1 = _part('lockstep.py', ['--no-short', '--case1'], 'lockstep-case1',
                       max(1800.0, 3 * (predicted or 600)))
            ls['case1'] = c1.get('case1') or {'error': c1.get('error', 'no result')}
            if not args.no_reliable_lockstep:
                c1 = _part('lockstep.py', ['--no-short', '--case1', '--loop-reliability',
                                           'reliable', '--domain-id',
                                           str(DOMAIN['case1_reliable'])],
                           'lockstep-case1-reliable', max(1800.0, 3 * (predicted or 600)))
                ls['case1_reliable'] = c1.get('case1') or {
                    'error': c1.get('error', 'no result')}
        res['lockstep'] = ls
    if 'lockstep_floor' not in skip:
        res['lockstep_floor'] = _part('lockstep_floor.py',
                                      ['--count', '2000' if q else '5000'],
                                      'lockstep-floor', 400)
    if 'node_costs' not in skip:
        res['node_costs'] = _part('node_costs.py', ['--repeats', '3' if q else '5'],
                                  'node-costs', 300)
    if 'offline' not in skip:
        res['offline'] = _part('offline_batch.py',
                               ['--repeats', '1' if q else '3',
                                '--batch-repeats', '1' if q else '3',
                                '--run-duration', '5' if q else '60'], 'offline', 1800)
    if 'recorder' not in skip:
        rec = run_recorder(q, 900)
        if rec is not None:
            res['recorder'] = rec
    if 'bag_analysis' not in skip:
        # full: the Case 1 bag recorded by auv-sim over DDS (and its summary's share of
        # the run); quick: the same bag written from the offline run
        res['bag_analysis'] = _part('bag_analysis.py', ['--repeats', '1' if q else '3']
                                    + ([] if q else ['--dds']), 'bag-analysis', 1800)

    doc['wall_s'] = time.monotonic() - t0
    doc['loadavg_at_end'] = loadavg()
    doc['targets'] = targets(res)
    figure = latency_figure(res, args.figure)
    # inside the repository: relative, so the JSON names no path of this machine
    doc['figure'] = (str(Path(figure).resolve().relative_to(BENCH.parent))
                     if figure and Path(figure).resolve().is_relative_to(BENCH.parent)
                     else figure)
    text = report(doc)
    doc['report_markdown'] = text
    write_json(args.json, doc)
    print()
    print(text)
    print(f'JSON: {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
