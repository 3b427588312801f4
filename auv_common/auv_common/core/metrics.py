"""The run summary: settle times, errors, forces and estimates, from a run's samples.

One implementation for the offline run, the DDS run and ``auv-bag analyze``: each builds
a RunLog from what it has (cores or recorded topics) and calls :func:`summarize`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from auv_common.core.frames import ARRAY_MATH, rotate_to_world, wrap_angle

AXES = ('x', 'y', 'z', 'psi')
ATTITUDE_AXES = ('roll', 'pitch')       # 6-DOF plant only
# label -> per-axis thresholds (m, m, m, rad)
SETTLE_THRESHOLDS: dict[str, tuple[float, float, float, float]] = {
    '0.1': (0.1, 0.1, 0.1, 0.01),
    '0.01': (0.01, 0.01, 0.01, 0.001),
}
RMS_AFTER_S = 50.0
TAU_SAMPLE_S = 20.0


@dataclass
class RunLog:
    """Samples k = 0..N of one run, all on the odometry stamps.

    ``tau_body`` is the published (body-frame) command answering sample k; ``law_frame``
    says in which frame the law computed it ('world' for the paper law rotated into the
    body frame, 'body' otherwise), so the summary reports the law's own force.
    """

    t_ns: np.ndarray                 # (N,)
    eta: np.ndarray                  # (N, 4) measured pose
    eta_d: np.ndarray                # (N, 4) desired pose
    tau_body: np.ndarray             # (N, 4)
    theta_hat: np.ndarray            # (N, P) estimate used at sample k
    names: Sequence[str]
    theta_true: Sequence[float]
    law_frame: str = 'world'
    info: dict[str, Any] = field(default_factory=dict)
    # optional (the offline run has them): measured world rate, desired rate and acceleration
    eta_dot: np.ndarray | None = None
    eta_d_dot: np.ndarray | None = None
    eta_d_ddot: np.ndarray | None = None
    # the 6-DOF plant's roll and pitch (N, 2), rad: left to the vehicle, reference zero
    attitude: np.ndarray | None = None

    def errors(self) -> np.ndarray:
        return tracking_errors(self.eta, self.eta_d)

    def law_force(self) -> np.ndarray:
        return law_forces(self.eta, self.tau_body, self.law_frame)


def tracking_errors(eta: np.ndarray, eta_d: np.ndarray) -> np.ndarray:
    """eta - eta_d with the yaw error wrapped, for samples (T, 4) or samples of a batch of
    runs (T, 4, N)."""
    e = eta - eta_d
    e[:, 3] = wrap_angle(e[:, 3])
    return e


def law_forces(eta: np.ndarray, tau_body: np.ndarray, law_frame: str) -> np.ndarray:
    """The law's own force of every sample: ``tau_body`` itself, or J(psi_k) tau_k when
    the law is world-frame; (T, 4) or (T, 4, N) like ``eta``."""
    if law_frame == 'body':
        return tau_body.copy()
    return np.stack(rotate_to_world(eta[:, 3], np.moveaxis(tau_body, 1, 0), ARRAY_MATH),
                    axis=1)


class Summary:
    """The numbers of :func:`summarize` for one run or a batch of N runs, from the
    samples handed in order to :meth:`add` in blocks (a whole run at once, or a few
    hundred steps of a batch at a time): memory per run, not per sample."""

    def __init__(self, runs: int = 1) -> None:
        shape = (4, runs)
        self.runs, self.samples = runs, 0
        self.t_first = self.t_last = math.nan
        self.sq_late, self.late = np.zeros(shape), 0
        self.max_late = np.full(shape, -np.inf)
        self.peak_tau = np.zeros(shape)
        self.tau_20: np.ndarray | None = None
        self.final_err = self.final_tau = np.full(shape, np.nan)
        # per threshold: the index and time of the last sample with |e| >= threshold
        self.last_k = {label: np.full(shape, -1) for label in SETTLE_THRESHOLDS}
        self.last_t = {label: np.zeros(shape) for label in SETTLE_THRESHOLDS}

    def add(self, t: np.ndarray, err: np.ndarray, tau: np.ndarray) -> None:
        """Samples at times ``t`` (T,) s: tracking error and the law's force, (T, 4, N)."""
        if not len(t):
            return
        e = np.abs(err)
        for label, thr in SETTLE_THRESHOLDS.items():
            above = e >= np.array(thr)[:, None]
            last = len(t) - 1 - np.argmax(above[::-1], axis=0)        # (4, N)
            seen = above.any(axis=0)
            self.last_k[label] = np.where(seen, self.samples + last, self.last_k[label])
            self.last_t[label] = np.where(seen, t[last], self.last_t[label])
        late = t >= RMS_AFTER_S
        if late.any():
            e_late = e if late.all() else e[late]
            self.sq_late = self.sq_late + np.einsum('t...,t...->...', e_late, e_late)
            self.max_late = np.maximum(self.max_late, e_late.max(axis=0))
            self.late += len(e_late)
        self.peak_tau = np.maximum(self.peak_tau, np.abs(tau).max(axis=0))
        if self.tau_20 is None:
            at20 = np.nonzero(np.isclose(t, TAU_SAMPLE_S, rtol=0.0, atol=1e-9))[0]
            if at20.size:
                self.tau_20 = tau[at20[0]].copy()
        if not self.samples:
            self.t_first = float(t[0])
        self.samples += len(t)
        self.t_last = float(t[-1])
        self.final_err, self.final_tau = e[-1].copy(), tau[-1].copy()

    def results(self, theta_final: np.ndarray, names: Sequence[str],
                theta_true: Sequence[Sequence[float]], law_frame: str) -> list[dict[str, Any]]:
        """Every run's summary: ``theta_final`` (P, N) the last estimates, ``theta_true``
        each run's true parameters."""
        if not self.samples:
            raise ValueError('run has no samples')

        def axes(values: np.ndarray | None) -> list[dict[str, float | None]]:
            """(4, N) -> N dicts by axis (every entry None without values)."""
            if values is None:
                return [dict.fromkeys(AXES) for _ in range(self.runs)]
            return [dict(zip(AXES, run)) for run in values.T.tolist()]

        def settle(label: str) -> list[dict[str, float | None]]:
            # never above: 0; above at the last sample: not settled (None)
            return [{a: 0.0 if k < 0 else None if k == self.samples - 1 else t
                     for a, k, t in zip(AXES, ks, ts)}
                    for ks, ts in zip(self.last_k[label].T.tolist(),
                                      self.last_t[label].T.tolist())]

        late = self.late > 0
        columns = {
            'settle_time_s': [dict(zip(SETTLE_THRESHOLDS, per_label)) for per_label in
                              zip(*(settle(label) for label in SETTLE_THRESHOLDS))],
            'rms_error_after_50s': axes(np.sqrt(self.sq_late / self.late) if late else None),
            'max_abs_error_after_50s': axes(self.max_late if late else None),
            'final_abs_error': axes(self.final_err),
            'peak_abs_tau': axes(self.peak_tau),
            'tau_at_20s': axes(self.tau_20),
            'tau_final': axes(self.final_tau),
            'alpha_hat_final': [dict(zip(names, run))
                                for run in np.asarray(theta_final, dtype=float).T.tolist()],
            # null where not known (a vehicle's bag): JSON has no NaN
            'alpha_true': [{n: float(v) if math.isfinite(v) else None
                            for n, v in zip(names, run)} for run in theta_true],
        }
        fixed = {'tau_frame': law_frame, 'samples': self.samples,
                 'duration_s': self.t_last - self.t_first}
        return [{k: fixed[k] if k in fixed else columns[k][i] for k in SUMMARY_KEYS}
                for i in range(self.runs)]


SUMMARY_KEYS = ('settle_time_s', 'rms_error_after_50s', 'max_abs_error_after_50s',
                'final_abs_error', 'peak_abs_tau', 'tau_at_20s', 'tau_final', 'tau_frame',
                'alpha_hat_final', 'alpha_true', 'samples', 'duration_s')


def summarize(log: RunLog) -> dict[str, Any]:
    """The summary JSON of a run (keys as documented in the README)."""
    if len(log.t_ns) == 0:
        raise ValueError('run has no samples')
    t = log.t_ns / 1e9
    summary = Summary(1)
    summary.add(t, log.errors()[:, :, None], log.law_force()[:, :, None])
    out = summary.results(np.asarray(log.theta_hat[-1], dtype=float)[:, None], log.names,
                          [log.theta_true], log.law_frame)[0]
    if log.attitude is not None:
        late = t >= RMS_AFTER_S
        for i, axis in enumerate(ATTITUDE_AXES):
            values = wrap_angle(log.attitude[late, i])
            out['rms_error_after_50s'][axis] = (float(np.sqrt(np.mean(values ** 2)))
                                                if late.any() else None)
            out['max_abs_error_after_50s'][axis] = (float(np.max(np.abs(values)))
                                                    if late.any() else None)
    if log.info:
        out['run'] = log.info
    return out


def max_abs_difference(a: dict[str, Any], b: dict[str, Any], path: str = '') -> float:
    """Largest |a - b| over the numbers of two summaries of the same shape (inf if the
    shapes or the nulls differ); used to compare offline, DDS and bag results."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return math.inf
        return max((max_abs_difference(a[k], b[k], f'{path}.{k}') for k in a), default=0.0)
    if a is None or b is None:
        return 0.0 if a is b else math.inf
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return abs(float(a) - float(b))
    return 0.0 if a == b else math.inf
