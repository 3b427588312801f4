"""A bag of an offline run, laid out as the recorder writes a DDS run's bag.

The loop's topics carry the run's numbers serialised the way the nodes serialise them
(messages.py): odometry, the command answering it, the estimate after it, reference
windows ahead of the vehicle and ``/clock``. The run metadata is the DDS run's
(dds_run.run_metadata). Analysing such a bag gives the offline run's summary; the
benchmarks use it for a long bag without a long DDS run.
"""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from auv_bag import BagWriter, qos_profile_map
from auv_bag.roles import CONTROLLER_KEY, ROLES, ROLES_RECORD
from auv_common.core.frames import ARRAY_MATH, BODY_FRAME, WORLD_FRAME, rotate_to_body
from auv_common.core.metrics import RunLog
from auv_common.core.reference import ReferenceSample
from auv_common.ros import qos, topics
from auv_common.ros.cdr import CDR_LE
from auv_common.ros.messages import alpha_hat_bytes, odometry_bytes, reference_bytes, wrench_bytes

from .dds_run import run_metadata
from .scenario import SimConfig

WINDOW_POINTS = 50              # reference samples per window, as the trajectory node sends
# log-time offsets after a sample's stamp: the order in which the recorder receives them
_OFFSETS_NS = {'clock': 0, 'odom': 1_000, 'cmd': 2_000, 'alpha': 3_000}


def write_offline_bag(config: SimConfig, log: RunLog, bag_dir: Path,
                      namespace: str = topics.DEFAULT_NAMESPACE, every: int = 1) -> Path:
    """Write ``log`` (an offline run of ``config`` with its rates: run_offline's) as a
    bag in ``bag_dir`` (a new directory); returns it. ``every``: odometry, command and
    estimate of every ``every``-th sample only (a run whose odometry came at a sensor's
    rate, without delay, recorded as a vehicle records it: each sample with the command
    that answered it)."""
    if every < 1:
        raise ValueError(f'every must be >= 1, got {every}')
    if log.eta_dot is None or log.eta_d_dot is None or log.eta_d_ddot is None:
        raise ValueError('the run log lacks the rates a bag carries (use run_offline)')
    names = list(log.names)
    label = ','.join(names)
    nu = np.stack(rotate_to_body(log.eta[:, 3], log.eta_dot.T, ARRAY_MATH), axis=1)
    refs = [ReferenceSample(*v) for v in zip(log.eta_d, log.eta_d_dot, log.eta_d_ddot)]
    dt_ns = int(log.t_ns[1] - log.t_ns[0]) if len(log.t_ns) > 1 else 1
    step = WINDOW_POINTS // 2           # a new window when half of the last one is used
    profile = [qos_profile_map(qos.LOOP)]
    with BagWriter(bag_dir) as w:
        cid = {leaf: w.add_topic(topics.resolve(leaf, namespace), topics.TYPES[leaf], profile)
               for leaf in (topics.ODOM, topics.CMD_WRENCH, topics.ALPHA_HAT,
                            topics.REFERENCE)}
        clock = w.add_topic(topics.CLOCK, topics.TYPES[topics.CLOCK], profile)
        for name, record in run_metadata(config, config.node_parameters()).items():
            w.add_run_metadata(name, record)
        # which topic plays which part, as the recorder writes it from the graph
        w.add_run_metadata(ROLES_RECORD, {
            CONTROLLER_KEY: topics.resolve('controller', namespace),
            **{role: topics.resolve(spec.default, namespace) for role, spec in ROLES.items()}})
        for k, t in enumerate(log.t_ns.tolist()):
            if k % step == 0:
                w.write(cid[topics.REFERENCE], reference_bytes(
                    t, dt_ns, refs[k:k + WINDOW_POINTS], WORLD_FRAME), t, t)
            w.write(clock, _clock_bytes(t), t + _OFFSETS_NS['clock'], t)
            if k % every:
                continue
            w.write(cid[topics.ODOM], odometry_bytes(t, log.eta[k], nu[k], WORLD_FRAME,
                                                     BODY_FRAME),
                    t + _OFFSETS_NS['odom'], t + _OFFSETS_NS['odom'])
            w.write(cid[topics.CMD_WRENCH], wrench_bytes(t, log.tau_body[k], BODY_FRAME),
                    t + _OFFSETS_NS['cmd'], t + _OFFSETS_NS['cmd'])
            w.write(cid[topics.ALPHA_HAT], alpha_hat_bytes(label, log.theta_hat[k]),
                    t + _OFFSETS_NS['alpha'], t + _OFFSETS_NS['alpha'])
    return Path(bag_dir)


def _clock_bytes(t_ns: int) -> bytes:
    """A serialised rosgraph_msgs/Clock (one builtin_interfaces/Time)."""
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return CDR_LE + b'\x00\x00' + struct.pack('<iI', sec, nsec)
