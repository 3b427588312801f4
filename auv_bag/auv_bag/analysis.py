"""A RunLog rebuilt from recorded topics alone: what ``auv-bag analyze`` and the DDS run
summarise. Needs nothing but the bag: the loop's messages (decoded a topic at a time,
bulk.py, on the topics the recorder named for each role: run_topics.py), the parameter
names from the ``alpha_hat`` layout, the law's frame from the controller's recorded
parameters, the true parameters from the run metadata when the bag has them, the
controller's supervisor states from its /diagnostics (states.py: only ACTIVE time is
measured). What it cannot know is said (``BagReport.unknown``), what it could not use
is counted (malformed messages, topics of another type, commands without an estimate,
samples outside ACTIVE time, damaged chunks), never an exception.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from auv_common.core.metrics import RunLog
from auv_common.ros import topics
from auv_common.ros.messages import odometry_roll_pitch

from . import bulk, plugins
from .plugins import ControllerDescription
from .reader import EPOCH_STAMP_NS, BagError, BagReader, TopicInfo, TopicMessages
from .run_topics import RUN_TOPICS, BagReport, select_run_topics
from .states import DIAGNOSTICS_TYPE, active_mask, recorded_segments


def _first_per_stamp(stamps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distinct stamps sorted, index of each one's first message)."""
    return np.unique(stamps, return_index=True)


def pair_estimates(cmd_stamps: np.ndarray, cmd_publish: np.ndarray,
                   est_publish: np.ndarray) -> np.ndarray:
    """Per estimate the stamp of the command it follows, or -1.

    The controller publishes its estimate right after each new command (none after a
    repeat); the DDS source time ('publish time') of both is its own clock, so each
    estimate follows the latest command published before it. Without publish times,
    the k-th estimate is taken for the k-th distinct command in recording order."""
    if len(est_publish) == 0:
        return np.zeros(0, dtype=np.int64)
    if len(cmd_publish) and np.all(cmd_publish > 0) and np.all(est_publish > 0):
        order = np.argsort(cmd_publish, kind='stable')
        k = np.searchsorted(cmd_publish[order], est_publish, side='right') - 1
        return np.where(k >= 0, cmd_stamps[order][np.maximum(k, 0)], -1)
    distinct = cmd_stamps[np.sort(_first_per_stamp(cmd_stamps)[1])]
    out = np.full(len(est_publish), -1, dtype=np.int64)
    n = min(len(distinct), len(out))
    out[:n] = distinct[:n]
    return out


def _controller(metadata: Mapping[str, Mapping[str, str]], report: BagReport
                ) -> ControllerDescription | None:
    """The description of the recorded controller (plugins.py), or None (said)."""
    text = metadata.get('auv_node_parameters', {}).get('controller')
    if text is None:
        report.unknown.append('the controller parameters (not in the bag metadata): the '
                              'law and its frame; forces are the published body-frame '
                              'commands')
        return None
    describe = plugins.controller_describer()
    if describe is None:
        report.unknown.append('the law and its frame (no controller package installed to '
                              'describe it); forces are the published body-frame commands')
        return None
    try:
        recorded = json.loads(text)
        if not isinstance(recorded, dict):
            raise ValueError('not a JSON object')
        return describe(recorded)
    except ValueError as exc:
        report.unknown.append(f'the law and its frame (recorded controller parameters '
                              f'unusable: {exc}); forces are the published body-frame '
                              'commands')
        return None


def _true_parameters(metadata: Mapping[str, Mapping[str, str]], names: list[str],
                     report: BagReport) -> list[float]:
    """The true parameters a simulation recorded (NaN each where none: a vehicle's)."""
    try:
        alpha_true = json.loads(metadata.get('auv_run', {}).get('alpha_true', 'null'))
    except json.JSONDecodeError:
        alpha_true = None
    if not isinstance(alpha_true, dict):
        alpha_true = {}
        if names:
            report.unknown.append('the true parameters (no simulation record in the bag)')
    return [float(alpha_true.get(n, float('nan'))) for n in names]


def run_log_from_topics(messages: Mapping[str, TopicMessages], info: Mapping[str, TopicInfo],
                        metadata: Mapping[str, Mapping[str, str]]
                        ) -> tuple[RunLog, BagReport]:
    """Samples of a run from its recorded topics (``BagReader.messages_by_topic``).

    Sample k is an odometry stamp answered by a command with that stamp and followed by
    an estimate (:func:`pair_estimates`); its desired state is that of the last-starting
    reference window covering it. ValueError if no sample is left."""
    report = BagReport()
    chosen = select_run_topics(info, report, metadata)
    missing = [leaf for leaf in RUN_TOPICS if leaf not in chosen]
    if missing:
        raise ValueError(f'no {", ".join(missing)} topic of the project\'s types')
    decoded: dict[str, Any] = {}
    for leaf, decode in ((topics.ODOM, bulk.odometry_states),
                         (topics.CMD_WRENCH, bulk.wrench_commands),
                         (topics.ALPHA_HAT, bulk.estimates),
                         (topics.REFERENCE, bulk.reference_windows)):
        name = chosen[leaf]
        decoded[leaf] = decode(messages[name].data)
        if decoded[leaf].malformed:
            report.malformed[name] = len(decoded[leaf].malformed)
        report.decoded[name] = len(messages[name].data) - len(decoded[leaf].malformed)
    odom, cmd, est = decoded[topics.ODOM], decoded[topics.CMD_WRENCH], decoded[topics.ALPHA_HAT]
    windows: bulk.Windows = decoded[topics.REFERENCE]

    state_t, state_first = _first_per_stamp(odom.stamp_ns)
    cmd_t, cmd_first = _first_per_stamp(cmd.stamp_ns)
    est_stamp = pair_estimates(cmd.stamp_ns,
                               messages[chosen[topics.CMD_WRENCH]].publish_time_ns[cmd.index],
                               messages[chosen[topics.ALPHA_HAT]].publish_time_ns[est.index])
    est_t, est_first = _first_per_stamp(est_stamp[est_stamp >= 0])
    est_rows = np.nonzero(est_stamp >= 0)[0][est_first]
    answered = np.intersect1d(cmd_t, est_t, assume_unique=True)
    stamps = np.intersect1d(state_t, answered, assume_unique=True)
    cover = windows.covering(stamps)
    report.unmatched = {
        'commands_without_estimate': int(len(cmd_t) - len(answered)),
        'estimates_without_command': int(len(est_stamp) - len(est_t)),
        'commands_without_odometry': int(len(answered) - len(stamps)),
        'samples_without_reference': int(np.sum(cover < 0)),
    }
    stamps, cover = stamps[cover >= 0], cover[cover >= 0]
    if len(stamps) == 0:
        raise ValueError('no odometry sample with its command, estimate and reference')
    origin = int(stamps[0]) if stamps[0] >= EPOCH_STAMP_NS else 0
    report.time_origin_ns = origin
    active = _active(messages, stamps, report)
    stamps, cover = stamps[active], cover[active]
    eta_d, eta_d_dot, eta_d_ddot = windows.sample(stamps, cover)
    states = odom.values[state_first[np.searchsorted(state_t, stamps)]]
    tau = cmd.values[cmd_first[np.searchsorted(cmd_t, stamps)]]
    theta = est.values[est_rows[np.searchsorted(est_t, stamps)]]

    controller = _controller(metadata, report)
    label = est.labels[0] if est.labels else ''
    names = (label.split(',') if label else
             list(controller.names) if controller is not None else [])
    if len(names) != theta.shape[1]:
        report.unknown.append('the parameter names (the estimate has no matching layout '
                              'label)')
        names = [f'theta_{i + 1}' for i in range(theta.shape[1])]
    log = RunLog(t_ns=stamps - origin, eta=states[:, :4], eta_d=eta_d, tau_body=tau,
                 theta_hat=theta, names=names,
                 theta_true=_true_parameters(metadata, names, report),
                 law_frame=controller.law_frame if controller is not None else 'body',
                 eta_dot=states[:, 4:], eta_d_dot=eta_d_dot, eta_d_ddot=eta_d_ddot,
                 attitude=_attitudes(messages[chosen[topics.ODOM]].data, odom.index[
                     state_first[np.searchsorted(state_t, stamps)]], metadata))
    return log, report


def _active(messages: Mapping[str, TopicMessages], stamps: np.ndarray, report: BagReport
            ) -> np.ndarray:
    """Which sample stamps are in the controller's ACTIVE time (all without statuses:
    said); ValueError if none is."""
    report.segments = [seg for m in messages.values() if m.type == DIAGNOSTICS_TYPE
                       for seg in recorded_segments(m)]
    if not report.segments:         # said in the report's lines: every sample counted
        return np.ones(len(stamps), dtype=bool)
    active = active_mask(stamps, report.segments)
    report.not_active = int(np.count_nonzero(~active))
    if not active.any():
        raise ValueError('no sample in ACTIVE time (the controller was ' + ', '.join(
            f'{d["state"]} {d["start_s"]:.3f}-{d["end_s"]:.3f} s'
            for d in report.segment_dicts()) + ')')
    return active


def _attitudes(data, rows: np.ndarray, metadata: Mapping[str, Mapping[str, str]]
               ) -> np.ndarray | None:
    """Roll and pitch of the odometry messages ``rows`` of a 6-DOF plant's run (the
    summary's roll, pitch keys); None for the 4-DOF plants, whose attitude is yaw only."""
    if config_of(metadata).get('plant') != 'body6':
        return None
    return np.array([odometry_roll_pitch(data[i]) for i in rows], dtype=float)


def config_of(metadata: Mapping[str, Mapping[str, str]]) -> dict[str, Any]:
    try:
        config = json.loads(metadata.get('auv_run', {}).get('sim_config', '{}'))
    except json.JSONDecodeError:
        return {}
    return config if isinstance(config, dict) else {}


@dataclass
class RunData:
    """A run as recorded: its RunLog (with the rates the figures need), the bag's run
    metadata and what the analysis used and left out."""

    log: RunLog
    metadata: dict[str, dict[str, str]]
    report: BagReport = field(default_factory=BagReport)

    @property
    def eta_dot(self) -> np.ndarray:
        """(N, 4) measured world-frame rate."""
        return self.log.eta_dot

    @property
    def eta_d_dot(self) -> np.ndarray:
        """(N, 4) desired rate."""
        return self.log.eta_d_dot

    @property
    def scenario(self) -> str:
        return str(config_of(self.metadata).get('scenario', ''))


def run_data_from_bag(bag: Path,
                      progress: Callable[[int, int], None] | None = None) -> RunData:
    """RunData of a bag; ``progress(done, total)`` is called as messages are read.
    Damaged chunks are skipped (and said in the report).

    Raises BagError for a bag that cannot be read or does not hold a run of this project
    (no odometry answered by commands, no covering reference, estimates missing).
    """
    with BagReader(Path(bag)) as reader:
        info = reader.topics()
        metadata = reader.metadata()
        chosen = select_run_topics(info, BagReport(), metadata)    # to read those only
        missing = [leaf for leaf in RUN_TOPICS if leaf not in chosen]
        if missing:
            have = ', '.join(f'{t} ({i.type})' for t, i in info.items()) or 'no topics'
            raise BagError(f'{bag}: not a run of this project: no {", ".join(missing)} topic '
                           f'of the project\'s types (it has {have})')
        statuses = [t for t, i in info.items() if i.type == DIAGNOSTICS_TYPE]
        messages = reader.messages_by_topic([*chosen.values(), *statuses], progress)
        damaged = list(reader.damaged.values())
    try:
        log, report = run_log_from_topics(messages, info, metadata)
    except ValueError as exc:
        raise BagError(f'{bag}: not a complete run of this project: {exc}') from None
    report.damaged = damaged
    return RunData(log=log, metadata={k: dict(v) for k, v in metadata.items()}, report=report)


def run_log_from_bag(bag: Path) -> RunLog:
    return run_data_from_bag(bag).log
