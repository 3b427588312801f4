"""Starting and stopping the project's node processes, for auv-sim, tests and benchmarks.

Every process gets ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (LOCALHOST unless told otherwise),
the chosen ``ROS_DOMAIN_ID`` and the project's Fast DDS profile (dds_profile.py); each
is ended by its pid (SIGINT, then SIGKILL after a grace period), never by name. On
Linux a node dies with the thread that started it (parent-death signal), and
:func:`start_reaper` removes a directory once its owner is gone, however it ended.
"""
from __future__ import annotations

import ctypes
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from auv_common.ros.dds_profile import with_profile

NODE_MODULES = {
    'trajectory': 'auv_trajectory.trajectory_node',
    'plant': 'auv_sim_plant.plant_node',
    'controller': 'auv_adaptive_control.controller_node',
    'recorder': 'auv_bag.recorder_node',
    'allocator': 'auv_adaptive_control.allocator_node',
}


DISCOVERY_ENV = 'ROS_AUTOMATIC_DISCOVERY_RANGE'


def local_environment(env: Mapping[str, str]) -> dict[str, str]:
    """``env`` with the project's Fast DDS profile and discovery on this host
    (LOCALHOST), each unless ``env`` sets it already: the environment of a process a user
    starts (the vehicle's nodes, auv-ctl), who may ask for another discovery range (a
    driver on another computer needs SUBNET)."""
    out = with_profile(env)
    out.setdefault(DISCOVERY_ENV, 'LOCALHOST')
    return out


def ros_environment(domain_id: int, discovery_range: str = 'LOCALHOST') -> dict[str, str]:
    """This process's environment for a node: domain, discovery range, the project's
    Fast DDS profile (unless one is set: dds_profile.py), the venv's ament index."""
    env = with_profile(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def parameters_yaml(node_params: Mapping[str, Mapping[str, Any]]) -> str:
    """A ROS 2 parameters file, one ``/**/<node>`` section per node (any namespace).

    JSON is valid YAML and keeps floats as floats (700.0, not 700), which ROS needs to
    type a double parameter.
    """
    doc = {f'/**/{node}': {'ros__parameters': dict(values)}
           for node, values in node_params.items()}
    return json.dumps(doc, indent=1)


@dataclass
class NodeProcess:
    name: str
    popen: subprocess.Popen
    log_path: Path
    _log: Any = field(repr=False, default=None)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> int | None:
        return self.popen.poll()

    def stop(self, grace: float = 15.0) -> int:
        """SIGINT, wait up to ``grace`` s, then SIGKILL. Returns the exit code."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(grace)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        if self._log is not None:
            self._log.close()
            self._log = None
        return self.popen.returncode

    def log_tail(self, lines: int = 20) -> str:
        try:
            return ''.join(self.log_path.read_text(errors='replace').splitlines(True)[-lines:])
        except OSError:
            return ''


# Run before the node's module (python -c, then exec): the parent-death signal survives
# exec (also the ROS wheels' re-exec of the interpreter at start-up, same pid) and is set
# in the child itself, without preexec_fn (unsafe in a parent with threads). If the
# parent died before prctl, getppid() is no longer it: exit at once.
PR_SET_PDEATHSIG = 1
_PARENT_DEATH_LAUNCHER = (
    'import ctypes, os, signal, sys\n'
    f'ctypes.CDLL(None, use_errno=True).prctl({PR_SET_PDEATHSIG}, signal.SIGKILL, 0, 0, 0)\n'
    'os.getppid() == int(sys.argv[1]) or os._exit(1)\n'
    'os.execv(sys.executable, [sys.executable, *sys.argv[2:]])\n')


def parent_death_supported() -> bool:
    """True where a child can ask to be killed when its parent dies (Linux prctl)."""
    if not sys.platform.startswith('linux'):
        return False
    try:
        return hasattr(ctypes.CDLL(None), 'prctl')
    except OSError:
        return False


def node_command(module: str, ros_args: list[str]) -> list[str]:
    """``python -m module --ros-args ...``, behind the parent-death launcher on Linux:
    SIGKILL reaches the node when the thread that started it ends (auv-sim's main
    thread: when auv-sim dies, also by SIGKILL). Start nodes from a thread that lives as
    long as they should."""
    cmd = ['-m', module, '--ros-args', *ros_args]
    if not parent_death_supported():
        return [sys.executable, *cmd]
    return [sys.executable, '-c', _PARENT_DEATH_LAUNCHER, str(os.getpid()), *cmd]


def start_process(name: str, cmd: list[str], env: Mapping[str, str],
                  log_dir: Path) -> NodeProcess:
    """Start ``cmd`` with its output (stdout and stderr) in ``log_dir/<name>.log``."""
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f'{name}.log'
    log = open(log_path, 'w')
    popen = subprocess.Popen(cmd, env=dict(env), stdout=log, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL)
    return NodeProcess(name=name, popen=popen, log_path=log_path, _log=log)


def start_node(name: str, params_file: Path, env: Mapping[str, str], log_dir: Path,
               namespace: str = 'auv', extra_ros_args: tuple[str, ...] = (),
               cpus: frozenset[int] | None = None,
               rt_priority: int | None = None, batch: bool = False) -> NodeProcess:
    """Start one node as ``python -m <module>`` (the interpreter of this process), on
    ``cpus`` if given, with SCHED_FIFO at ``rt_priority`` if given, else SCHED_BATCH if
    ``batch`` (all set at once, while the interpreter is still starting: the threads
    rclpy and Fast DDS start later inherit them; no preexec_fn, which is unsafe when the
    caller has threads, as the benchmarks' samplers do). PermissionError (the process
    stopped) if the real-time priority is not permitted; a batch policy the platform
    refuses leaves normal scheduling (it only saves time)."""
    cmd = node_command(NODE_MODULES[name], ['-r', f'__ns:=/{namespace.strip("/")}',
                                            '--params-file', str(params_file),
                                            *extra_ros_args])
    process = start_process(name, cmd, env, log_dir)
    popen = process.popen
    if cpus is not None:
        _each_thread(popen.pid, lambda tid: os.sched_setaffinity(tid, cpus))
    if rt_priority is not None:
        try:
            _each_thread(popen.pid, lambda tid: os.sched_setscheduler(
                tid, os.SCHED_FIFO, os.sched_param(rt_priority)))
        except PermissionError:
            process.stop(grace=2.0)
            raise PermissionError(f'{name}: SCHED_FIFO priority {rt_priority} '
                                  f'{REALTIME_NOT_PERMITTED}') from None
    elif batch and hasattr(os, 'SCHED_BATCH'):
        try:
            _each_thread(popen.pid, lambda tid: os.sched_setscheduler(
                tid, os.SCHED_BATCH, os.sched_param(0)))
        except OSError:
            pass
    return process


# The reaper: a small process detached by setsid (a Ctrl-C on the terminal does not reach
# it) that holds the read end of a pipe whose write end only its owner has. When the
# owner ends, however (SIGKILL included), the pipe reports end of file; the reaper gives
# the owner's nodes a moment to go (they die by their parent-death signal) and removes
# the directory. An owner that cleans up itself closes the pipe after it: nothing left.
_REAPER = (
    'import os, shutil, signal, sys, time\n'
    'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
    'signal.signal(signal.SIGTERM, signal.SIG_IGN)\n'
    'while sys.stdin.buffer.read(4096):\n'
    '    pass\n'
    'for _ in range(50):\n'
    '    shutil.rmtree(sys.argv[1], ignore_errors=True)\n'
    '    if not os.path.exists(sys.argv[1]):\n'
    '        break\n'
    '    time.sleep(0.1)\n')


@dataclass
class Reaper:
    """Removes ``path`` when this process ends (see :func:`start_reaper`)."""

    path: Path
    popen: subprocess.Popen

    def release(self) -> None:
        """This process is done with the directory (removed it or keeps it on purpose):
        the reaper ends; it removes what is left."""
        if self.popen.stdin is not None and not self.popen.stdin.closed:
            self.popen.stdin.close()
        try:
            self.popen.wait(10.0)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()


def start_reaper(path: Path) -> Reaper:
    """A process that removes ``path`` once this process has ended or released it."""
    popen = subprocess.Popen([sys.executable, '-c', _REAPER, str(path)], stdin=subprocess.PIPE,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True, close_fds=True)
    return Reaper(Path(path), popen)


def _each_thread(pid: int, apply) -> None:
    """``apply(tid)`` for every thread the process has now (normally just its main
    thread)."""
    try:
        tids = [int(t) for t in os.listdir(f'/proc/{pid}/task')]
    except OSError:
        tids = [pid]
    for tid in tids:
        try:
            apply(tid)
        except ProcessLookupError:      # a thread that ended meanwhile
            pass


# Real-time scheduling of the loop (Linux), as ros2_control gives its control thread. In
# real time the plant's timer and the controller's answer compete with the recorder,
# the trajectory node and Fast DDS's threads; under SCHED_FIFO the loop pair preempts
# them the moment a message or a timer wakes it. Measured here at 1 kHz (bench/
# realtime_loop.py --rt-priority, alternating): 80-89 % of cycles on time without,
# 97 % with. In lockstep the pair keeps its CPU busy all the time, where FIFO would
# run into the kernel's real-time throttling (95 % of each second): 'auto' leaves it off.
RT_PRIORITY_MODES = ('auto', 'off')
RT_PRIORITY_DEFAULT = 40        # below the kernel's interrupt threads (FIFO 50)
REALTIME_NOT_PERMITTED = ('is not permitted: it needs root, CAP_SYS_NICE or an rtprio '
                          'limit at least as high (ulimit -r; /etc/security/limits.conf)')


# Batch scheduling of the loop pair in lockstep (Linux): under --rt-priority auto the pair
# runs SCHED_BATCH there. Plant and controller hand over on one CPU: the odometry the
# plant publishes wakes the controller's threads, the command wakes the plant's. A woken
# normal thread preempts the one that woke it in the middle of its publish (the sample
# still to go to the recorder, the return to Python), and the CPU switches back and forth
# within a step; a woken SCHED_BATCH thread never preempts, so each side finishes its turn
# and blocks before the other runs. bench/lockstep.py --rt-priority auto|off measures it.
# Not in real time: there the controller's wake-up should preempt whatever runs.
def loop_batch(spec: str, clock: str) -> bool:
    """True if the loop pair runs SCHED_BATCH under ``--rt-priority spec`` (auto, in
    lockstep, where the platform has the policy)."""
    return spec == 'auto' and clock == 'lockstep' and hasattr(os, 'SCHED_BATCH')


def rt_priority(spec: str, clock: str = 'realtime') -> int | None:
    """SCHED_FIFO priority of the loop pair (plant, controller) from ``spec``: 'off'
    (None: normal scheduling), 'auto' (RT_PRIORITY_DEFAULT in real time, None in
    lockstep) or an integer 1-99. ValueError with the reason for anything else, or on a
    platform without SCHED_FIFO."""
    if spec == 'off' or (spec == 'auto' and clock != 'realtime'):
        return None
    if not hasattr(os, 'SCHED_FIFO'):
        if spec == 'auto':
            return None
        raise ValueError('real-time scheduling (SCHED_FIFO) is not available on this '
                         'platform')
    if spec == 'auto':
        return RT_PRIORITY_DEFAULT
    try:
        priority = int(spec)
    except ValueError:
        raise ValueError(f'expected {", ".join(RT_PRIORITY_MODES)} or a priority 1-99, '
                         f'got {spec!r}') from None
    low, high = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if not low <= priority <= high:
        raise ValueError(f'SCHED_FIFO priority must be {low}-{high}, got {priority}')
    return priority


def permitted_rt_priority(spec: str, clock: str = 'realtime') -> tuple[int | None, str | None]:
    """(the SCHED_FIFO priority to use or None, why none although one was asked for):
    :func:`rt_priority` of ``spec``, then :func:`realtime_refusal` of it. ValueError as
    rt_priority. auv-sim and the benchmarks decide it this way."""
    priority = rt_priority(spec, clock)
    refusal = None if priority is None else realtime_refusal(priority)
    return (None, refusal) if refusal else (priority, None)


def realtime_refusal(priority: int) -> str | None:
    """Why this process may not give SCHED_FIFO ``priority`` to its children, or None.
    Tried on a short-lived thread of its own (the only sure test: capabilities, rtprio
    limits and cgroups all decide), which ends with the answer."""
    outcome: list[str | None] = []

    def attempt() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            outcome.append(None)
        except OSError as exc:
            outcome.append(f'SCHED_FIFO priority {priority} {REALTIME_NOT_PERMITTED} '
                           f'({exc.strerror})')

    thread = threading.Thread(target=attempt, name='rt-priority-probe')
    thread.start()
    thread.join()
    return outcome[0] if outcome else 'the probe thread did not report'


# CPU placement of the node processes (Linux). In lockstep the plant and the controller
# take turns: one step is plant -> controller -> plant, never both at once. On one CPU
# they hand over without migrating, and the recorder and trajectory (woken by every
# message) no longer preempt them: 'pair'. In real time the plant's timer does not wait
# for the controller, and four full benchmark suites did not show the pair ahead at 1 kHz
# (two ahead, two behind): 'auto' pins the pair in lockstep only. bench/lockstep.py and
# bench/realtime_loop.py measure both placements (README, Performance).
CPU_AFFINITY_MODES = ('off', 'auto', 'pair')
LOOP_PAIR = ('plant', 'controller')


def available_cpus() -> frozenset[int]:
    if not hasattr(os, 'sched_getaffinity'):
        return frozenset()
    return frozenset(os.sched_getaffinity(0))


def cpu_affinity(spec: str, cpus: frozenset[int] | None = None,
                 clock: str = 'lockstep') -> dict[str, frozenset[int]]:
    """Node name -> CPUs from ``spec``: 'off' (no pinning), 'pair' (with 2 or more CPUs:
    plant and controller on the lowest, trajectory and recorder on the others; nothing
    with fewer), 'auto' ('pair' if ``clock`` is lockstep, else 'off'), or explicit
    'node=cpu[+cpu...],...' (nodes not named are not pinned). ValueError with the reason
    for an unknown node, a CPU this process may not use, or a platform without CPU
    affinity."""
    cpus = available_cpus() if cpus is None else cpus
    if spec == 'auto':
        spec = 'pair' if clock == 'lockstep' else 'off'
    if spec == 'off':
        return {}
    if spec == 'pair':
        if len(cpus) < 2:
            return {}
        first = min(cpus)
        rest = cpus - {first}
        return {name: frozenset({first}) if name in LOOP_PAIR else rest
                for name in NODE_MODULES}
    if not cpus:
        raise ValueError('CPU affinity is not available on this platform')
    out: dict[str, frozenset[int]] = {}
    for item in spec.split(','):
        name, sep, values = item.partition('=')
        name = name.strip()
        if not sep or name not in NODE_MODULES:
            raise ValueError(f'cpu affinity item {item!r}: expected '
                             f'{", ".join(CPU_AFFINITY_MODES)} or node=cpu[+cpu...],... with '
                             f'node one of {", ".join(NODE_MODULES)}')
        try:
            chosen = frozenset(int(v) for v in values.split('+'))
        except ValueError:
            raise ValueError(f'cpu affinity item {item!r}: CPUs must be integers') from None
        if not chosen <= cpus:
            raise ValueError(f'cpu affinity item {item!r}: CPU(s) '
                             f'{sorted(chosen - cpus)} not available (have {sorted(cpus)})')
        out[name] = chosen
    return out


def wait_any_exit(processes: list[NodeProcess], watch: NodeProcess, timeout: float,
                  poll: float = 0.05, on_poll: Callable[[], None] | None = None) -> str:
    """Wait until ``watch`` exits ('done'), another process exits first ('failed:<name>'),
    or ``timeout`` wall seconds pass ('timeout'); ``on_poll()`` every ``poll`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if on_poll is not None:
            on_poll()
        if watch.poll() is not None:
            return 'done'
        for p in processes:
            if p is not watch and p.poll() is not None:
                return f'failed:{p.name}'
        time.sleep(poll)
    return 'timeout'
