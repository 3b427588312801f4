"""The three cores in one process, no DDS: the same step-by-step exchange as a lockstep
run over DDS, through the same wire conversions, hence the same numbers.

One run of the closed loop (loop.py) on plain floats, with the controller the node runs
(ControllerCore.step_values: every law, saturation, modified adaptation, the overflow
guard). Disturbances are applied as plant_node applies them: the mismatched true plant
is integrated, the current over step k is ``current(k)``, and one measurement is drawn
per state (the logged pose is the measured one).

Vehicles as people have them run through the same loop: the 6-DOF body plant
(``plant`` body6: roll and pitch logged, left to the vehicle's own righting moment),
thrusters in the loop (allocation and the thruster model) and odometry at a sensor's
rate and delay (sampling.py: the controller answers each sample when it arrives, with
the reference at the sample's time, and its command is held until the next one), and
the controller at its own rate (``control_rate``, a whole number of plant steps: each
sample that arrives updates the estimate and becomes the newest state; every control
period a command is computed from it, predicted to that step as controller_node
predicts it, with the reference at that step, and held until the next). The log then
holds the measurement at every plant step: the error the vehicle has, not only the one
the controller saw."""
from __future__ import annotations

import time
from itertools import chain

import numpy as np

from auv_adaptive_control.controller_core import ControllerCore
from auv_adaptive_control.prediction import NominalModel, StatePredictor
from auv_common.core import frames
from auv_common.core.metrics import RunLog
from auv_common.core.timebase import seconds
from auv_sim_plant.config import make_disturbances, true_plant
from auv_sim_plant.dynamics import initial_state
from auv_sim_plant.loop import (
    Loop,
    SimulationDiverged,
    VehiclePlant,
    WrenchPlant,
    no_cyclic_gc,
    run_loop,
)
from auv_sim_plant.sampling import OdometryLine, steps_of
from auv_sim_plant.vehicle import Body6Run, Thrusters
from auv_trajectory.trajectories import sample_values, sample_values_at

from .scenario import SimConfig, true_parameters

__all__ = ['ENGINES', 'SimulationDiverged', 'run_closed_loop', 'run_offline']

# one engine: the names of the engines it replaced are accepted for the same run
ENGINES = ('auto', 'general', 'lean')


def run_offline(config: SimConfig, engine: str = 'auto') -> RunLog:
    """Simulate ``config`` and return samples k = 0..N (t_N = duration)."""
    if engine not in ENGINES:
        raise ValueError(f'engine must be one of {", ".join(ENGINES)}, got {engine!r}')
    traj, plant_cfg, ctrl_cfg = config.cores()
    dt_ns = plant_cfg.dt_ns
    if traj.dt_ns != dt_ns:
        raise ValueError(f'trajectory dt ({traj.dt_ns} ns) must equal the plant dt '
                         f'({dt_ns} ns) for the offline run')
    return run_closed_loop(
        ctrl_cfg, plant_cfg,
        lambda: reference_table(traj.trajectory, dt_ns, plant_cfg.steps),
        true_parameters(config.law, true_plant(plant_cfg)), label=f' ({config.law} law)')


def run_closed_loop(ctrl_cfg, plant_cfg, reference, theta_true, label: str = '') -> RunLog:
    """The closed loop of the controller ``ctrl_cfg`` on the plant ``plant_cfg`` (its
    vehicle, thrusters, disturbances, odometry rate and delay, start and duration),
    following ``reference()``: the (step -> reference, arrays) of
    :func:`reference_table`, made while the collector rests. ``theta_true``: the true
    parameters the log carries."""
    dt_ns = plant_cfg.dt_ns
    plant = true_plant(plant_cfg)
    ctrl = _CoreController(ControllerCore(ctrl_cfg), dt_ns, label)
    if ctrl_cfg.control_rate > 0.0:
        ctrl = _RateController(ctrl, seconds(dt_ns))
    x0 = plant_cfg.initial_pose, plant_cfg.initial_twist
    vehicle = VehiclePlant(
        Thrusters(*plant_cfg.thrusters) if plant_cfg.thrusters else None,
        Body6Run(plant_cfg.vehicle, *x0) if plant_cfg.vehicle else None,
        WrenchPlant(initial_state(plant, *x0).tolist(), plant, dt_ns, label=label),
        dt_ns, label, ctrl)
    with no_cyclic_gc():        # set-up, loop and log: none of them makes a cycle
        reference_step, reference_arrays = reference()
        recorder = _RunRecorder(ctrl.core, vehicle, reference_arrays)
        loop = Loop(steps=plant_cfg.steps,
                    # the wrench plant itself when it is alone: one call less per step
                    plant=vehicle.four if vehicle.thrusters is None and vehicle.body6 is None
                    else vehicle, disturbances=make_disturbances(plant_cfg),
                    reference=reference_step, controller=ctrl, record=recorder.add,
                    line=OdometryLine(plant_cfg.odom_every, plant_cfg.odom_delay_steps),
                    idle=[0.0] * 4,
                    tick=ctrl.tick if isinstance(ctrl, _RateController) else None)
        wall0 = time.perf_counter()
        run_loop(loop)
        wall = time.perf_counter() - wall0
        n = plant_cfg.steps + 1
        log = recorder.run_log(dt_ns, theta_true,
                               {'wall_time_s': wall, 'steps_per_s': n / wall if wall > 0
                                else None, 'engine': 'offline'})
        del loop, recorder, reference_step      # their objects freed while the collector rests
    return log


def reference_of(trajectory, dt_ns: int, steps: int | None = None):
    """Step -> (eta_d, eta_d', eta_d'') as the controller receives them (through the
    wire conversions of the reference message), float lists: sampled when asked, or with
    ``steps`` looked up in :func:`reference_table`."""
    if steps is not None:
        return reference_table(trajectory, dt_ns, steps)[0]

    def reference(k: int):
        return frames.reference_lists_received(*sample_values(trajectory, seconds(k * dt_ns)))
    return reference


def reference_table(trajectory, dt_ns: int, steps: int):
    """The reference of steps 0..steps, computed before the loop: (the step -> samples
    lookup of :func:`reference_of`, the same samples as three (steps + 1, 4) arrays). At
    once where the trajectory allows it (its float path's expressions on arrays:
    sample_values_at), else step by step."""
    # seconds(k * dt_ns) of every step: the same integer products and division
    at_once = sample_values_at(trajectory, np.arange(steps + 1, dtype=np.int64) * dt_ns / 1e9)
    if at_once is not None:
        arrays = frames.reference_arrays_received(*at_once)
        rows = list(zip(*(a.tolist() for a in arrays)))
    else:
        each = reference_of(trajectory, dt_ns)
        rows = [each(k) for k in range(steps + 1)]
        arrays = tuple(np.array(column) for column in zip(*rows))
    return rows.__getitem__, arrays


class _CoreController:
    """The ControllerCore as the controller node drives it (step_values); an update it
    rejects (non-finite or overflowing: the node stops commanding) ends the run."""

    def __init__(self, core: ControllerCore, dt_ns: int, label: str) -> None:
        self.core, self.dt_ns, self.label = core, dt_ns, label
        self.commanded = False          # a new command since the plant last stepped

    def step(self, k: int, eta, eta_dot, ref, cos_sin=None) -> list[float]:
        self.commanded = True
        tau = self.core.step_values(k * self.dt_ns, eta, eta_dot, ref, cos_sin)
        if tau is None:
            raise SimulationDiverged(f'the controller stopped at t = '
                                     f'{seconds(k * self.dt_ns):.2f} s{self.label}: '
                                     f'{self.core.fault}')
        return tau


class _RateController:
    """The controller at its own rate, as controller_node's timer runs it: each sample
    that arrives updates the estimate and becomes the newest state; every control period
    (a whole number of plant steps) a command is computed from that state predicted to
    the step, with the reference at the step, and held until the next."""

    def __init__(self, inner: _CoreController, h: float) -> None:
        cfg = inner.core.config
        self.inner, self.core, self.dt_ns = inner, inner.core, inner.dt_ns
        self.every = steps_of('the control period 1/control_rate', 1.0 / cfg.control_rate, h)
        self.predictor = StatePredictor(NominalModel(
            cfg.nominal_mass, cfg.nominal_damping_linear, cfg.nominal_damping_quadratic),
            cfg.max_prediction)
        self.compensate = cfg.odom_delay_compensation
        self.tau = [0.0] * 4            # until the first command
        self.commanded = False          # a new command since the plant last stepped

    def step(self, k: int, eta, eta_dot, ref, cos_sin=None) -> list[float]:
        self.inner.step(k, eta, eta_dot, ref, cos_sin)     # the estimate adapts here only
        self.predictor.set_sample(k * self.dt_ns, list(eta), list(eta_dot))
        return self.tau

    def tick(self, k: int, ref, tau):
        """The command in force after step ``k``'s sample (a new one every period)."""
        p = self.predictor
        if k % self.every or p.sample is None:
            return tau
        t_ns = k * self.dt_ns
        state = p.predict(t_ns) if self.compensate else p.sample[1:]
        out = self.core.command_values(t_ns, *state, ref)
        if out is None:
            raise SimulationDiverged(f'the controller stopped at t = {seconds(t_ns):.2f} s'
                                     f'{self.inner.label}: {self.core.fault}')
        p.record_command(t_ns, out)
        self.tau, self.commanded = out, True
        return out


class _RunRecorder:
    """Every sample of one run, for its RunLog; the reference comes from
    ``reference_arrays``, the reference of every step (the loop records the reference of
    step k at sample k)."""

    def __init__(self, core: ControllerCore, vehicle: VehiclePlant,
                 reference_arrays: tuple) -> None:
        self.core, self.vehicle, self.reference_arrays = core, vehicle, reference_arrays
        self.rows: list[tuple] = []
        self.attitude: list | None = [] if vehicle.body6 is not None else None

    def add(self, k: int, eta, eta_dot, ref, tau) -> None:
        # the estimate used at sample k: replaced by each update, never changed in place
        self.rows.append((eta, eta_dot, tau, self.core.theta_values))
        if self.attitude is not None:
            self.attitude.append(self.vehicle.attitude)

    def run_log(self, dt_ns: int, theta_true, info: dict) -> RunLog:
        # the rows' numbers through one flat iterator into one (samples, columns) array,
        # several times faster than np.array on lists of lists or a pass per column
        n, widths = len(self.rows), [len(v) for v in self.rows[0]]
        flat = np.fromiter(chain.from_iterable(chain.from_iterable(self.rows)), dtype=float,
                           count=n * sum(widths)).reshape(n, sum(widths))
        edges = np.cumsum([0, *widths])
        eta, eta_dot, tau, theta = (np.ascontiguousarray(flat[:, a:b])
                                    for a, b in zip(edges[:-1], edges[1:]))
        eta_d, eta_d_dot, eta_d_ddot = (np.ascontiguousarray(a[:n])
                                        for a in self.reference_arrays)
        return RunLog(t_ns=np.arange(len(eta), dtype=np.int64) * dt_ns, eta=eta, eta_d=eta_d,
                      tau_body=tau, theta_hat=theta, names=self.core.names,
                      theta_true=theta_true, law_frame=self.core.law_frame, info=info,
                      eta_dot=eta_dot, eta_d_dot=eta_d_dot, eta_d_ddot=eta_d_ddot,
                      attitude=None if self.attitude is None else np.array(self.attitude))
