"""Many offline runs of the paper's law at once: parameter sweeps and Monte Carlo over
noise seeds, vectorised over runs in numpy.

The equations are the ones every other run uses. Many runs are held as stacked arrays
(entries x runs: the state (8, N), a pose (4, N)) so that one numpy call evaluates an
equation for every axis of every run: :func:`dynamics.stacked_rk4` (with
:func:`dynamics.damped_acceleration`, the per-axis equation of :func:`dynamics.rates`),
:func:`law.tracking_errors` and :func:`law.paper_law_axis` (the per-axis equation of
:func:`law.paper_law_values`), the quaternion round trip of the odometry message
(frames), the measurement noise and Gauss-Markov current drawn from the same seeded
streams as disturbances.py (the same numbers: a block of draws equals the draws one at
a time). The reference is the same for every run, so it is sampled once per step. A
batch of one run works on plain floats with the float forms (``rk4``,
``paper_law_values``): the fastest way through one run of a supported configuration.

Each run's summary equals ``summarize(run_offline(config))`` (test_batch.py, to 1e-9).
What a batch supports, checked with a reason: the paper law with unmodified gradient
adaptation (saturation included), one trajectory and plant model for all runs, and the same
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

from auv_common.core import frames
from auv_adaptive_control.controller_core import paper_law_rows
from auv_common.core.frames import (ARRAY_MATH, cs_to_body, cs_to_world, quaternion_to_yaw,
                                    rotate_to_body, rotate_to_world, yaw_to_quaternion)
from auv_adaptive_control.law import (AdaptiveController, paper_law_axis, paper_law_values,
                                      tracking_errors)
from auv_adaptive_control.laws import get_law
from auv_common.core.metrics import (AXES, RMS_AFTER_S, SETTLE_THRESHOLDS, TAU_SAMPLE_S, RunLog,
                                     summarize)
from auv_common.core.reference import ReferenceSample
from auv_common.core.timebase import seconds
from auv_trajectory.trajectories import sample_values

from .config import true_plant
from .disturbances import gm_coefficients, gm_step, random_streams
from .dynamics import initial_state, rk4, stacked_rk4
from .offline import SimulationDiverged
from .scenario import SimConfig, true_parameters

DRAW_BLOCK = 64              # steps of noise and current drawn per generator call
TRANSPOSE_RUNS = 128         # runs per slice of the step-major copy of a block
MAX_GAP_NS = AdaptiveController.max_gap_ns   # the estimate does not integrate across more
NO_CURRENT = (0.0, 0.0, 0.0)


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
    for i, c in enumerate(configs):
        if c.vehicle_options:
            return (f'run {i}: the batch does not simulate {", ".join(c.vehicle_options)} '
                    '(the general engine of run_offline does)')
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
        if not get_law(c.law_name).vectorised:
            raise ValueError(f'run {i}: the batch simulates the paper law only, got '
                             f'{c.law_name!r} (the general engine of run_offline does)')
        if c.adaptation.active:
            raise ValueError(f'run {i}: the batch simulates unmodified adaptation '
                             '(the general engine of run_offline does)')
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
    per step a list of ``width`` floats (one run) or a (width, N) array (a view into a
    buffer that the next block overwrites: use it within the step)."""

    def __init__(self, generators: list[np.random.Generator], width: int) -> None:
        self._gens = generators
        self._one = len(generators) == 1
        # each run's block as its generator fills it, and the same numbers step-major
        self._drawn = np.empty((len(generators), DRAW_BLOCK, width))
        self._by_step = np.empty((DRAW_BLOCK, width, len(generators)))
        self._floats: list[list[float]] = []
        self._row = DRAW_BLOCK

    def next(self) -> list:
        if self._row == DRAW_BLOCK:
            self._draw_block()
        row = self._row
        self._row += 1
        return self._floats[row] if self._one else self._by_step[row]

    def _draw_block(self) -> None:
        for generator, out in zip(self._gens, self._drawn):
            generator.standard_normal(out=out)     # the draws of DRAW_BLOCK steps in order
        if self._one:
            self._floats = self._drawn[0].tolist()
        else:
            # transposed in slices of runs that stay in cache (a whole-block transpose
            # of (runs, block, width) costs more than drawing the numbers)
            for j in range(0, len(self._gens), TRANSPOSE_RUNS):
                np.copyto(self._by_step[:, :, j:j + TRANSPOSE_RUNS],
                          self._drawn[j:j + TRANSPOSE_RUNS].transpose(1, 2, 0))
        self._row = 0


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

    def add(self, k: int, t_s: float, err: np.ndarray, tau: np.ndarray) -> None:
        e, f = np.abs(err), tau
        for label, thr in self.thresholds.items():
            np.putmask(self.last_above[label], e >= thr, k)
        if t_s >= RMS_AFTER_S:
            self.sq_late += e * e
            np.maximum(self.max_late, e, out=self.max_late)
            self.late += 1
        np.maximum(self.peak_tau, np.abs(f), out=self.peak_tau)
        if abs(t_s - TAU_SAMPLE_S) <= 1e-9:
            self.tau_20 = f.copy()
        self.err, self.tau = e, f

    def results(self, t_s: np.ndarray, theta: np.ndarray, names, theta_true: list,
                law_frame: str) -> list[dict[str, Any]]:
        """Every run's summary: ``theta`` (P, N) the final estimates, ``theta_true`` a
        list of each run's true parameters."""
        def axes(values: np.ndarray | None) -> list[dict[str, float | None]]:
            """(4, N) -> N dicts by axis (all None without values)."""
            if values is None:
                return [dict.fromkeys(AXES)] * len(theta_true)
            return [dict(zip(AXES, run)) for run in values.T.tolist()]

        t_list = t_s.tolist()

        def settle(label: str) -> list[dict[str, float | None]]:
            # never above: 0; above at the last sample: not settled (None)
            return [{a: 0.0 if k < 0 else None if k == self.steps else t_list[k]
                     for a, k in zip(AXES, run)} for run in self.last_above[label].T.tolist()]

        late = self.late > 0
        columns = {
            'settle_time_s': [dict(zip(SETTLE_THRESHOLDS, per_label)) for per_label in
                              zip(*(settle(label) for label in SETTLE_THRESHOLDS))],
            'rms_error_after_50s': axes(np.sqrt(self.sq_late / self.late) if late else None),
            'max_abs_error_after_50s': axes(self.max_late if late else None),
            'final_abs_error': axes(self.err),
            'peak_abs_tau': axes(self.peak_tau),
            'tau_at_20s': axes(self.tau_20),
            'tau_final': axes(self.tau),
            'alpha_hat_final': [dict(zip(names, run)) for run in theta.T.tolist()],
            'alpha_true': [dict(zip(names, map(float, run))) for run in theta_true],
        }
        fixed = {'tau_frame': law_frame, 'samples': self.steps + 1,
                 'duration_s': float(t_s[-1] - t_s[0])}
        keys = ('settle_time_s', 'rms_error_after_50s', 'max_abs_error_after_50s',
                'final_abs_error', 'peak_abs_tau', 'tau_at_20s', 'tau_final', 'tau_frame',
                'alpha_hat_final', 'alpha_true', 'samples', 'duration_s')
        return [{k: fixed[k] if k in fixed else columns[k][i] for k in keys}
                for i in range(len(theta_true))]


class _BatchDisturbances:
    """disturbances.Disturbances for every run at once: the same seeded streams, the same
    draws in the same order (measurement noise once per state, the Gauss-Markov current
    once per step after the first). One run: float lists; more: stacked arrays, (4, N)
    for a pose or twist and (3, N) for the current."""

    def __init__(self, runs: Sequence[_Run], h: float) -> None:
        dist = [r.plant_cfg.disturbances for r in runs]
        self._one = len(runs) == 1

        def values(get: Callable[[_Run], Sequence[float]], size: int) -> Any:
            stacked = _per_run(runs, get, size)
            return stacked[:, 0].tolist() if self._one else stacked

        self.noisy, self.gauss_markov = dist[0].noisy, dist[0].gauss_markov
        streams = [random_streams(d.seed) for d in dist]
        self._noise = _Streams([s[1] for s in streams], 8) if self.noisy else None
        self._pose_std = values(lambda r: r.plant_cfg.disturbances.noise_pose_std, 4)
        self._twist_std = values(lambda r: r.plant_cfg.disturbances.noise_twist_std, 4)
        self._mean = values(lambda r: r.plant_cfg.plant.current, 3)
        self._current = self._mean
        if self.gauss_markov:
            def a_b_sigma(r: _Run) -> tuple[float, float, float]:
                d = r.plant_cfg.disturbances
                return (*gm_coefficients(d.current_gm_time_constant, d.current_gm_sigma, h),
                        d.current_gm_sigma)

            self._a, self._b, sigma = values(a_b_sigma, 3)
            first = np.array([s[0].standard_normal(3) for s in streams]).T   # as in __init__
            if self._one:
                self._current = [m + sigma * w for m, w in zip(self._mean, first[:, 0])]
            else:
                self._current = self._mean + sigma * first
            self._current_noise = _Streams([s[0] for s in streams], 3)

    def measure(self, eta, nu) -> tuple:
        if not self.noisy:
            return eta, nu
        w = self._noise.next()
        if self._one:
            return ([eta[i] + self._pose_std[i] * w[i] for i in range(4)],
                    [nu[i] + self._twist_std[i] * w[4 + i] for i in range(4)])
        return eta + self._pose_std * w[:4], nu + self._twist_std * w[4:]

    def current(self, k: int):
        """The world current over step k (steps taken in order, as the plant takes them)."""
        if self.gauss_markov and k > 0:
            w = self._current_noise.next()
            if self._one:
                self._current = [gm_step(c, m, self._a, self._b, w_i)
                                 for c, m, w_i in zip(self._current, self._mean, w)]
            else:
                self._current = gm_step(self._current, self._mean, self._a, self._b, w)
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
    if keep_log and len(runs) > 1:
        raise ValueError('keep_log is for a batch of one run (logs of many runs are large)')
    return _one_run(runs[0], keep_log) if len(runs) == 1 else _many_runs(runs)


@dataclass(frozen=True)
class _Common:
    """What every run of a batch shares: steps, model, reference, frame of the law."""

    dt_ns: int
    steps: int
    h: float                         # the step in seconds
    body_model: bool
    rotates: bool                    # the paper law's force is world-frame: to the body
    integrate: bool                  # the step is not a gap the estimate freezes across

    @classmethod
    def of(cls, first: _Run) -> '_Common':
        dt_ns = first.plant_cfg.dt_ns
        return cls(dt_ns, first.plant_cfg.steps, seconds(dt_ns), first.plant.model == 'body',
                   first.controller.inertial_to_body, dt_ns <= MAX_GAP_NS)

    @property
    def law_frame(self) -> str:
        return 'world' if self.rotates else 'body'

    def reference(self, trajectory, k: int) -> tuple[list[float], list[float], list[float]]:
        """The reference at step k, through its message (as the controller sees it)."""
        return frames.reference_lists_from_fields(
            *frames.reference_fields(*sample_values(trajectory, seconds(k * self.dt_ns))))


def _per_run(runs: Sequence[_Run], get: Callable[[_Run], Sequence[float]], size: int
             ) -> np.ndarray:
    """(size, N): entry i of ``get(run)`` for every run."""
    return np.array([[float(v) for v in get(r)[:size]] for r in runs]).T.copy()


def _plant_of(runs: Sequence[_Run], values: Callable) -> SimpleNamespace:
    return SimpleNamespace(model=runs[0].plant.model,
                           mass=values(lambda r: r.plant.mass, 4),
                           damping_linear=values(lambda r: r.plant.damping_linear, 4),
                           damping_quadratic=values(lambda r: r.plant.damping_quadratic, 4))


def _initial_state(r: _Run) -> np.ndarray:
    return initial_state(r.plant, r.plant_cfg.initial_pose, r.plant_cfg.initial_twist)


def _one_run(run: _Run, keep_log: bool) -> BatchResult:
    """A batch of one run, on floats: the lean engine of run_offline."""
    common = _Common.of(run)
    steps, h, law = common.steps, common.h, run.controller.law

    def floats(get: Callable[[_Run], Sequence[float]], size: int) -> list[float]:
        return [float(v) for v in get(run)[:size]]

    plant = _plant_of([run], floats)
    x = _initial_state(run).tolist()
    lam, k_d, gamma, theta = list(law.lam), list(law.k_d), list(law.gamma), list(law.theta0)
    limits = list(run.controller.saturation)
    disturbances = _BatchDisturbances([run], h)
    log = _OneRunLog(keep_log)
    gap_s = common.dt_ns / 1e9
    last_rate: list | None = None
    wall0 = time.perf_counter()
    for k in range(steps + 1):
        # the plant's measurement (pose_and_body_twist, Disturbances.measure)
        nu = x[4:] if common.body_model else list(rotate_to_body(x[3], x[4:]))
        eta, nu = disturbances.measure(x[:4], nu)
        # the odometry message and back (frames.odometry_fields, state_from_odometry)
        psi = quaternion_to_yaw(*yaw_to_quaternion(eta[3]))
        eta_m = [eta[0], eta[1], eta[2], psi]
        eta_dot_m = rotate_to_world(psi, nu)
        eta_d, eta_d_dot, eta_d_ddot = common.reference(run.trajectory, k)
        # the controller (AdaptiveController.update, ControllerCore.step)
        if last_rate is not None and common.integrate:
            theta = [th + gap_s * r for th, r in zip(theta, last_rate)]
        _, _, tau_law, last_rate = paper_law_values(eta_m, eta_dot_m, eta_d, eta_d_dot,
                                                    eta_d_ddot, theta, lam, k_d, gamma)
        tau = list(rotate_to_body(psi, tau_law)) if common.rotates else tau_law
        # saturation (ControllerCore.step_values): clipped axes stop adapting
        rows = paper_law_rows([abs(t) > lim for t, lim in zip(tau, limits)])
        if rows is not None:
            last_rate = [r if rows[i // 2] else 0.0 for i, r in enumerate(last_rate)]
            tau = [min(max(t, -lim), lim) for t, lim in zip(tau, limits)]
        log.add(eta_m, eta_d, tau, theta, eta_dot_m, eta_d_dot, eta_d_ddot)
        if k == steps:
            break
        # the plant's step, with the current over step k
        current = disturbances.current(k) if common.body_model else NO_CURRENT
        try:
            x = rk4(x, tau, plant, current, h)
        except (ValueError, OverflowError):       # math.cos(inf) in a diverging step
            x = [math.nan]
        if not math.isfinite(sum(x)):             # (a NaN or inf in x; cheaper than 8 checks)
            raise SimulationDiverged(f'the state became non-finite at t = '
                                     f'{seconds((k + 1) * common.dt_ns):.2f} s (paper law)')
    wall = time.perf_counter() - wall0
    run_log = log.run_log(run, common.dt_ns, theta, common.law_frame)
    return BatchResult([summarize(run_log)], np.zeros(1, dtype=bool), steps, wall,
                       run_log if keep_log else None)


def _many_runs(runs: Sequence[_Run]) -> BatchResult:
    """Every run at once: each quantity a stacked array, (entries, N), so that one numpy
    call evaluates an equation for every axis of every run (numpy's cost per call, not
    per number, is what a step of a batch of a thousand runs spends)."""
    first, n_runs = runs[0], len(runs)
    common = _Common.of(first)
    steps, h = common.steps, common.h
    xp = ARRAY_MATH

    def values(get: Callable[[_Run], Sequence[float]], size: int) -> np.ndarray:
        return _per_run(runs, get, size)

    plant = _plant_of(runs, values)
    x = values(_initial_state, 8)
    lam, k_d = values(lambda r: r.controller.law.lam, 4), values(lambda r: r.controller.law.k_d, 4)
    limits = values(lambda r: r.controller.saturation, 4)
    gamma = values(lambda r: r.controller.law.gamma, 8)
    theta = values(lambda r: r.controller.law.theta0, 8)
    # regressor columns (m_ii, d_ii) of axis i are parameters 2i and 2i + 1
    gamma_m, gamma_d, theta_m, theta_d = gamma[0::2], gamma[1::2], theta[0::2], theta[1::2]
    disturbances = _BatchDisturbances(runs, h)
    # (steps + 1, 3, 4, 1): eta_d, eta_d', eta_d'' as columns, the same for all runs
    reference = np.array([common.reference(first.trajectory, k)
                          for k in range(steps + 1)])[..., None]
    references = [ReferenceSample(*r) for r in reference]
    t_s = np.arange(steps + 1) * h
    summary = _Summary(n_runs, steps)
    diverged = np.zeros(n_runs, dtype=bool)
    gap_s = common.dt_ns / 1e9
    rate_m = rate_d = None
    wall0 = time.perf_counter()
    with np.errstate(all='ignore'):          # a diverged run's NaN is reported, not warned
        for k, ref in enumerate(references):     # the steps of _one_run, stacked
            # cos and sin of the true and of the measured yaw, each used twice
            true_cs = xp.cos(x[3]), xp.sin(x[3])
            nu = x[4:] if common.body_model else np.array(cs_to_body(*true_cs, x[4:]))
            eta, nu = disturbances.measure(x[:4], nu)
            psi = quaternion_to_yaw(*yaw_to_quaternion(eta[3], xp), xp)
            eta_m = np.concatenate((eta[:3], psi[None]))
            measured_cs = xp.cos(psi), xp.sin(psi)
            eta_dot_m = np.array(cs_to_world(*measured_cs, nu))
            if rate_m is not None and common.integrate:
                theta_m, theta_d = theta_m + gap_s * rate_m, theta_d + gap_s * rate_d
            e_p, e_v = tracking_errors(eta_m, eta_dot_m, ref)
            _, tau_law, rate_m, rate_d = paper_law_axis(e_p, e_v, ref.eta_dot, ref.eta_ddot,
                                                        theta_m, theta_d, lam, k_d,
                                                        gamma_m, gamma_d)
            tau = np.array(cs_to_body(*measured_cs, tau_law)) if common.rotates else tau_law
            saturated = np.abs(tau) > limits
            if saturated.any():         # as in _one_run, run by run
                rows = ~saturated
                rows[:2] &= ~(saturated[0] | saturated[1])
                rate_m, rate_d = np.where(rows, rate_m, 0.0), np.where(rows, rate_d, 0.0)
                tau = np.clip(tau, -limits, limits)
                tau_law = np.array(cs_to_world(*measured_cs, tau)) if common.rotates else tau
            summary.add(k, float(t_s[k]), e_p, tau_law)
            if k == steps:
                break
            current = disturbances.current(k) if common.body_model else NO_CURRENT
            x = stacked_rk4(x, tau, plant, current, h, xp, true_cs)
            if k % 256 == 0:
                diverged |= ~np.isfinite(x).all(axis=0)
        diverged |= ~np.isfinite(x).all(axis=0)
    wall = time.perf_counter() - wall0
    theta = np.empty((8, n_runs))
    theta[0::2], theta[1::2] = theta_m, theta_d
    summaries = summary.results(t_s, theta, first.controller.law.names,
                                [true_parameters('paper', r.plant) for r in runs],
                                common.law_frame)
    return BatchResult(summaries, diverged, steps, wall)
