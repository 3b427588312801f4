"""The samples of a DDS run whose controller commands at its own rate (control_rate):
its commands carry their own time, not an odometry stamp, so a sample is each odometry
message with the command in force at its stamp (the newest stamped at or before it)
and the estimate that followed that command, its desired state from the covering
reference window. The error of every sample is that of the vehicle at its stamp."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from auv_bag import bulk
from auv_bag.analysis import (
    EPOCH_STAMP_NS,
    RUN_TOPICS,
    BagReport,
    config_of,
    pair_estimates,
    select_run_topics,
)
from auv_bag.reader import BagError, BagReader
from auv_common.core.metrics import RunLog
from auv_common.ros import topics


def held_command_log(bag: Path, names: list[str], theta_true: list[float],
                     law_frame: str) -> RunLog:
    """RunLog of ``bag`` pairing each odometry sample with the command in force."""
    with BagReader(Path(bag)) as reader:
        metadata = reader.metadata()
        chosen = select_run_topics(reader.topics(), BagReport(), metadata)
        missing = [leaf for leaf in RUN_TOPICS if leaf not in chosen]
        if missing:
            raise BagError(f'{bag}: no {", ".join(missing)} topic')
        messages = reader.messages_by_topic(list(chosen.values()))
    odom = bulk.odometry_states(messages[chosen[topics.ODOM]].data)
    cmd = bulk.wrench_commands(messages[chosen[topics.CMD_WRENCH]].data)
    est = bulk.estimates(messages[chosen[topics.ALPHA_HAT]].data)
    windows = bulk.reference_windows(messages[chosen[topics.REFERENCE]].data)
    stamps, first = np.unique(odom.stamp_ns, return_index=True)
    order = np.argsort(cmd.stamp_ns, kind='stable')
    cmd_t = cmd.stamp_ns[order]
    k = np.searchsorted(cmd_t, stamps, side='right') - 1
    est_cmd = pair_estimates(cmd.stamp_ns,
                             messages[chosen[topics.CMD_WRENCH]].publish_time_ns[cmd.index],
                             messages[chosen[topics.ALPHA_HAT]].publish_time_ns[est.index])
    valid = np.nonzero(est_cmd >= 0)[0]
    est_order = valid[np.argsort(est_cmd[valid], kind='stable')]
    j = np.searchsorted(est_cmd[est_order], stamps, side='right') - 1
    cover = windows.covering(stamps)
    keep = (k >= 0) & (j >= 0) & (cover >= 0)
    if not np.any(keep):
        raise BagError(f'{bag}: no odometry sample after a command and its estimate')
    stamps, first, k, j, cover = stamps[keep], first[keep], k[keep], j[keep], cover[keep]
    eta_d, eta_d_dot, eta_d_ddot = windows.sample(stamps, cover)
    states = odom.values[first]
    attitude = None
    if config_of(metadata).get('plant') == 'body6':
        from auv_common.ros.messages import odometry_roll_pitch
        data = messages[chosen[topics.ODOM]].data
        attitude = np.array([odometry_roll_pitch(data[i]) for i in odom.index[first]])
    origin = int(stamps[0]) if stamps[0] >= EPOCH_STAMP_NS else 0
    return RunLog(t_ns=stamps - origin, eta=states[:, :4], eta_d=eta_d,
                  tau_body=cmd.values[order][k], theta_hat=est.values[est_order][j],
                  names=names, theta_true=theta_true, law_frame=law_frame,
                  eta_dot=states[:, 4:], eta_d_dot=eta_d_dot, eta_d_ddot=eta_d_ddot,
                  attitude=attitude)
