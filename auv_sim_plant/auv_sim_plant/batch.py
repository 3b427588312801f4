"""Many offline runs of the paper's law at once: parameter sweeps and Monte Carlo over
noise seeds, vectorised over runs in numpy.

The equations are the ones every other run uses, evaluated elementwise on arrays with
one entry per run: :func:`dynamics.rk4`, :func:`law.paper_law_values`, the quaternion
round trip of the odometry message (frames), the measurement noise and Gauss-Markov
current drawn from the same seeded streams as disturbances.py (the same numbers: a
block of draws equals the draws one at a time). The reference is the same for every run,
so it is sampled once per step. A batch of one run works on plain floats (``math``
instead of numpy): the fastest way through one run of a supported configuration.

Each run's summary equals ``summarize(run_offline(config))`` (test_batch.py, to 1e-9).
What a batch supports, checked with a reason: the paper law with unmodified gradient
adaptation and no saturation, one trajectory and plant model for all runs, and the same
disturbance switches (noise on or off, Gauss-Markov current on or off) for all runs; the
values (masses, damping, mismatch, gains, Gamma, alpha0, currents, noise levels, seeds,
start pose) may differ from run to run.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable, Sequence

import numpy as np

from auv_adaptive_control import frames
from auv_adaptive_control.frames import (ARRAY_MATH, quaternion_to_yaw, rotate_to_body,
                                         rotate_to_world, yaw_to_quaternion)
from auv_adaptive_control.law import AdaptiveController, paper_law_values
from auv_adaptive_control.metrics import (AXES, RMS_AFTER_S, SETTLE_THRESHOLDS, TAU_SAMPLE_S,
                                          RunLog, summarize)
from auv_adaptive_control.timebase import seconds
from auv_trajectory.trajectories import sample

from .config import true_plant
from .disturbances import gm_coefficients, random_streams
from .dynamics import initial_state, rk4
from .offline import SimulationDiverged
from .scenario import SimConfig, true_parameters

DRAW_BLOCK = 1024            # steps of noise and current drawn per generator call
MAX_GAP_NS = AdaptiveController.max_gap_ns   # the estimate does not integrate across more


@dataclass
class BatchResult:
    """Per run: the summary of :func:`metrics.summarize` (``summaries[i]``, same keys
    except ``run``), whether it diverged, and for a one-run batch with ``keep_log`` its
    RunLog."""

    summaries: list[dict[str, Any]]
    diverged: np.ndarray             # (N,) bool: the state became non-finite
    steps: int                       # steps per run
    wall_time_s: float
    log: RunLog | None = None

    @property
    def runs(self) -> int:
        return len(self.summaries)

    @property
    def run_steps_per_s(self) -> float:
        return self.runs * (self.steps + 1) / self.wall_time_s if self.wall_time_s else 0.0


@dataclass(frozen=True)
class _Run:
    config: SimConfig
    trajectory: Any
    plant_cfg: Any
    plant: Any                       # the true (mismatched) plant
    controller: Any


def _setup(config: SimConfig) -> _Run:
    traj, plant_cfg, ctrl = config.cores()
    if traj.dt_ns != plant_cfg.dt_ns:
        raise ValueError(f'trajectory dt ({traj.dt_ns} ns) must equal the plant dt '
                         f'({plant_cfg.dt_ns} ns)')
    return _Run(config, traj.trajectory, plant_cfg, true_plant(plant_cfg), ctrl)


def unsupported(configs: Sequence[SimConfig]) -> str | None:
    """Why the batch cannot simulate ``configs``, or None if it can."""
    try:
        check_batchable([_setup(c) for c in configs])
    except ValueError as exc:
        return str(exc)
    return None


def check_batchable(runs: Sequence[_Run]) -> None:
    """Refuse, with the reason, what the batch does not simulate."""
    if not runs:
        raise ValueError('a batch needs at least one configuration')
    first = runs[0]
    for i, r in enumerate(runs):
        c = r.controller
        if c.law_name != 'paper':
            raise ValueError(f'run {i}: the batch simulates the paper law only, got '
                             f'{c.law_name!r} (the general engine of run_offline does)')
        if c.adaptation.active or any(c.saturation):
            raise ValueError(f'run {i}: the batch simulates unmodified adaptation without '
                             'saturation (the general engine of run_offline does)')
        same = {'trajectory': r.trajectory == first.trajectory,
                'plant model': r.plant.model == first.plant.model,
                'dt': r.plant_cfg.dt_ns == first.plant_cfg.dt_ns,
                'duration': r.plant_cfg.duration_ns == first.plant_cfg.duration_ns,
                'noise on/off': (r.plant_cfg.disturbances.noisy
                                 == first.plant_cfg.disturbances.noisy),
                'Gauss-Markov current on/off': (r.plant_cfg.disturbances.gauss_markov
                                                == first.plant_cfg.disturbances.gauss_markov),
                'inertial_to_body': c.inertial_to_body == first.controller.inertial_to_body}
        wrong = [k for k, ok in same.items() if not ok]
        if wrong:
            raise ValueError(f'run {i} differs from run 0 in {", ".join(wrong)}: the runs of '
                             'a batch share these (split it into several batches)')
    if not first.plant_cfg.steps:
        raise ValueError('a batch needs a finite duration')


class _Streams:
    """Standard normal draws of each run's generator, ``width`` per step, in blocks:
    per step a list of ``width`` floats (one run) or of (N,) arrays (views, no copies)."""

    def __init__(self, generators: list[np.random.Generator], width: int) -> None:
        self._gens, self._width = generators, width
        self._one = len(generators) == 1
        self._block: np.ndarray | None = None
        self._row = DRAW_BLOCK

    def next(self) -> list:
        if self._row == DRAW_BLOCK:
            # (runs, block, width) -> (block, width, runs)
            self._block = np.stack([g.standard_normal((DRAW_BLOCK, self._width))
                                    for g in self._gens], axis=-1)
            self._row = 0
        row = self._block[self._row]
        self._row += 1
        return row[:, 0].tolist() if self._one else list(row)


class _Summary:
    """summarize()'s numbers, accumulated step by step over (4, N) arrays."""

    def __init__(self, n_runs: int, steps: int) -> None:
        self.steps = steps
        self.sq_late = np.zeros((4, n_runs))
        self.max_late = np.full((4, n_runs), -np.inf)
        self.late = 0
        self.peak_tau = np.zeros((4, n_runs))
        self.tau_20: np.ndarray | None = None
        self.last_above = {label: np.full((4, n_runs), -1) for label in SETTLE_THRESHOLDS}
        self.thresholds = {label: np.array(thr)[:, None]
                           for label, thr in SETTLE_THRESHOLDS.items()}
        self.err = self.tau = None

    def add(self, k: int, t_s: float, err: list, tau: list) -> None:
        e = np.abs(np.array(err))
        f = np.array(tau)
        for label, thr in self.thresholds.items():
            self.last_above[label][e >= thr] = k
        if t_s >= RMS_AFTER_S:
            self.sq_late += e * e
            np.maximum(self.max_late, e, out=self.max_late)
            self.late += 1
        np.maximum(self.peak_tau, np.abs(f), out=self.peak_tau)
        if abs(t_s - TAU_SAMPLE_S) <= 1e-9:
            self.tau_20 = f.copy()
        self.err, self.tau = e, f

    def result(self, i: int, t_s: np.ndarray, theta: list, names, theta_true,
               law_frame: str) -> dict[str, Any]:
        def axes(values) -> dict[str, float | None]:
            return {a: (None if v is None else float(v)) for a, v in zip(AXES, values)}

        def settle(label: str) -> dict[str, float | None]:
            out = []
            for k in self.last_above[label][:, i]:
                out.append(0.0 if k < 0 else None if k == self.steps else float(t_s[k]))
            return axes(out)

        late = self.late > 0
        return {
            'settle_time_s': {label: settle(label) for label in SETTLE_THRESHOLDS},
            'rms_error_after_50s': axes(np.sqrt(self.sq_late[:, i] / self.late) if late
                                        else [None] * 4),
            'max_abs_error_after_50s': axes(self.max_late[:, i] if late else [None] * 4),
            'final_abs_error': axes(self.err[:, i]),
            'peak_abs_tau': axes(self.peak_tau[:, i]),
            'tau_at_20s': axes(self.tau_20[:, i] if self.tau_20 is not None else [None] * 4),
            'tau_final': axes(self.tau[:, i]),
            'tau_frame': law_frame,
            'alpha_hat_final': {n: float(np.asarray(v).reshape(-1)[i])
                                for n, v in zip(names, theta)},
            'alpha_true': {n: float(v) for n, v in zip(names, theta_true)},
            'samples': self.steps + 1,
            'duration_s': float(t_s[-1] - t_s[0]),
        }


class _BatchDisturbances:
    """disturbances.Disturbances for every run at once: the same seeded streams, the same
    draws in the same order (measurement noise once per state, the Gauss-Markov current
    once per step after the first)."""

    def __init__(self, runs: Sequence[_Run], per_entry, column, h: float) -> None:
        dist = [r.plant_cfg.disturbances for r in runs]
        self.noisy, self.gauss_markov = dist[0].noisy, dist[0].gauss_markov
        streams = [random_streams(d.seed) for d in dist]
        self._noise = _Streams([s[1] for s in streams], 8) if self.noisy else None
        self._pose_std = per_entry(lambda r: r.plant_cfg.disturbances.noise_pose_std, 4)
        self._twist_std = per_entry(lambda r: r.plant_cfg.disturbances.noise_twist_std, 4)
        self._mean = per_entry(lambda r: r.plant_cfg.plant.current, 3)
        self._current = list(self._mean)
        if self.gauss_markov:
            a_b = [gm_coefficients(d.current_gm_time_constant, d.current_gm_sigma, h)
                   for d in dist]
            self._a, self._b = column([v[0] for v in a_b]), column([v[1] for v in a_b])
            sigma = column([d.current_gm_sigma for d in dist])
            first = [s[0].standard_normal(3) for s in streams]    # as in __init__
            self._current = [self._mean[i] + sigma * column([w[i] for w in first])
                             for i in range(3)]
            self._current_noise = _Streams([s[0] for s in streams], 3)

    def measure(self, eta: list, nu: list) -> tuple[list, list]:
        if not self.noisy:
            return eta, nu
        w = self._noise.next()
        return ([eta[i] + self._pose_std[i] * w[i] for i in range(4)],
                [nu[i] + self._twist_std[i] * w[4 + i] for i in range(4)])

    def current(self, k: int) -> list:
        """The world current over step k (steps taken in order, as the plant takes them)."""
        if self.gauss_markov and k > 0:
            w, mean = self._current_noise.next(), self._mean
            self._current = [mean[i] + self._a * (self._current[i] - mean[i]) + self._b * w[i]
                             for i in range(3)]
        return self._current


class _OneRunLog:
    """The samples of a one-run batch: what summarize() needs, or all of a RunLog."""

    def __init__(self, full: bool) -> None:
        self.full = full
        self.eta, self.eta_d, self.tau = [], [], []      # flat lists: one array at the end
        self.rest: tuple[list, ...] = ([], [], [], []) if full else ()

    def add(self, eta, eta_d, tau, theta, eta_dot, eta_d_dot, eta_d_ddot) -> None:
        self.eta.extend(eta)
        self.eta_d.extend(eta_d)
        self.tau.extend(tau)
        for rows, v in zip(self.rest, (theta, eta_dot, eta_d_dot, eta_d_ddot)):
            rows.extend(v)

    def run_log(self, run: _Run, dt_ns: int, final_theta: list, law_frame: str) -> RunLog:
        def rows(flat: list[float], width: int = 4) -> np.ndarray:
            return np.array(flat).reshape(-1, width)

        names = run.controller.law.names
        theta = self.rest[0] if self.full else final_theta
        extra = dict(zip(('eta_dot', 'eta_d_dot', 'eta_d_ddot'), map(rows, self.rest[1:])))
        eta = rows(self.eta)
        return RunLog(t_ns=np.arange(len(eta), dtype=np.int64) * dt_ns, eta=eta,
                      eta_d=rows(self.eta_d), tau_body=rows(self.tau),
                      theta_hat=rows(theta, len(names)), names=names,
                      theta_true=true_parameters('paper', run.plant), law_frame=law_frame,
                      **extra)


def run_batch(configs: Sequence[SimConfig], keep_log: bool = False) -> BatchResult:
    """Simulate every configuration of ``configs`` (see the module docstring for what
    they may vary in) and summarise each run."""
    runs = [_setup(c) for c in configs]
    check_batchable(runs)
    n_runs = len(runs)
    one = n_runs == 1
    if keep_log and not one:
        raise ValueError('keep_log is for a batch of one run (logs of many runs are large)')
    xp = math if one else ARRAY_MATH

    def column(values: list[float]) -> Any:
        return float(values[0]) if one else np.array(values, dtype=float)

    def per_entry(get: Callable[[_Run], Sequence[float]], size: int) -> list:
        return [column([float(get(r)[i]) for r in runs]) for i in range(size)]

    first = runs[0]
    dt_ns, steps = first.plant_cfg.dt_ns, first.plant_cfg.steps
    h = seconds(dt_ns)
    body_model = first.plant.model == 'body'
    plant = SimpleNamespace(model=first.plant.model,
                            mass=per_entry(lambda r: r.plant.mass, 4),
                            damping_linear=per_entry(lambda r: r.plant.damping_linear, 4),
                            damping_quadratic=per_entry(lambda r: r.plant.damping_quadratic, 4))
    x = per_entry(lambda r: initial_state(r.plant, r.plant_cfg.initial_pose,
                                          r.plant_cfg.initial_twist), 8)
    lam = per_entry(lambda r: r.controller.law.lam, 4)
    k_d = per_entry(lambda r: r.controller.law.k_d, 4)
    gamma = per_entry(lambda r: r.controller.law.gamma, 8)
    theta = per_entry(lambda r: r.controller.law.theta0, 8)
    rotates = first.controller.inertial_to_body      # the paper law's force is world-frame
    disturbances = _BatchDisturbances(runs, per_entry, column, h)
    no_current = (0.0, 0.0, 0.0)

    n = steps + 1
    t_s = np.arange(n) * h
    summary = None if one else _Summary(n_runs, steps)
    log = _OneRunLog(keep_log) if one else None
    diverged = np.zeros(n_runs, dtype=bool)
    integrate = dt_ns <= MAX_GAP_NS
    gap_s = dt_ns / 1e9
    last_rate: list | None = None
    wall0 = time.perf_counter()
    with np.errstate(all='ignore'):          # a diverged run's NaN is reported, not warned
        for k in range(n):
            # the plant's measurement (pose_and_body_twist, Disturbances.measure)
            nu = x[4:] if body_model else list(rotate_to_body(x[3], x[4:], xp))
            eta, nu = disturbances.measure(x[:4], nu)
            # the odometry message and back (frames.odometry_fields, state_from_odometry)
            psi = quaternion_to_yaw(*yaw_to_quaternion(eta[3], xp), xp)
            eta_m = [eta[0], eta[1], eta[2], psi]
            eta_dot_m = rotate_to_world(psi, nu, xp)
            # the reference, shared by all runs, through its message too
            s = sample(first.trajectory, seconds(k * dt_ns))
            eta_d, eta_d_dot, eta_d_ddot = frames.reference_lists_from_fields(
                *frames.reference_fields(s.eta, s.eta_dot, s.eta_ddot))
            # the controller (AdaptiveController.update, ControllerCore.step)
            if last_rate is not None and integrate:
                theta = [th + gap_s * r for th, r in zip(theta, last_rate)]
            e_p, _, tau_law, last_rate = paper_law_values(eta_m, eta_dot_m, eta_d, eta_d_dot,
                                                          eta_d_ddot, theta, lam, k_d, gamma)
            tau = list(rotate_to_body(psi, tau_law, xp)) if rotates else tau_law
            if one:
                log.add(eta_m, eta_d, tau, theta, eta_dot_m, eta_d_dot, eta_d_ddot)
            else:
                summary.add(k, float(t_s[k]), e_p, tau_law)
            if k == steps:
                break
            # the plant's step, with the current over step k
            current = disturbances.current(k) if body_model else no_current
            x = rk4(x, tau, plant, current, h, xp)
            if one:
                if not math.isfinite(sum(x)):     # (a NaN or inf in x; cheaper than 8 checks)
                    raise SimulationDiverged(f'the state became non-finite at t = '
                                             f'{seconds((k + 1) * dt_ns):.2f} s (paper law)')
            elif k % 256 == 0:
                diverged |= ~np.isfinite(np.array(x)).all(axis=0)
        if not one:
            diverged |= ~np.isfinite(np.array(x)).all(axis=0)
    wall = time.perf_counter() - wall0

    law_frame = 'world' if rotates else 'body'
    if one:
        run_log = log.run_log(first, dt_ns, theta, law_frame)
        return BatchResult([summarize(run_log)], diverged, steps, wall,
                           run_log if keep_log else None)
    names = first.controller.law.names
    summaries = [summary.result(i, t_s, theta, names, true_parameters('paper', r.plant),
                                law_frame) for i, r in enumerate(runs)]
    return BatchResult(summaries, diverged, steps, wall)
