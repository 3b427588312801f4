"""A RunLog rebuilt from recorded topics alone: what ``auv-bag analyze`` and the DDS run
summarise. Needs nothing but the bag: parameter names come from the ``alpha_hat``
layout, true parameters and the law's frame from the bag's run metadata.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from .. import topics
from ..messages import alpha_hat_names, odometry_state, reference_window, wrench_vector
from ..metrics import RunLog
from ..reference import ReferenceWindow


def _leaf(topic: str) -> str:
    """The project-relative name of a recorded topic: '/auv/reference/pose' -> 'reference/pose'."""
    for name in (topics.REFERENCE_POSE, topics.ODOM, topics.CMD_WRENCH, topics.REFERENCE,
                 topics.ALPHA_HAT):
        if topic == name or topic.endswith('/' + name):
            return name
    return topic


def run_log_from_messages(messages: Iterable[tuple[str, bytes]],
                          metadata: Mapping[str, Mapping[str, str]]) -> RunLog:
    """Samples of a run from its recorded (topic, CDR bytes), in recording order.

    Sample k is an odometry stamp answered by a command with the same stamp; the
    estimate of the k-th distinct command is the k-th ``alpha_hat`` message (the
    controller publishes one after each new command, none after a repeat).
    """
    states: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    commands: dict[int, np.ndarray] = {}
    windows: list[ReferenceWindow] = []
    estimates: list[np.ndarray] = []
    names: list[str] = []
    for topic, raw in messages:
        leaf = _leaf(topic)
        if leaf == topics.ODOM:
            t_ns, eta, _ = odometry_state(deserialize_message(raw, Odometry))
            states.setdefault(t_ns, eta)
        elif leaf == topics.CMD_WRENCH:
            t_ns, tau = wrench_vector(deserialize_message(raw, WrenchStamped))
            commands.setdefault(t_ns, tau)
        elif leaf == topics.REFERENCE:
            windows.append(reference_window(deserialize_message(raw, MultiDOFJointTrajectory)))
        elif leaf == topics.ALPHA_HAT:
            msg = deserialize_message(raw, Float64MultiArray)
            names = names or alpha_hat_names(msg)
            estimates.append(np.array(msg.data, dtype=float))
    if len(estimates) != len(commands):
        raise ValueError(f'{len(commands)} distinct commands but {len(estimates)} estimates '
                         'recorded: the bag is incomplete')
    theta_by_stamp = dict(zip(commands, estimates))     # dicts keep arrival order
    stamps = sorted(t for t in commands if t in states)
    if not stamps:
        raise ValueError('no odometry sample with its command in the bag')
    windows.sort(key=lambda w: w.start_ns)
    eta_d = []
    for t in stamps:
        window = next((w for w in reversed(windows) if w.covers(t)), None)
        if window is None:
            raise ValueError(f'no recorded reference covers t = {t / 1e9} s')
        eta_d.append(window.sample_at(t).eta)
    run = metadata.get('auv_run', {})
    controller = json.loads(metadata.get('auv_node_parameters', {}).get('controller', '{}'))
    alpha_true = json.loads(run.get('alpha_true', '{}'))
    return RunLog(t_ns=np.array(stamps, dtype=np.int64),
                  eta=np.array([states[t] for t in stamps]),
                  eta_d=np.array(eta_d),
                  tau_body=np.array([commands[t] for t in stamps]),
                  theta_hat=np.array([theta_by_stamp[t] for t in stamps]),
                  names=names, theta_true=[alpha_true.get(n, float('nan')) for n in names],
                  law_frame='world' if controller.get('inertial_to_body', True) else 'body')


def run_log_from_bag(bag: Path) -> RunLog:
    from .reader import BagReader
    reader = BagReader(Path(bag))
    return run_log_from_messages(((m.topic, m.data) for m in reader.messages()),
                                 reader.metadata())


def config_of(metadata: Mapping[str, Mapping[str, str]]) -> dict[str, Any]:
    return json.loads(metadata.get('auv_run', {}).get('sim_config', '{}'))
