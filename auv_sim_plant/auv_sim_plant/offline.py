"""The three cores in one process, no DDS: the same step-by-step exchange as a lockstep
run over DDS, through the same wire conversions, hence the same numbers.

Disturbances are applied as plant_node applies them: the mismatched true plant is
integrated, the current over step k is ``current(k)``, and one measurement is drawn per
state (the logged pose is the measured one).

Two engines give the same numbers: ``general`` drives the ControllerCore exactly as the
node does (every law and option); ``lean`` (auv_sim_plant.batch, a batch of one run)
evaluates the same equations on plain floats for the paper law without saturation or
modified adaptation, 2-3x faster, and its RunLog is bit-identical (test_batch.py).
``auto`` takes the lean engine where it applies.

The general engine also runs vehicles as people have them: the 6-DOF body plant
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

import numpy as np

from auv_adaptive_control import frames
from auv_adaptive_control.allocation import controller_wrench6
from auv_adaptive_control.controller_core import ControllerCore
from auv_adaptive_control.metrics import RunLog
from auv_adaptive_control.prediction import NominalModel, StatePredictor
from auv_adaptive_control.timebase import seconds
from auv_trajectory.trajectories import sample

from .config import make_disturbances, true_plant
from .dynamics import initial_state, pose_and_body_twist, rk4_step
from .sampling import OdometryLine, sampling_steps, steps_of
from .scenario import SimConfig, true_parameters
from .vehicle import FOUR_DOF_ROWS, Body6Run, Thrusters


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
    h = seconds(dt_ns)
    # odometry at the sensor's rate and delay; the command is held between samples
    line = OdometryLine(*sampling_steps(config.odom_rate, config.odom_delay, h))
    rate = _RateControl(ctrl, h) if ctrl_cfg.control_rate > 0.0 else None
    thrusters = Thrusters(config.thrusters) if config.thrusters != 'none' else None
    body6 = (Body6Run(config.vehicle, plant_cfg.initial_pose, plant_cfg.initial_twist)
             if config.plant == 'body6' else None)
    x = initial_state(plant, plant_cfg.initial_pose, plant_cfg.initial_twist)
    n = steps + 1
    t_ns = np.arange(n, dtype=np.int64) * dt_ns
    eta_log, eta_d_log = np.zeros((n, 4)), np.zeros((n, 4))
    eta_dot_log, eta_d_dot_log, eta_d_ddot_log = (np.zeros((n, 4)) for _ in range(3))
    tau_log, theta_log = np.zeros((n, 4)), np.zeros((n, len(ctrl.names)))
    attitude_log = np.zeros((n, 2)) if body6 is not None else None
    tau = np.zeros(4)           # until the first odometry sample arrives
    wall0 = time.perf_counter()
    for k in range(n):
        truth = (body6.pose_and_body_twist() if body6 is not None
                 else pose_and_body_twist(x, plant))
        eta, nu = disturbances.measure(*truth)
        eta_m, eta_dot_m = frames.state_from_odometry(*frames.odometry_fields(eta, nu))
        ref = _reference(traj, k * dt_ns)
        arrived = line.push(k, (eta_m, eta_dot_m))
        if arrived is not None:
            k_taken, (eta_c, eta_dot_c) = arrived
            ref_c = ref if k_taken == k else _reference(traj, k_taken * dt_ns)
            answer = ctrl.step(k_taken * dt_ns, eta_c, eta_dot_c, ref_c)
            if rate is None:
                tau = answer
            else:
                rate.predictor.set_sample(k_taken * dt_ns, eta_c.tolist(), eta_dot_c.tolist())
        if rate is not None and k % rate.every == 0:
            tau = rate.command(k * dt_ns, ref, tau)
        eta_log[k], eta_d_log[k], tau_log[k], theta_log[k] = eta_m, ref.eta, tau, ctrl.theta_hat
        eta_dot_log[k], eta_d_dot_log[k], eta_d_ddot_log[k] = eta_dot_m, ref.eta_dot, ref.eta_ddot
        if attitude_log is not None:
            attitude_log[k] = body6.attitude
        if k < steps:
            current = disturbances.current(k)
            if thrusters is None and body6 is None:
                x = rk4_step(x, tau, plant, h, current=current)
            else:
                wrench6 = (controller_wrench6(tau) if thrusters is None
                           else thrusters.wrench6(tau, h))
                if body6 is not None:
                    body6.step(wrench6, h)
                    x = body6.x
                else:
                    x = rk4_step(x, wrench6[FOUR_DOF_ROWS], plant, h, current=current)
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
                  eta_dot=eta_dot_log, eta_d_dot=eta_d_dot_log, eta_d_ddot=eta_d_ddot_log,
                  attitude=attitude_log)


class _RateControl:
    """The controller at its own rate, as controller_node's timer runs it."""

    def __init__(self, ctrl: ControllerCore, h: float) -> None:
        cfg = ctrl.config
        self.ctrl = ctrl
        self.every = steps_of('the control period 1/control_rate', 1.0 / cfg.control_rate, h)
        self.predictor = StatePredictor(NominalModel(
            cfg.nominal_mass, cfg.nominal_damping_linear, cfg.nominal_damping_quadratic),
            cfg.max_prediction)

    def command(self, t_ns: int, ref, held: np.ndarray) -> np.ndarray:
        """The command at ``t_ns`` (``held`` before the first sample)."""
        p = self.predictor
        if p.sample is None:
            return held
        state = p.predict(t_ns) if self.ctrl.config.odom_delay_compensation else p.sample[1:]
        tau = self.ctrl.command_values(t_ns, *state, (ref.eta, ref.eta_dot, ref.eta_ddot))
        if tau is None:
            raise SimulationDiverged(f'{self.ctrl.fault} ({self.ctrl.config.law_name} law)')
        p.record_command(t_ns, tau)
        return np.array(tau)


def _reference(traj, t_ns: int):
    """The reference at ``t_ns`` as the controller receives it (through the wire
    conversions of the reference message)."""
    s = sample(traj.trajectory, seconds(t_ns))
    return type(s)(*frames.reference_from_fields(
        *frames.reference_fields(s.eta, s.eta_dot, s.eta_ddot)))


class SimulationDiverged(ValueError):
    """The closed loop blew up (e.g. unmodified adaptation under noise): a result, said
    plainly, not a crash inside the maths."""
