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
        e = self.eta - self.eta_d
        e[:, 3] = wrap_angle(e[:, 3])
        return e

    def law_force(self) -> np.ndarray:
        if self.law_frame == 'body':
            return self.tau_body.copy()
        # J(psi_k) tau_k for every sample at once
        return np.stack(rotate_to_world(self.eta[:, 3], self.tau_body.T, ARRAY_MATH), axis=1)


def _per_axis(values) -> dict[str, float | None]:
    return {a: (None if v is None else float(v)) for a, v in zip(AXES, values)}


def settle_times(t: np.ndarray, err: np.ndarray, thresholds) -> dict[str, float | None]:
    """Per axis: the last time |e| >= threshold; 0.0 if never; None if still at the end."""
    out = []
    for i, thr in enumerate(thresholds):
        above = np.nonzero(np.abs(err[:, i]) >= thr)[0]
        if above.size == 0:
            out.append(0.0)
        elif above[-1] == len(t) - 1:
            out.append(None)
        else:
            out.append(t[above[-1]])
    return _per_axis(out)


def summarize(log: RunLog) -> dict[str, Any]:
    """The summary JSON of a run (keys as documented in the README)."""
    if len(log.t_ns) == 0:
        raise ValueError('run has no samples')
    t = log.t_ns / 1e9
    err = log.errors()
    tau = log.law_force()
    late = t >= RMS_AFTER_S
    rms = (np.sqrt(np.mean(err[late] ** 2, axis=0)) if late.any() else [None] * 4)
    max_late = (np.max(np.abs(err[late]), axis=0) if late.any() else [None] * 4)
    at20 = np.nonzero(np.isclose(t, TAU_SAMPLE_S, rtol=0.0, atol=1e-9))[0]
    rms_errors, max_errors = _per_axis(rms), _per_axis(max_late)
    if log.attitude is not None:
        for i, axis in enumerate(ATTITUDE_AXES):
            values = wrap_angle(log.attitude[late, i])
            rms_errors[axis] = float(np.sqrt(np.mean(values ** 2))) if late.any() else None
            max_errors[axis] = float(np.max(np.abs(values))) if late.any() else None
    return {
        'settle_time_s': {label: settle_times(t, err, thr)
                          for label, thr in SETTLE_THRESHOLDS.items()},
        'rms_error_after_50s': rms_errors,
        'max_abs_error_after_50s': max_errors,
        'final_abs_error': _per_axis(np.abs(err[-1])),
        'peak_abs_tau': _per_axis(np.max(np.abs(tau), axis=0)),
        'tau_at_20s': _per_axis(tau[at20[0]]) if at20.size else _per_axis([None] * 4),
        'tau_final': _per_axis(tau[-1]),
        'tau_frame': log.law_frame,
        'alpha_hat_final': {n: float(v) for n, v in zip(log.names, log.theta_hat[-1])},
        # null where not known (a vehicle's bag): JSON has no NaN
        'alpha_true': {n: float(v) if math.isfinite(v) else None
                       for n, v in zip(log.names, log.theta_true)},
        'samples': int(len(t)),
        'duration_s': float(t[-1] - t[0]),
        **({'run': log.info} if log.info else {}),
    }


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
