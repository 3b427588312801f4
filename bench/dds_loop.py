"""The DDS run of the benchmarks: ``auv_bringup.dds_run.run_dds`` as it is (same
parameters file, the plant's ``min_odom_subscribers=2``, same start and stop order), plus
a sampler of CPU time and RSS of every node process, and the loop's timing read back
from the bag.

Timing from the bag (the recorder writes MCAP ``log_time`` = wall receive time and
``publish_time`` = DDS source timestamp, both CLOCK_REALTIME on this machine):
for each odometry sample k,
  latency_k = publish time of the cmd_wrench stamped like odom_k - publish time of odom_k
  on_time_k = that command was published before odom_{k+1}
a sample without a command counts as late (and is counted as missing).
"""
from __future__ import annotations

import json
import os
import shutil
import struct
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from common import ProcSampler, check_domain, percentiles

NODE_ORDER_START = ('recorder', 'controller', 'trajectory', 'plant')
NODE_ORDER_STOP = ('plant', 'trajectory', 'controller', 'recorder')


@dataclass
class LoopRun:
    status: str = 'not started'
    exit_codes: dict[str, int | None] = field(default_factory=dict)
    wall_time_s: float = 0.0            # first process started -> last process stopped
    plant_exit_wall_ns: int | None = None
    sampler: ProcSampler | None = None
    logs: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == 'done' and all(c == 0 for c in self.exit_codes.values())


def run_loop(config, bag: Path, *, domain_id: int, namespace: str = 'auv',
             timeout: float | None = None, sample_period: float = 0.1,
             extra_env: dict[str, str] | None = None,
             cpus: dict[str, frozenset[int]] | None = None,
             rt_priority: int | None = None, batch: bool = False) -> LoopRun:
    """Run ``config`` (a SimConfig) over DDS, recording to ``bag`` (must not exist);
    ``cpus``: node name -> CPUs (auv_bringup.processes.cpu_affinity); ``rt_priority``:
    SCHED_FIFO priority of plant and controller (processes.rt_priority); ``batch``:
    SCHED_BATCH for them instead (processes.loop_batch)."""
    from auv_bringup.dds_run import default_timeout, run_metadata
    from auv_bringup.processes import (
        LOOP_PAIR,
        parameters_yaml,
        ros_environment,
        start_node,
        wait_any_exit,
    )

    check_domain(domain_id)
    node_params = config.node_parameters()
    node_params['plant']['min_odom_subscribers'] = 2          # controller + recorder
    work = Path(tempfile.mkdtemp(prefix='auv-bench-'))
    # the recorder stays reliable, as auv-sim runs it (dds_run.run_dds)
    recorder_params = {'bag_dir': str(bag.resolve()),
                       'run_metadata': json.dumps(run_metadata(config, node_params))}
    params_file = work / 'params.yaml'
    params_file.write_text(parameters_yaml({**node_params, 'recorder': recorder_params}))
    env = ros_environment(domain_id, 'LOCALHOST')
    env.update(extra_env or {})
    logs = work / 'logs'
    sim_time = ('-p', 'use_sim_time:=true')
    run = LoopRun(sampler=ProcSampler(period=sample_period).start())
    procs = {}
    placed: list[tuple[int, set[int]]] = []
    t0 = time.monotonic()
    try:
        for name in NODE_ORDER_START:
            procs[name] = start_node(name, params_file, env, logs, namespace,
                                     () if name == 'plant' else sim_time,
                                     (cpus or {}).get(name),
                                     rt_priority if name in LOOP_PAIR else None,
                                     batch and name in LOOP_PAIR)
            run.sampler.add(name, procs[name].pid)
        # the nodes started (they inherit nothing of it): this thread's polls and the
        # sampler's reads stay off the loop pair's CPU, where they would preempt the loop
        # they measure
        placed = _off_the_loop(cpus or {}, (0, run.sampler.native_id))
        run.status = wait_any_exit(list(procs.values()), procs['plant'],
                                   timeout if timeout is not None else default_timeout(config),
                                   poll=0.02)
        run.plant_exit_wall_ns = time.time_ns()
        time.sleep(0.5)      # let the last command and estimate reach the recorder
    finally:
        run.sampler.sample_once()
        for name in NODE_ORDER_STOP:
            if name in procs:
                run.exit_codes[name] = procs[name].stop()
                run.logs[name] = procs[name].log_tail(10)
        run.sampler.stop()
        run.wall_time_s = time.monotonic() - t0
        shutil.rmtree(work, ignore_errors=True)
        for tid, had in placed:
            if tid == 0:            # the sampler's thread has ended
                os.sched_setaffinity(0, had)
    return run


def _off_the_loop(cpus: dict[str, frozenset[int]],
                  tids: tuple[int | None, ...]) -> list[tuple[int, set[int]]]:
    """Move the threads ``tids`` of this process (0: the calling one) to the CPUs the
    loop pair is not pinned to, if there are any; (tid, the CPUs it had) of each moved."""
    from auv_bringup.processes import LOOP_PAIR
    loop = set().union(*(cpus[n] for n in LOOP_PAIR if n in cpus))
    if not loop or not hasattr(os, 'sched_setaffinity'):
        return []
    moved = []
    for tid in tids:
        if tid is None:
            continue
        had = os.sched_getaffinity(tid)
        if had - loop:
            os.sched_setaffinity(tid, had - loop)
            moved.append((tid, had))
    return moved


# --- the bag ---------------------------------------------------------------------------------
_STAMP = struct.Struct('<iI')


def header_stamp_ns(data: bytes) -> int:
    """Header stamp of a CDR (little-endian) message whose first field is a std_msgs/Header:
    the bytes after the 4-byte encapsulation are sec (int32), nanosec (uint32)."""
    if data[1] != 0x01:
        raise ValueError(f'not little-endian CDR (encapsulation {data[:4].hex()})')
    sec, nsec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nsec


def loop_timing(bag: Path, namespace: str = 'auv') -> dict[str, Any]:
    """Rate, on-time share, latency and transport times of the loop recorded in ``bag``."""
    from auv_bag.reader import BagReader, decode
    from auv_common.core.timebase import stamp_to_ns

    odom_topic, cmd_topic = f'/{namespace}/odom', f'/{namespace}/cmd_wrench'
    odom: list[tuple[int, int, int]] = []      # (stamp, publish, receive) ns
    cmd: dict[int, int] = {}                   # stamp -> first publish ns
    checked = set()
    with BagReader(bag) as reader:
        counts = {t: i.count for t, i in reader.topics().items()}
        for m in reader.messages([odom_topic, cmd_topic]):
            stamp = header_stamp_ns(m.data)
            if m.topic not in checked:         # the fast parse agrees with rclpy's
                if stamp_to_ns(decode(m.type_name, m.data).header.stamp) != stamp:
                    raise ValueError(f'{m.topic}: header stamp parse disagrees with rclpy')
                checked.add(m.topic)
            if m.topic == odom_topic:
                odom.append((stamp, m.publish_time_ns, m.log_time_ns))
            elif stamp not in cmd or m.publish_time_ns < cmd[stamp]:
                cmd[stamp] = m.publish_time_ns
    odom.sort(key=lambda r: r[1])
    # a repeated stamp is a resend (lockstep, and t = 0 in real time until the controller
    # answers it): of each, the last copy sent before its command is the one answered
    first_sent: dict[int, int] = {}
    answered: dict[int, tuple[int, int, int]] = {}
    for r in odom:
        first_sent.setdefault(r[0], r[1])
        c = cmd.get(r[0])
        if r[0] not in answered or (c is not None and r[1] <= c):
            answered[r[0]] = r
    unique = sorted(answered.values(), key=lambda r: r[1])
    repeats = len(odom) - len(unique)
    n = len(unique)
    out: dict[str, Any] = {'topic_counts': counts, 'odom_samples': n, 'odom_repeats': repeats,
                           'commands': len(cmd)}
    if unique:      # the start: from the first odometry sent to the copy the loop answered
        out['start_wait_s'] = (unique[0][1] - first_sent[unique[0][0]]) / 1e9
    if n < 2:
        return out
    span_s = (unique[-1][1] - unique[0][1]) / 1e9
    out['first_odom_wall_ns'] = unique[0][1]
    out['last_odom_wall_ns'] = unique[-1][1]
    out['odom_span_s'] = span_s
    out['achieved_rate_hz'] = (n - 1) / span_s if span_s > 0 else None
    periods = [(b[1] - a[1]) / 1e6 for a, b in zip(unique, unique[1:])]
    out['odom_period_ms'] = percentiles(periods, (1, 50, 99))
    period_ns = (unique[1][0] - unique[0][0])       # dt, from the stamps
    lat, on_time, within_dt, missing = [], 0, 0, 0
    run_now = longest_run = 0
    leading: int | None = None
    for k, (stamp, pub, _rx) in enumerate(unique):
        c = cmd.get(stamp)
        if c is None:
            missing += 1
            run_now += 1
            longest_run = max(longest_run, run_now)
            continue
        if leading is None:
            leading = k
        run_now = 0
        lat.append((c - pub) / 1e6)
        nxt = unique[k + 1][1] if k + 1 < n else None
        if nxt is None or c < nxt:
            on_time += 1
        if c - pub < period_ns:
            within_dt += 1
    out['missing_commands'] = missing
    # where they are: a start-up gap (before the first command) or spread over the run
    out['missing_before_first_command'] = n if leading is None else leading
    out['longest_missing_run'] = longest_run
    out['on_time_share'] = on_time / n
    # stricter, independent of a late plant: the command within one nominal dt
    out['within_dt_share'] = within_dt / n
    out['latency_ms'] = percentiles(lat)
    # the distribution, for the plot (bench/run_all.py): percentiles 0, 0.5, ..., 100
    if lat:
        import numpy as np
        out['latency_ms_quantiles'] = np.percentile(np.asarray(lat, dtype=float),
                                                    np.linspace(0.0, 100.0, 201)).tolist()
    # one way, plant -> recorder (publish -> recorder's receive): the middleware alone
    out['odom_to_recorder_ms'] = percentiles([(rx - pub) / 1e6 for _s, pub, rx in unique])
    return out


def process_table(run: LoopRun, t0_ns: int, t1_ns: int) -> dict[str, Any]:
    """CPU (cores) and RSS of each node process in the loop window [t0, t1]."""
    per = {name: run.sampler.window(name, t0_ns, t1_ns) for name in NODE_ORDER_START}
    cores = [p['cpu_cores'] for p in per.values()]
    rss = [p['rss_mib_max'] for p in per.values()]
    total = sum(cores) if all(c is not None for c in cores) else None
    machine = run.sampler.system_cores(t0_ns, t1_ns)
    return {'per_process': per, 'cpu_cores_total': total,
            'rss_mib_total': sum(rss) if all(r is not None for r in rss) else None,
            # what else ran meanwhile (tests, builds): the noise behind these numbers
            'machine_busy_cores': machine,
            # (clamped: /proc/stat and per-process accounting can disagree by a few ticks)
            'other_busy_cores': max(0.0, machine - total)
            if machine is not None and total is not None else None}
