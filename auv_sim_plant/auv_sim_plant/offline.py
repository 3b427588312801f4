"""The three cores in one process, no DDS: the same step-by-step exchange as a lockstep
run over DDS, through the same wire conversions, hence the same numbers.

Disturbances are applied as plant_node applies them: the mismatched true plant is
integrated, the current over step k is ``current(k)``, and one measurement is drawn per
state (the logged pose is the measured one).

Two engines give the same numbers: ``general`` drives the ControllerCore exactly as the
node does (every law and option); ``lean`` (auv_sim_plant.batch, a batch of one run)
evaluates the same equations on plain floats for the paper law without saturation or
modified adaptation, 2-3x faster, and its RunLog is bit-identical (test_batch.py).
``auto`` takes the lean engine where it applies."""
from __future__ import annotations

import time

import numpy as np

from auv_adaptive_control import frames
from auv_adaptive_control.controller_core import ControllerCore
from auv_adaptive_control.metrics import RunLog
from auv_adaptive_control.timebase import seconds
from auv_trajectory.trajectories import sample

from .config import make_disturbances, true_plant
from .dynamics import initial_state, pose_and_body_twist, rk4_step
from .scenario import SimConfig, true_parameters


ENGINES = ('auto', 'general', 'lean')


def run_offline(config: SimConfig, engine: str = 'auto') -> RunLog:
    """Simulate ``config`` and return samples k = 0..N (t_N = duration)."""
    if engine not in ENGINES:
        raise ValueError(f'engine must be one of {", ".join(ENGINES)}, got {engine!r}')
    if engine != 'general':
        from .batch import run_batch, unsupported   # batch imports this module
        reason = unsupported([config])
        if reason is None:
            result = run_batch([config], keep_log=True)
            log = result.log
            log.info = {'wall_time_s': result.wall_time_s,
                        'steps_per_s': result.run_steps_per_s or None, 'engine': 'lean'}
            return log
        if engine == 'lean':
            raise ValueError(f'the lean engine does not simulate this configuration: {reason}')
    traj, plant_cfg, ctrl_cfg = config.cores()
    plant, dt_ns = true_plant(plant_cfg), plant_cfg.dt_ns
    disturbances = make_disturbances(plant_cfg)
    if traj.dt_ns != dt_ns:
        raise ValueError(f'trajectory dt ({traj.dt_ns} ns) must equal the plant dt '
                         f'({dt_ns} ns) for the offline run')
    steps = plant_cfg.steps
    ctrl = ControllerCore(ctrl_cfg)
    x = initial_state(plant, plant_cfg.initial_pose, plant_cfg.initial_twist)
    n = steps + 1
    t_ns = np.arange(n, dtype=np.int64) * dt_ns
    eta_log, eta_d_log = np.zeros((n, 4)), np.zeros((n, 4))
    eta_dot_log, eta_d_dot_log, eta_d_ddot_log = (np.zeros((n, 4)) for _ in range(3))
    tau_log, theta_log = np.zeros((n, 4)), np.zeros((n, len(ctrl.names)))
    h = seconds(dt_ns)
    wall0 = time.perf_counter()
    for k in range(n):
        eta, nu = disturbances.measure(*pose_and_body_twist(x, plant))
        eta_m, eta_dot_m = frames.state_from_odometry(*frames.odometry_fields(eta, nu))
        s = sample(traj.trajectory, seconds(k * dt_ns))
        eta_d, eta_d_dot, eta_d_ddot = frames.reference_from_fields(
            *frames.reference_fields(s.eta, s.eta_dot, s.eta_ddot))
        ref = type(s)(eta_d, eta_d_dot, eta_d_ddot)
        tau = ctrl.step(k * dt_ns, eta_m, eta_dot_m, ref)
        eta_log[k], eta_d_log[k], tau_log[k], theta_log[k] = eta_m, eta_d, tau, ctrl.theta_hat
        eta_dot_log[k], eta_d_dot_log[k], eta_d_ddot_log[k] = eta_dot_m, eta_d_dot, eta_d_ddot
        if k < steps:
            x = rk4_step(x, tau, plant, h, current=disturbances.current(k))
            if not np.all(np.isfinite(x)):
                raise SimulationDiverged(f'the state became non-finite at t = '
                                         f'{seconds((k + 1) * dt_ns):.2f} s ({config.law} law)')
    wall = time.perf_counter() - wall0
    return RunLog(t_ns=t_ns, eta=eta_log, eta_d=eta_d_log, tau_body=tau_log,
                  theta_hat=theta_log, names=ctrl.names,
                  theta_true=true_parameters(config.law, plant),
                  law_frame=ctrl.law_frame,
                  info={'wall_time_s': wall, 'steps_per_s': n / wall if wall > 0 else None,
                        'engine': 'general'},
                  eta_dot=eta_dot_log, eta_d_dot=eta_d_dot_log, eta_d_ddot=eta_d_ddot_log)


class SimulationDiverged(ValueError):
    """The closed loop blew up (e.g. unmodified adaptation under noise): a result, said
    plainly, not a crash inside the maths."""
