"""A simulation over DDS: the three nodes (and the recorder) as separate processes.

The plant waits for the controller and the recorder to subscribe before its first step,
and exits by itself at the end of the run; the others are then stopped with SIGINT. The
run's samples are read back from the bag, so the summary of a DDS run is, by
construction, what ``auv-bag analyze`` computes from the same bag.
"""
from __future__ import annotations

import json
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

from auv_common.core.metrics import RunLog
from auv_common.ros import topics
from auv_sim_plant.config import PLANT_PARAMETERS, true_plant
from auv_sim_plant.sampling import sampling_steps

from . import __version__
from .processes import (
    LOOP_PAIR,
    NodeProcess,
    parameters_yaml,
    ros_environment,
    start_node,
    start_reaper,
    wait_any_exit,
)
from .scenario import SimConfig, parameter_names, true_parameters


@dataclass
class DdsResult:
    status: str                  # 'done', 'failed:<node>', 'timeout', 'incomplete: <why>'
    exit_codes: dict[str, int] = field(default_factory=dict)
    log: RunLog | None = None
    bag_dir: Path | None = None
    wall_time_s: float = 0.0
    summary_s: float = 0.0       # reading the run back from the bag, after the nodes stopped
    logs: dict[str, str] = field(default_factory=dict)   # node -> tail of its log

    @property
    def ok(self) -> bool:
        return self.status == 'done' and all(c == 0 for c in self.exit_codes.values())


def incomplete_lockstep_bag(config: SimConfig, log: RunLog) -> str | None:
    """Why a lockstep run's bag lacks samples, or None. In lockstep every step's state
    is answered, so a bag with fewer answered samples than steps + 1 lost messages on
    the way to the recorder (possible with best-effort subscriptions): the run is
    reported incomplete rather than summarised from what is left."""
    if config.clock != 'lockstep' or not config.duration:
        return None          # real time: a late controller skips samples by design
    expected = len(published_sample_steps(config))
    if len(log.t_ns) != expected:
        return (f'{len(log.t_ns)} of {expected} samples (odometry with its command) in the '
                'bag')
    return None


def published_sample_steps(config: SimConfig) -> range:
    """The steps whose state a finite run's odometry publishes: every step, or every
    sample of ``odom_rate`` whose ``odom_delay`` has passed before the run ends."""
    every, delay = sampling_steps(config.odom_rate, config.odom_delay, config.dt)
    return range(0, round(config.duration / config.dt) - delay + 1, every)


def run_metadata(config: SimConfig, node_params: dict) -> dict[str, dict[str, str]]:
    """MCAP metadata records that make a bag self-describing for analysis."""
    plant = true_plant(PLANT_PARAMETERS.build_from(node_params['plant']))   # with mismatch
    return {
        'auv_run': {
            'scenario': config.scenario,
            'sim_config': json.dumps(config.as_dict()),
            'package_version': __version__,
            'alpha_hat_names': ','.join(parameter_names(config.law)),
            'alpha_true': json.dumps(dict(zip(parameter_names(config.law),
                                              true_parameters(config.law, plant)))),
        },
        'auv_node_parameters': {node: json.dumps(values) for node, values in node_params.items()},
    }


def _held_command_log(config: SimConfig, node_params: dict, bag: Path) -> RunLog:
    """A control-rate run's samples: each odometry sample with the command in force."""
    from auv_adaptive_control.controller_core import ControllerCore

    from .held_log import held_command_log
    plant = true_plant(PLANT_PARAMETERS.build_from(node_params['plant']))
    return held_command_log(bag, list(parameter_names(config.law)),
                            true_parameters(config.law, plant),
                            ControllerCore(config.cores()[2]).law_frame)


def _stop_all(procs: Mapping[str, NodeProcess], result: DdsResult) -> None:
    """Stop the nodes, the loop first, the recorder last (it closes the bag)."""
    order = [n for n in reversed(list(procs)) if n != 'recorder'] + ['recorder']
    for name in order:
        if name in procs:
            result.exit_codes[name] = procs[name].stop()
            result.logs[name] = procs[name].log_tail()


def default_timeout(config: SimConfig) -> float:
    steps = config.duration / config.dt
    if config.clock == 'realtime':
        return config.duration + 60.0
    return 60.0 + 0.02 * steps          # generous: lockstep runs at >= 1000 steps/s


def run_dds(config: SimConfig, bag_dir: Path | None, *, domain_id: int,
            discovery_range: str = 'LOCALHOST', namespace: str = 'auv',
            timeout: float | None = None, log_dir: Path | None = None,
            cpus: Mapping[str, frozenset[int]] | None = None,
            rt_priority: int | None = None, batch: bool = False,
            progress: Callable[[], None] | None = None) -> DdsResult:
    """Run ``config`` over DDS. ``bag_dir`` None records to a temporary bag (deleted
    after the summary is read). ``cpus``: node name -> CPUs to pin it to
    (processes.cpu_affinity); ``rt_priority``: SCHED_FIFO priority of plant and
    controller (processes.rt_priority; PermissionError if not permitted), ``batch``:
    SCHED_BATCH for them instead (processes.loop_batch);
    ``progress()`` is called while the run goes on.

    Whatever ends it (the run, an exception, a signal turned into one), the nodes are
    stopped before this returns or raises; the temporary directory goes with this
    process even if it is killed (processes.start_reaper), the nodes too (their
    parent-death signal)."""
    from auv_bag.analysis import run_log_from_bag

    node_params = config.node_parameters()
    work = Path(tempfile.mkdtemp(prefix='auv-sim-'))
    reaper = start_reaper(work)
    keep_bag = bag_dir is not None
    bag = Path(bag_dir) if keep_bag else work / 'bag'
    node_params['plant']['min_odom_subscribers'] = 2          # controller + recorder
    if config.clock == 'lockstep':      # a loop faster than its recording waits for it
        node_params['plant']['recorder_lag_limit'] = topics.RECORDER_LAG_LIMIT
    # commands are volatile: the first one waits until the recorder has matched them
    node_params['controller']['require_recorder'] = True
    # the recorder stays reliable whatever the loop requests: a sample the loop loses
    # is resent by the plant, one the recorder lost would be missing from the bag
    recorder_params = {'bag_dir': str(bag.resolve()),
                       'run_metadata': json.dumps(run_metadata(config, node_params))}
    params_file = work / 'params.yaml'
    nodes = ['recorder', 'controller', 'trajectory', 'plant']
    if config.thrusters != 'none' and config.clock == 'realtime':   # lockstep: the plant
        node_params['allocator'] = {'layout': config.thrusters}
        nodes.insert(0, 'allocator')
    params_file.write_text(parameters_yaml({**node_params, 'recorder': recorder_params}))
    env = ros_environment(domain_id, discovery_range)
    logs = log_dir or work / 'logs'
    sim_time = ('-p', 'use_sim_time:=true')
    t0 = time.monotonic()
    procs: dict[str, NodeProcess] = {}
    result = DdsResult(status='timeout')
    try:
        cpus = cpus or {}
        for name in nodes:
            procs[name] = start_node(name, params_file, env, logs, namespace,
                                     () if name == 'plant' else sim_time, cpus.get(name),
                                     rt_priority if name in LOOP_PAIR else None,
                                     batch and name in LOOP_PAIR)
        result.status = wait_any_exit(list(procs.values()), procs['plant'],
                                      timeout if timeout is not None else default_timeout(config),
                                      on_poll=progress)
        time.sleep(1.0)      # let the last command and estimate reach the recorder
    except BaseException:
        _stop_all(procs, result)                    # a signal or an error: then leave
        shutil.rmtree(work, ignore_errors=True)
        reaper.release()
        raise
    _stop_all(procs, result)
    result.wall_time_s = time.monotonic() - t0
    try:
        if result.status == 'done' and (bag / 'metadata.yaml').exists():
            t_read = time.monotonic()
            result.log = (run_log_from_bag(bag) if not config.cores()[2].control_rate
                          else _held_command_log(config, node_params, bag))
            result.summary_s = time.monotonic() - t_read
            gap = incomplete_lockstep_bag(config, result.log)
            if gap:
                result.status = f'incomplete: {gap}'
    finally:
        if keep_bag:
            result.bag_dir = bag
        shutil.rmtree(work, ignore_errors=True)
        reaper.release()
    return result
