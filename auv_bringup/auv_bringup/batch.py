"""Many offline runs of the paper's law at once: parameter sweeps and Monte Carlo over
noise seeds, vectorised over runs in numpy.

A batch is the offline run's closed loop (loop.py) with every quantity held as a stacked
array (entries x runs: the state (8, N), a pose (4, N)), so that one numpy call
evaluates an equation for every axis of every run: the plant (:func:`dynamics.stacked_rk4`,
the per-axis equation of :func:`dynamics.rates`), the disturbances (disturbances.py, each
run's own seeded streams), the odometry round trip (loop.odometry) and the law
(:func:`law.tracking_errors`, :func:`law.paper_law_axis`), with the estimate and
saturation of the ControllerCore (:class:`StackedPaperController`). The reference is the
same for every run, so it is sampled once per step; the summary is
:class:`metrics.Summary`, fed a few hundred steps at a time. A batch of one run is the
offline run itself (floats, the ControllerCore).

Each run's summary equals ``summarize(run_offline(config))`` (test_batch.py, to 1e-9).
What a batch supports, checked with a reason: the paper law with unmodified gradient
adaptation (saturation included), one trajectory and plant model for all runs, and the same
disturbance switches (noise on or off, Gauss-Markov current on or off) for all runs; the
values (masses, damping, mismatch, gains, Gamma, alpha0, currents, noise levels, seeds,
start pose) may differ from run to run. The 6-DOF plant, thrusters and odometry rate or
delay are the offline run's (their equations are written for one vehicle).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable, Sequence

import numpy as np

from auv_adaptive_control.controller_core import WRENCH_OVERFLOW
from auv_adaptive_control.laws import get_law
from auv_adaptive_control.laws.base import AdaptiveController, tracking_errors
from auv_adaptive_control.laws.paper import paper_law_axis
from auv_common.core.frames import cs_to_body, cs_to_world
from auv_common.core.metrics import RunLog, Summary, summarize
from auv_common.core.reference import ReferenceSample
from auv_common.core.timebase import seconds
from auv_sim_plant.config import true_plant
from auv_sim_plant.disturbances import Disturbances
from auv_sim_plant.dynamics import initial_state
from auv_sim_plant.loop import ARRAYS, Loop, WrenchPlant, run_loop
from auv_sim_plant.sampling import OdometryLine

from .offline import reference_of, run_offline
from .scenario import SimConfig, true_parameters

MAX_GAP_NS = AdaptiveController.max_gap_ns   # the estimate does not integrate across more
SUMMARY_BLOCK = 32           # steps of samples handed to the summary at a time (in cache)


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
        if r.config.vehicle_options:
            raise ValueError(f'run {i}: the batch does not simulate '
                             f'{", ".join(r.config.vehicle_options)} (run_offline does)')
        c = r.controller
        if not get_law(c.law_name).vectorised:
            raise ValueError(f'run {i}: the batch simulates the paper law only, got '
                             f'{c.law_name!r} (run_offline simulates every law)')
        if c.adaptation.active:
            raise ValueError(f'run {i}: the batch simulates unmodified adaptation '
                             '(run_offline simulates every mode)')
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


def run_batch(configs: Sequence[SimConfig], keep_log: bool = False) -> BatchResult:
    """Simulate every configuration of ``configs`` (see the module docstring for what
    they may vary in) and summarise each run."""
    runs = [_setup(c) for c in configs]
    check_batchable(runs)
    if keep_log and len(runs) > 1:
        raise ValueError('keep_log is for a batch of one run (logs of many runs are large)')
    if len(runs) == 1:                     # the offline run itself
        log = run_offline(configs[0])
        wall = log.info['wall_time_s']
        summary = summarize(log)
        summary.pop('run')
        return BatchResult([summary], np.zeros(1, dtype=bool), runs[0].plant_cfg.steps, wall,
                           log if keep_log else None)
    return _many_runs(runs)


def _per_run(runs: Sequence[_Run], get: Callable[[_Run], Sequence[float]], size: int
             ) -> np.ndarray:
    """(size, N): entry i of ``get(run)`` for every run."""
    return np.array([[float(v) for v in get(r)[:size]] for r in runs]).T.copy()


class StackedPaperController:
    """ControllerCore.step_values of the paper law with unmodified adaptation, for N runs
    at once ((4, N) states, the reference a ReferenceSample of (4, 1) columns): the
    estimate advanced by the last rate (explicit Euler, frozen across a gap longer than
    the AdaptiveController's), the law's world force turned to the body frame, clipped
    to the limits, and the clipped axes (x and y together: the law's rows are world
    axes) not adapting. A run whose law gives more than the core's overflow guard is
    marked in ``diverged`` (the node would stop commanding it)."""

    def __init__(self, runs: Sequence[_Run], dt_ns: int) -> None:
        def values(get: Callable[[_Run], Sequence[float]], size: int) -> np.ndarray:
            return _per_run(runs, get, size)

        self.lam, self.k_d = values(lambda r: r.controller.law.lam, 4), \
            values(lambda r: r.controller.law.k_d, 4)
        self.limits = values(lambda r: r.controller.saturation, 4)
        gamma = values(lambda r: r.controller.law.gamma, 8)
        theta = values(lambda r: r.controller.law.theta0, 8)
        # regressor columns (m_ii, d_ii) of axis i are parameters 2i and 2i + 1
        self.gamma_m, self.gamma_d = gamma[0::2], gamma[1::2]
        self.theta_m, self.theta_d = theta[0::2], theta[1::2]
        self.rotates = runs[0].controller.inertial_to_body
        self.gap_s = dt_ns / 1e9
        self.integrate = dt_ns <= MAX_GAP_NS     # the step is not a gap the estimate skips
        self.rate_m = self.rate_d = None
        self.diverged = np.zeros(len(runs), dtype=bool)

    @property
    def theta(self) -> np.ndarray:
        theta = np.empty((2 * len(self.theta_m), self.theta_m.shape[1]))
        theta[0::2], theta[1::2] = self.theta_m, self.theta_d
        return theta

    def step(self, k: int, eta: np.ndarray, eta_dot: np.ndarray, ref: ReferenceSample,
             cs: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        if self.rate_m is not None and self.integrate:
            self.theta_m = self.theta_m + self.gap_s * self.rate_m
            self.theta_d = self.theta_d + self.gap_s * self.rate_d
        e_p, e_v = tracking_errors(eta, eta_dot, ref)
        _, tau_law, rate_m, rate_d = paper_law_axis(e_p, e_v, ref.eta_dot, ref.eta_ddot,
                                                    self.theta_m, self.theta_d, self.lam,
                                                    self.k_d, self.gamma_m, self.gamma_d)
        tau = np.array(cs_to_body(*cs, tau_law)) if self.rotates else tau_law
        magnitude = np.abs(tau)
        saturated = magnitude > self.limits
        if saturated.any():         # as ControllerCore, run by run
            # beyond the core's overflow guard the node stops commanding: the run is over
            # (a NaN wrench is not clipped: the state it drives is caught by the plant)
            self.diverged |= (magnitude > WRENCH_OVERFLOW).any(axis=0)
            rows = ~saturated
            rows[:2] &= ~(saturated[0] | saturated[1])
            rate_m, rate_d = np.where(rows, rate_m, 0.0), np.where(rows, rate_d, 0.0)
            tau = np.clip(tau, -self.limits, self.limits)
            tau_law = np.array(cs_to_world(*cs, tau)) if self.rotates else tau
        self.rate_m, self.rate_d = rate_m, rate_d
        # for the summary: the tracking error and the law's force of the command sent
        self.error, self.force = e_p, tau_law
        return tau


class _SummaryRecorder:
    """The samples of a batch, a block of steps at a time, into :class:`metrics.Summary`:
    the tracking error and the law's force of each step's command, as the controller
    found them (RunLog.errors and RunLog.law_force of the same numbers)."""

    def __init__(self, controller: StackedPaperController, n_runs: int, dt_ns: int,
                 steps: int) -> None:
        self.summary, self.controller = Summary(n_runs), controller
        self.dt_ns, self.last = dt_ns, steps
        self.error = np.empty((SUMMARY_BLOCK, 4, n_runs))
        self.force = np.empty((SUMMARY_BLOCK, 4, n_runs))
        self.row = self.k0 = 0

    def add(self, k: int, eta, eta_dot, ref, tau) -> None:
        row = self.row
        self.error[row], self.force[row] = self.controller.error, self.controller.force
        self.row = row + 1
        if self.row == SUMMARY_BLOCK or k == self.last:
            self.flush()

    def flush(self) -> None:
        n = self.row
        t = np.arange(self.k0, self.k0 + n, dtype=np.int64) * self.dt_ns / 1e9
        with np.errstate(all='ignore'):          # a diverged run's NaN is reported, not warned
            self.summary.add(t, self.error[:n], self.force[:n])
        self.k0 += n
        self.row = 0


def _many_runs(runs: Sequence[_Run]) -> BatchResult:
    """Every run at once: the offline run's loop on stacked arrays (numpy's cost per
    call, not per number, is what a step of a batch of a thousand runs spends)."""
    first, n_runs = runs[0], len(runs)
    dt_ns, steps = first.plant_cfg.dt_ns, first.plant_cfg.steps
    plant_values = SimpleNamespace(
        model=first.plant.model, **{name: _per_run(runs, lambda r: getattr(r.plant, name), 4)
                                    for name in ('mass', 'damping_linear', 'damping_quadratic')})
    x0 = _per_run(runs, lambda r: initial_state(r.plant, r.plant_cfg.initial_pose,
                                                r.plant_cfg.initial_twist), 8)
    plant = WrenchPlant(x0, plant_values, dt_ns, ARRAYS)
    disturbances = Disturbances([r.plant_cfg.disturbances for r in runs],
                                [r.plant_cfg.plant.current for r in runs], seconds(dt_ns))
    controller = StackedPaperController(runs, dt_ns)
    # the reference, the same for all runs, as the controller receives it: (4, 1) columns
    reference = reference_of(first.trajectory, dt_ns, steps)
    references = [ReferenceSample(*(np.array(v)[:, None] for v in reference(k)))
                  for k in range(steps + 1)]
    law_frame = 'world' if controller.rotates else 'body'
    recorder = _SummaryRecorder(controller, n_runs, dt_ns, steps)
    loop = Loop(steps=steps, plant=plant, disturbances=disturbances,
                reference=references.__getitem__, controller=controller, record=recorder.add,
                line=OdometryLine(), xp=ARRAYS, idle=np.zeros((4, n_runs)))
    wall0 = time.perf_counter()
    with np.errstate(all='ignore'):          # a diverged run's NaN is reported, not warned
        run_loop(loop)
    plant.check()
    wall = time.perf_counter() - wall0
    summaries = recorder.summary.results(controller.theta, first.controller.law.names,
                                         [true_parameters('paper', r.plant) for r in runs],
                                         law_frame)
    return BatchResult(summaries, plant.diverged | controller.diverged, steps, wall)
