"""What a controller would have done on a vehicle profile's model (``auv-bag whatif``): the
controller as recorded in a bag (its law and parameters) or as changed, in closed loop
with the profile's model (and its thrusters), following the recorded reference from the
recorded initial state, with the recorded odometry rate and delay. One closed loop in
the project: the offline run's (auv_bringup.offline.run_closed_loop).

The prediction starts at the first ACTIVE odometry sample and ends at the last; both
summaries (the bag's own tracking and the prediction) are taken over the recorded ACTIVE
samples of that span, so their numbers compare sample for sample.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_bag import bulk
from auv_bag.analysis import run_data_from_bag
from auv_bag.reader import BagError, BagReader
from auv_bag.states import DIAGNOSTICS_TYPE, Segment, active_mask, recorded_segments
from auv_common.core.frames import ARRAY_MATH, rotate_to_body
from auv_common.core.metrics import RunLog, summarize
from auv_common.ros import topics
from auv_sim_plant.config import PLANT_PARAMETERS, true_plant

from ..offline import SimulationDiverged, run_closed_loop
from ..profiles import VehicleProfile
from ..rerun import build_config, parse_param, recorded_parameters, select_topics
from ..scenario import true_parameters
from .identify import noise_level

MAX_STEP_S = 0.01            # the simulated plant's step, at most
MAX_SENSOR_DELAY_S = 1.0     # a receive delay beyond this is a clock offset, not a delay
CONTROLLER_PREFIX = 'controller.'
NOISE_SEED = 0               # the simulated odometry noise's seed: a what-if repeats


def controller_override(text: str) -> tuple[str, Any]:
    """``controller.NAME=VALUE`` (value as JSON, else text) as (NAME, value)."""
    name, value = parse_param(text)
    if not name.startswith(CONTROLLER_PREFIX) or name == CONTROLLER_PREFIX:
        raise ValueError(f'--param expects controller.NAME=VALUE (the controller is the '
                         f'node a what-if changes), got {text!r}')
    return name[len(CONTROLLER_PREFIX):], value


@dataclass
class Sensor:
    """The recorded odometry's rate and delay, as the simulated loop reproduces them."""

    period_s: float
    delay_s: float
    delay_source: str            # where the delay came from


@dataclass
class WhatIf:
    """The recorded and the predicted summaries (``predicted`` None: the closed loop
    diverged, ``diverged`` says where), and what the prediction used."""

    recorded: dict[str, Any]
    predicted: dict[str, Any] | None
    parameters: dict[str, Any]
    overrides: dict[str, Any]
    sensor: Sensor
    dt: float
    start_s: float
    end_s: float
    t: np.ndarray                # s, the compared samples
    recorded_error: np.ndarray   # (n, 4)
    predicted_error: np.ndarray  # (n, 4); empty when diverged
    diverged: str | None = None
    noise: tuple[list[float], list[float]] = ([0.0] * 4, [0.0] * 4)   # pose, twist std

    def summary(self, bag: str, profile: str) -> dict[str, Any]:
        return {'bag': bag, 'profile': profile, 'law': self.parameters.get('law'),
                'overrides': self.overrides, 'recorded': self.recorded,
                'predicted': self.predicted, 'diverged': self.diverged,
                'sensor': {'odom_rate_hz': 1.0 / self.sensor.period_s,
                           'odom_delay_s': self.sensor.delay_s,
                           'odom_delay_source': self.sensor.delay_source},
                'plant_dt_s': self.dt, 'span_s': [self.start_s, self.end_s],
                'odometry_noise': {'pose_std': self.noise[0], 'twist_std': self.noise[1]}}


def odometry_noise(eta: np.ndarray, eta_dot: np.ndarray) -> tuple[list[float], list[float]]:
    """The white noise of recorded odometry (pose x, y, z, psi; twist u, v, w, r), from
    the samples' second differences (identify.noise_level)."""
    pose = eta.copy()
    pose[:, 3] = np.unwrap(pose[:, 3])
    nu = np.stack(rotate_to_body(eta[:, 3], eta_dot.T, ARRAY_MATH), axis=1)
    return ([float(v) for v in noise_level(pose)], [float(v) for v in noise_level(nu)])


def _sensor(t_ns: np.ndarray, log_ns: np.ndarray, plant: Mapping[str, Any]) -> Sensor:
    period = float(np.median(np.diff(t_ns))) / 1e9
    recorded_delay = plant.get('odom_delay')
    if isinstance(recorded_delay, (int, float)) and 0.0 <= recorded_delay <= \
            MAX_SENSOR_DELAY_S:
        return Sensor(period, float(recorded_delay), 'the recorded plant')
    lag = float(np.median(log_ns - t_ns)) / 1e9
    if 0.0 <= lag <= MAX_SENSOR_DELAY_S:
        return Sensor(period, lag, 'receive times')
    return Sensor(period, 0.0, 'none (the receive times are on another clock)')


def _recorded_plant(metadata: Mapping[str, Mapping[str, str]]) -> dict[str, Any]:
    try:
        values = json.loads(metadata.get('auv_node_parameters', {}).get('plant', '{}'))
    except json.JSONDecodeError:
        return {}
    return values if isinstance(values, dict) else {}


def what_if(bag: Path, profile: VehicleProfile, overrides: Mapping[str, Any], *,
            namespace: str | None = None,
            progress: Callable[[int, int], None] | None = None) -> WhatIf:
    """Predict the tracking of the recorded controller, changed by ``overrides``, on
    ``profile``'s model; BagError for a bag without a run, ValueError for parameters the
    controller refuses."""
    with BagReader(bag) as reader:
        info = reader.topics()
        names = select_topics(info, namespace)
        metadata = reader.metadata()
        recorded = recorded_parameters(metadata) or {}
        wanted = [names[topics.ODOM], names[topics.REFERENCE]]
        diagnostics = [t for t, i in info.items() if t == topics.DIAGNOSTICS
                       and i.type == DIAGNOSTICS_TYPE]
        messages = reader.messages_by_topic(wanted + diagnostics, progress)
    config, values, _ = build_config(recorded, overrides)
    base = CONTROLLER_PARAMETERS.values({k: v for k, v in recorded.items()
                                         if k in values})
    changed = {k: v for k, v in values.items() if base.get(k) != v}
    data = run_data_from_bag(bag)
    segments: list[Segment] = recorded_segments(messages[diagnostics[0]]) \
        if diagnostics else []
    origin = data.report.time_origin_ns
    t_ns = data.log.t_ns + origin                     # the stamps, as recorded
    inside = active_mask(t_ns, segments) if segments else np.ones(len(t_ns), dtype=bool)
    if inside.sum() < 2:
        raise BagError(f'{bag}: fewer than two odometry samples with their command in '
                       'ACTIVE time: nothing to compare')
    rows = np.nonzero(inside)[0]
    start_ns, end_ns = int(t_ns[rows[0]]), int(t_ns[rows[-1]])
    odom = messages[names[topics.ODOM]]
    decoded = bulk.odometry_states(odom.data)
    sensor = _sensor(decoded.stamp_ns, odom.log_time_ns[decoded.index],
                     _recorded_plant(metadata))
    dt = min(MAX_STEP_S, sensor.period_s)
    dt = round(dt * 1e6) / 1e6
    every = max(1, round(sensor.period_s / dt))
    steps = max(1, round((end_ns - start_ns) / 1e9 / dt))
    eta0 = data.log.eta[rows[0]]
    nu0 = np.array(rotate_to_body(eta0[3], data.log.eta_dot[rows[0]]))
    noise_pose, noise_twist = odometry_noise(data.log.eta[rows], data.log.eta_dot[rows])
    m = profile.model
    plant = {'model': 'body', 'mass': list(m.mass), 'damping_linear': list(m.linear_damping),
             'damping_quadratic': list(m.quadratic_damping), 'dt': dt,
             'duration': steps * dt, 'initial_pose': [float(v) for v in eta0],
             'initial_twist': [float(v) for v in nu0], 'odom_rate': 1.0 / (every * dt),
             'odom_delay': round(sensor.delay_s / dt) * dt,
             'noise_pose_std': noise_pose, 'noise_twist_std': noise_twist, 'seed': NOISE_SEED}
    if profile.thrusters is not None:
        plant['thrusters'] = profile.thrusters
    plant_cfg = PLANT_PARAMETERS.build_from(plant)
    windows = bulk.reference_windows(messages[names[topics.REFERENCE]].data)
    step_ns = start_ns + np.arange(steps + 1, dtype=np.int64) * plant_cfg.dt_ns
    reference = _reference(windows, step_ns)
    recorded_log = _at(data.log, rows, data.log.t_ns[rows])
    result = WhatIf(recorded=summarize(recorded_log), predicted=None, parameters=values,
                    overrides=changed, sensor=sensor, dt=dt,
                    start_s=float(data.log.t_ns[rows[0]]) / 1e9,
                    end_s=float(data.log.t_ns[rows[-1]]) / 1e9,
                    t=data.log.t_ns[rows] / 1e9, recorded_error=recorded_log.errors(),
                    predicted_error=np.zeros((0, 4)), noise=(noise_pose, noise_twist))
    try:
        log = run_closed_loop(config, plant_cfg, lambda: reference,
                              true_parameters(values['law'], true_plant(plant_cfg)),
                              label=' (what-if)')
    except SimulationDiverged as exc:       # a result: this controller loses the vehicle
        result.diverged = str(exc)
        return result
    # the prediction at the recorded ACTIVE samples: the plant step of each stamp
    k = np.clip(np.round((t_ns[rows] - start_ns) / plant_cfg.dt_ns).astype(int), 0, steps)
    predicted_log = _at(log, k, data.log.t_ns[rows])
    result.predicted, result.predicted_error = summarize(predicted_log), predicted_log.errors()
    return result


def _at(log: RunLog, rows: np.ndarray, t_ns: np.ndarray) -> RunLog:
    """The samples ``rows`` of ``log``, at the times ``t_ns``."""
    return RunLog(t_ns=t_ns, eta=log.eta[rows], eta_d=log.eta_d[rows],
                  tau_body=log.tau_body[rows], theta_hat=log.theta_hat[rows],
                  names=log.names, theta_true=log.theta_true, law_frame=log.law_frame)


def _reference(windows: bulk.Windows, step_ns: np.ndarray):
    """The recorded reference at every plant step (the last covered sample held where
    no window covers a step) as run_closed_loop takes it."""
    cover = windows.covering(step_ns)
    covered = np.nonzero(cover >= 0)[0]
    if not len(covered):
        raise BagError('no recorded reference window covers the ACTIVE time')
    columns = [np.zeros((len(step_ns), 4)) for _ in range(3)]
    for out, values in zip(columns, windows.sample(step_ns[covered], cover[covered])):
        out[covered] = values
    # hold: each uncovered step takes the nearest covered step before it (after, at the
    # start), at rest
    held = np.maximum.accumulate(np.where(cover >= 0, np.arange(len(step_ns)), -1))
    held = np.where(held < 0, covered[0], held)
    gaps = cover < 0
    eta, eta_dot, eta_ddot = columns
    eta[gaps] = eta[held[gaps]]
    eta_dot[gaps] = 0.0
    eta_ddot[gaps] = 0.0
    rows = list(zip(eta.tolist(), eta_dot.tolist(), eta_ddot.tolist()))
    return rows.__getitem__, (eta, eta_dot, eta_ddot)

