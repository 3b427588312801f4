"""Shared pieces of the benchmark suite: paths, environment, machine facts, statistics,
/proc sampling of node processes, JSON output.

Every DDS process of the suite runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a
``ROS_DOMAIN_ID`` in 100-109 or 120-129 (the ranges reserved for benchmarks; tests use
others).
"""
from __future__ import annotations

import json
import math
import os
import platform
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

from auv_common.ros.ros_domain import BENCHMARK_DOMAINS

BENCH = Path(__file__).resolve().parent
REPO = BENCH.parent
RESULTS = BENCH / 'results'
PACKAGE_DIRS = [REPO / 'auv_common', REPO / 'auv_adaptive_control', REPO / 'auv_sim_plant',
                REPO / 'auv_trajectory', REPO / 'auv_bag', REPO / 'auv_bringup']
DOMAIN_IDS = BENCHMARK_DOMAINS

# Domain of each DDS part, so that a process left over by one part can never talk to the
# next one (each part also stops its processes before it returns).
DOMAIN = {'realtime': 100, 'lockstep': 105, 'case1': 106, 'pingpong': 107,
          'pingpong_events': 108, 'realtime_events': 101, 'realtime_best_effort': 102,
          'realtime_pair': 103, 'lockstep_unpinned': 104, 'lockstep_floor': 120,
          'lockstep_reliable': 121, 'case1_reliable': 122, 'realtime_normal': 123,
          'bag_analysis': 124, 'node_costs': 125}
# bench_recorder.py: 109


def setup_paths() -> None:
    """Use the working tree's packages (in this process and in every child)."""
    dirs = [str(d) for d in PACKAGE_DIRS]
    for d in reversed(dirs):
        if d not in sys.path:
            sys.path.insert(0, d)
    old = [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p and p not in dirs]
    os.environ['PYTHONPATH'] = os.pathsep.join(dirs + old)
    venv = Path(sys.prefix)
    os.environ.setdefault('AMENT_PREFIX_PATH', str(venv))
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['PYTHONUNBUFFERED'] = '1'


def check_domain(domain_id: int) -> int:
    if domain_id not in DOMAIN_IDS:
        raise ValueError(f'benchmark ROS_DOMAIN_ID must be in 100-109 or 120-129, '
                         f'got {domain_id}')
    return domain_id


def dds_env(domain_id: int) -> dict[str, str]:
    """The environment of a benchmark's own DDS processes (the ping-pongs): Fast DDS as
    configured by the caller's environment (the node processes also get the project's
    profile, auv_bringup.processes.ros_environment; its heartbeat period does not enter
    a ping-pong's round trip)."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(check_domain(domain_id))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    return env


# --- machine -------------------------------------------------------------------------------
def _cpu_model() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or 'unknown'


def _dist_version(*names: str) -> str | None:
    from importlib import metadata
    for name in names:
        try:
            return f'{metadata.version(name)} ({name})'
        except metadata.PackageNotFoundError:
            continue
    return None


def loadavg() -> list[float]:
    try:
        return [float(v) for v in Path('/proc/loadavg').read_text().split()[:3]]
    except OSError:
        return []


def _axis(e: float, v: float, lam: float, k: float) -> tuple[float, float]:
    s = v + lam * e
    return s, -k * s


def python_reference_s(calls: int = 1_000_000, repeats: int = 5) -> float:
    """Seconds for ``calls`` calls of a small float function, best of ``repeats``: how fast
    this machine runs the per-step Python the offline loop is made of, so that results
    of different machines can be read side by side."""
    best = float('inf')
    for _ in range(repeats):
        t = time.perf_counter()
        acc = 0.0
        for i in range(calls):
            acc += _axis(1e-3 * (i & 7), 0.5, 2.0, 3.0)[1]
        best = min(best, time.perf_counter() - t)
    return best


def machine_info() -> dict[str, Any]:
    mem_kb = None
    try:
        for line in Path('/proc/meminfo').read_text().splitlines():
            if line.startswith('MemTotal:'):
                mem_kb = int(line.split()[1])
    except OSError:
        pass
    return {
        'nproc': os.cpu_count(),
        'cpu_model': _cpu_model(),
        'mem_total_mib': round(mem_kb / 1024) if mem_kb else None,
        'kernel': platform.release(),
        'python': platform.python_version(),
        'rclpy': _dist_version('ros-jazzy-rclpy', 'ros-rclpy', 'rclpy'),
        'numpy': _dist_version('numpy'),
        'rmw': os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)'),
        'loadavg_at_start': loadavg(),
        'python_reference_s': python_reference_s(),
    }


# --- statistics ------------------------------------------------------------------------------
def percentiles(values: Sequence[float],
                qs: Iterable[float] = (50, 90, 99)) -> dict[str, float | None]:
    import numpy as np
    if len(values) == 0:
        return {f'p{q:g}': None for q in qs} | {'max': None, 'mean': None, 'n': 0}
    a = np.asarray(values, dtype=float)
    out: dict[str, float | None] = {f'p{q:g}': float(np.percentile(a, q)) for q in qs}
    out['mean'] = float(a.mean())
    out['max'] = float(a.max())
    out['n'] = int(a.size)
    return out


# --- /proc sampling ------------------------------------------------------------------------------
CLK_TCK = os.sysconf('SC_CLK_TCK')
PAGE_KB = os.sysconf('SC_PAGE_SIZE') // 1024


def proc_cpu_s(pid: int) -> float | None:
    """User + system CPU seconds of ``pid`` (all its threads), None if it is gone."""
    try:
        text = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return None
    fields = text[text.rfind(')') + 2:].split()     # after "pid (comm) "
    return (int(fields[11]) + int(fields[12])) / CLK_TCK   # utime, stime (fields 14, 15)


def proc_rss_mib(pid: int) -> float | None:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return None


def system_busy_s() -> float | None:
    """CPU seconds all cores spent not idle since boot (/proc/stat), for the load of
    everything else running on the machine."""
    try:
        with open('/proc/stat') as f:
            v = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = v[3] + (v[4] if len(v) > 4 else 0)
    return (sum(v[:8]) - idle) / CLK_TCK


@dataclass
class Sample:
    wall_ns: int            # time.time_ns(): the clock of DDS source timestamps
    cpu_s: float
    rss_mib: float


@dataclass
class ProcSampler:
    """Samples CPU time and RSS of named pids every ``period`` s on a helper thread."""

    pids: dict[str, int] = field(default_factory=dict)
    period: float = 0.1
    samples: dict[str, list[Sample]] = field(default_factory=dict)
    system: list[tuple[int, float]] = field(default_factory=list)   # (wall ns, busy s)

    def __post_init__(self) -> None:
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name='proc-sampler', daemon=True)

    def add(self, name: str, pid: int) -> None:
        with self._lock:
            self.pids[name] = pid
            self.samples.setdefault(name, [])

    def start(self) -> ProcSampler:
        self._thread.start()
        return self

    @property
    def native_id(self) -> int | None:
        """The sampler thread's id (for its CPU placement), once started."""
        return self._thread.native_id

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def sample_once(self) -> None:
        now = time.time_ns()
        busy = system_busy_s()
        if busy is not None:
            self.system.append((now, busy))
        with self._lock:
            items = list(self.pids.items())
        for name, pid in items:
            cpu, rss = proc_cpu_s(pid), proc_rss_mib(pid)
            if cpu is not None and rss is not None:
                self.samples[name].append(Sample(now, cpu, rss))

    def _run(self) -> None:
        while not self._stop.is_set():
            self.sample_once()
            self._stop.wait(self.period)

    def window(self, name: str, t0_ns: int, t1_ns: int) -> dict[str, Any]:
        """CPU share (cores) and RSS of ``name`` between two wall times, from the samples
        inside the window; and the whole life of the process for reference."""
        s = self.samples.get(name, [])
        inside = [x for x in s if t0_ns <= x.wall_ns <= t1_ns]
        out: dict[str, Any] = {'cpu_cores': None, 'rss_mib_max': None, 'rss_mib_median': None,
                               'cpu_s_total': s[-1].cpu_s if s else None, 'samples': len(inside)}
        if len(inside) >= 2:
            a, b = inside[0], inside[-1]
            span = (b.wall_ns - a.wall_ns) / 1e9
            if span > 0:
                out['cpu_cores'] = (b.cpu_s - a.cpu_s) / span
            rss = sorted(x.rss_mib for x in inside)
            out['rss_mib_max'] = rss[-1]
            out['rss_mib_median'] = rss[len(rss) // 2]
        elif s:
            out['rss_mib_max'] = max(x.rss_mib for x in s)
        return out

    def system_cores(self, t0_ns: int, t1_ns: int) -> float | None:
        """Cores busy on the whole machine between two wall times (all processes)."""
        inside = [x for x in self.system if t0_ns <= x[0] <= t1_ns]
        if len(inside) < 2 or inside[-1][0] <= inside[0][0]:
            return None
        return (inside[-1][1] - inside[0][1]) / ((inside[-1][0] - inside[0][0]) / 1e9)


# --- processes -----------------------------------------------------------------------------------
def spin_until(ex, until, deadline: float) -> None:
    """spin_once in a loop until ``until()`` or the monotonic ``deadline`` (rclpy 7.1.6's
    EventsExecutor.spin() neither returns on SIGINT nor notices a future here)."""
    import rclpy
    while rclpy.ok() and not until() and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.1)


def end_ping(node, peer: subprocess.Popen, result: dict, json_path: Path) -> None:
    """The ping side of a ping-pong stops: its node and context, then its pong peer by
    pid (the exit code into ``result``), then ``result`` is written."""
    import rclpy
    node.destroy_node()
    rclpy.try_shutdown()
    result['pong_exit'] = stop_pid(peer, grace=5.0)
    write_json(json_path, result)


def stop_pid(popen: subprocess.Popen, grace: float = 10.0) -> int | None:
    """SIGINT, then SIGKILL after ``grace`` s: by pid, never by name."""
    if popen.poll() is None:
        try:
            popen.send_signal(signal.SIGINT)
            popen.wait(grace)
        except subprocess.TimeoutExpired:
            popen.kill()
            popen.wait(5.0)
    return popen.returncode


def run_json_script(args: list[str], out: Path, timeout: float, log: Path | None = None,
                    env: dict[str, str] | None = None) -> dict[str, Any]:
    """Run ``python bench/<script> ... --json out`` with a hard timeout; its JSON, or an
    error record. The child's own children are ended by the child (by pid)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        out.unlink()
    cmd = [sys.executable, *args]
    t0 = time.monotonic()
    logf = open(log, 'w') if log else subprocess.DEVNULL
    try:
        p = subprocess.Popen(cmd, env=env or dict(os.environ), stdout=logf,
                             stderr=subprocess.STDOUT if log else subprocess.DEVNULL,
                             stdin=subprocess.DEVNULL, cwd=REPO)
        try:
            rc = p.wait(timeout)
        except subprocess.TimeoutExpired:
            stop_pid(p, grace=20.0)
            return {'error': f'timeout after {timeout:.0f} s: {" ".join(args)}',
                    'wall_s': time.monotonic() - t0}
    finally:
        if log:
            logf.close()
    if rc != 0 and not out.exists():
        tail = log.read_text(errors='replace')[-2000:] if log and log.exists() else ''
        return {'error': f'exit status {rc}: {" ".join(args)}', 'log_tail': tail,
                'wall_s': time.monotonic() - t0}
    try:
        doc = json.loads(out.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        return {'error': f'no JSON from {" ".join(args)}: {exc}', 'wall_s': time.monotonic() - t0}
    if rc != 0:
        doc.setdefault('error', f'exit status {rc}')
    return doc


def _clean(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if hasattr(o, 'item') and callable(o.item):     # numpy scalar
        return _clean(o.item())
    return o


def write_json(path: Path, doc: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + '.tmp')
    tmp.write_text(json.dumps(_clean(doc), indent=1) + '\n')
    tmp.replace(path)


def table_command(description: str, make, doc: str, marker: str, argv=None) -> int:
    """The command of a docs table: ``make(duration, jobs)`` gives (markdown, rows); the
    table is printed and, unless --no-write, published with :func:`publish_table`."""
    import argparse
    p = argparse.ArgumentParser(description=description.splitlines()[0])
    p.add_argument('--duration', type=float, default=700.0, help='simulated s of each run')
    p.add_argument('--jobs', type=int, default=2, help='runs at a time')
    p.add_argument('--no-write', action='store_true', help='print only')
    args = p.parse_args(argv)
    text, rows = make(args.duration, args.jobs)
    print(text)
    if not args.no_write:
        publish_table(doc, marker, text, {'duration_s': args.duration, 'rows': rows})
    return 0


def publish_table(doc: str, marker: str, text: str, data: dict[str, Any]) -> None:
    """docs/<doc>.json gets ``data``; ``text`` replaces what stands between
    ``<!-- <marker>:begin -->`` and ``<!-- <marker>:end -->`` in docs/<doc>.md."""
    (REPO / 'docs' / f'{doc}.json').write_text(json.dumps(data, indent=1) + '\n')
    write_between_markers(REPO / 'docs' / f'{doc}.md', marker, text)


def write_between_markers(path: Path, marker: str, text: str) -> None:
    """``text`` replaces what stands between ``<!-- <marker>:begin -->`` and
    ``<!-- <marker>:end -->`` in ``path`` (SystemExit, the page untouched, without them)."""
    begin, end = f'<!-- {marker}:begin -->', f'<!-- {marker}:end -->'
    page = path.read_text()
    head, found, rest = page.partition(begin)
    if not found or end not in rest:
        raise SystemExit(f'error: {path} has no {begin} ... {end} block')
    _, tail = rest.split(end, 1)
    path.write_text(f'{head}{begin}\n{text}\n{end}{tail}')
