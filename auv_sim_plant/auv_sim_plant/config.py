"""Parameters of plant_node and the validated config they build (pure)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from auv_adaptive_control.parameters import NodeParameters, ParamSpec
from auv_adaptive_control.timebase import to_ns
from auv_adaptive_control.validation import choice, finite_scalar, finite_vector

from .dynamics import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS, PLANT_MODELS, PlantParams

CLOCK_MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class PlantNodeConfig:
    """Everything plant_node needs, validated."""

    plant: PlantParams
    dt_ns: int
    clock_mode: str
    initial_pose: tuple[float, ...]
    initial_twist: tuple[float, ...]
    duration_ns: int                 # 0: run until stopped
    min_odom_subscribers: int
    resend_period: float
    command_timeout: float

    @property
    def steps(self) -> int | None:
        """Number of steps of a finite run (t_N = duration), None if unbounded."""
        return self.duration_ns // self.dt_ns if self.duration_ns else None

    def initial_eta_nu(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.initial_pose), np.array(self.initial_twist)


def _build(v: Mapping[str, Any]) -> PlantNodeConfig:
    plant = PlantParams(model=v['model'], mass=tuple(v['mass']),
                        damping_linear=tuple(v['damping_linear']),
                        damping_quadratic=tuple(v['damping_quadratic']),
                        current=tuple(v['current']))
    dt_ns = to_ns(finite_scalar('dt', v['dt'], low=0.0, high=1.0, low_open=True))
    if dt_ns <= 0:
        raise ValueError(f'dt must be at least 1 ns, got {v["dt"]}')
    duration_ns = to_ns(finite_scalar('duration', v['duration'], low=0.0))
    if duration_ns % dt_ns:
        raise ValueError(f'duration ({v["duration"]} s) must be a whole number of steps '
                         f'dt ({v["dt"]} s)')
    if int(v['min_odom_subscribers']) < 0:
        raise ValueError(f'min_odom_subscribers must be >= 0, got {v["min_odom_subscribers"]}')
    return PlantNodeConfig(
        plant=plant, dt_ns=dt_ns, clock_mode=choice('clock_mode', v['clock_mode'], CLOCK_MODES),
        initial_pose=finite_vector('initial_pose', v['initial_pose'], 4),
        initial_twist=finite_vector('initial_twist', v['initial_twist'], 4),
        duration_ns=duration_ns, min_odom_subscribers=int(v['min_odom_subscribers']),
        resend_period=finite_scalar('resend_period', v['resend_period'], low=0.0,
                                    low_open=True),
        command_timeout=finite_scalar('command_timeout', v['command_timeout'], low=0.0,
                                      low_open=True))


PLANT_PARAMETERS: NodeParameters[PlantNodeConfig] = NodeParameters(
    node_name='plant',
    specs=(
        ParamSpec('model', 'paper', 'paper: decoupled world-frame model of the paper; body: '
                  'J(psi), Coriolis, damping on the current-relative velocity',
                  read_only=True, choices=PLANT_MODELS),
        ParamSpec('mass', list(MASS), 'm11, m22, m33 (kg), m44 (kg m^2), added mass included'),
        ParamSpec('damping_linear', list(DAMPING_LINEAR), 'linear damping Xu, Yv, Zw, Nr'),
        ParamSpec('damping_quadratic', list(DAMPING_QUADRATIC),
                  'quadratic damping Xuu, Yvv, Zww, Nrr'),
        ParamSpec('current', [0.0, 0.0, 0.0], 'ocean current, world frame (NED), m/s; body '
                  'model only'),
        ParamSpec('dt', 0.01, 'integration step (fixed-step RK4), s', read_only=True,
                  low=1e-4, high=1.0),
        ParamSpec('clock_mode', 'lockstep', 'lockstep: step when the command for the current '
                  'step has arrived; realtime: step on the wall clock with the latest command',
                  read_only=True, choices=CLOCK_MODES),
        ParamSpec('initial_pose', [0.0, 0.0, 0.0, 0.0], 'start pose [x, y, z, psi], m and rad',
                  read_only=True),
        ParamSpec('initial_twist', [0.0, 0.0, 0.0, 0.0], 'start body twist [u, v, w, r]',
                  read_only=True),
        ParamSpec('duration', 0.0, 'simulated seconds after which the node exits; 0: never',
                  read_only=True, low=0.0, high=1e7),
        ParamSpec('min_odom_subscribers', 1, 'subscribers on odom (controller, recorder) to '
                  'wait for before the first step, so no sample is lost to discovery',
                  read_only=True, low=0, high=100),
        ParamSpec('resend_period', 0.25, 'lockstep: wall seconds without the command after '
                  'which the current clock and odometry are sent again', low=1e-3, high=60.0),
        ParamSpec('command_timeout', 0.5, 'realtime: a command older than this (wall s) is '
                  'replaced by zero wrench', low=1e-3, high=60.0),
    ),
    build=_build,
)
