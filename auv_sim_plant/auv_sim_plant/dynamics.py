"""4-DOF vehicle dynamics (pure numpy): the paper's decoupled plant and the body plant.

``paper`` (CONTROL.md section 1, eqs. 27/34): M eta'' + D(eta') eta' = tau_world, with
state x = [eta, eta'] in the world frame.
``body`` (CONTROL.md section 3): eta' = J(psi) nu, M nu' + C(nu) nu + D(nu_r) nu_r = tau,
with state x = [eta, nu], tau in the body frame and nu_r = nu - J^T V_c.

Both take the wrench in the BODY frame, as the ``cmd_wrench`` topic carries it; the paper
plant rotates it to the world frame (a vehicle whose world-frame dynamics are
decoupled), so the paper's law, whose world-frame force the controller rotates into the
body frame, drives it exactly as printed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_adaptive_control.frames import body_to_world, world_to_body
from auv_adaptive_control.validation import choice, finite_vector

PLANT_MODELS = ('paper', 'body')
# Table 1
MASS = (100.0, 109.0, 125.0, 28.8)
DAMPING_LINEAR = (10.0, 0.0, 10.0, 1.8)
DAMPING_QUADRATIC = (222.15, 400.18, 225.76, 11.78)


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the simulated vehicle, validated on construction."""

    model: str = 'paper'
    mass: tuple[float, ...] = MASS
    damping_linear: tuple[float, ...] = DAMPING_LINEAR
    damping_quadratic: tuple[float, ...] = DAMPING_QUADRATIC
    current: tuple[float, ...] = (0.0, 0.0, 0.0)   # world frame (NED), m/s; body model only

    def __post_init__(self) -> None:
        choice('model', self.model, PLANT_MODELS)
        object.__setattr__(self, 'mass', finite_vector('mass', self.mass, 4, positive=True))
        object.__setattr__(self, 'damping_linear',
                           finite_vector('damping_linear', self.damping_linear, 4, nonnegative=True))
        object.__setattr__(self, 'damping_quadratic',
                           finite_vector('damping_quadratic', self.damping_quadratic, 4,
                                   nonnegative=True))
        object.__setattr__(self, 'current', finite_vector('current', self.current, 3))
        if self.model == 'paper' and any(self.current):
            raise ValueError('current must be [0, 0, 0] for the paper model, which has no '
                             f'relative velocity; got {list(self.current)}')


def _damping(params: PlantParams, vel: np.ndarray) -> np.ndarray:
    """D(v) v, per axis: (linear + quadratic |v|) v."""
    return (np.asarray(params.damping_linear)
            + np.asarray(params.damping_quadratic) * np.abs(vel)) * vel


def derivative(x: np.ndarray, tau_body: np.ndarray, params: PlantParams,
               current=None) -> np.ndarray:
    """x' for state ``x`` (8,) under the body-frame wrench ``tau_body`` (4,).

    ``current``: the world-frame current (3,) to use instead of ``params.current`` (a
    time-varying current, held by the caller over a step); body model only.
    """
    eta, vel = x[:4], x[4:]
    m = np.asarray(params.mass)
    if params.model == 'paper':
        if current is not None and np.any(current):
            raise ValueError('current must be [0, 0, 0] for the paper model, which has no '
                             f'relative velocity; got {list(current)}')
        tau = body_to_world(eta[3], tau_body)
        return np.concatenate((vel, (tau - _damping(params, vel)) / m))
    u, v, _, r = vel
    coriolis = np.array([-m[1] * v * r, m[0] * u * r, 0.0, (m[1] - m[0]) * u * v])
    vc = params.current if current is None else current
    current_body = world_to_body(eta[3], np.array([vc[0], vc[1], vc[2], 0.0]))
    nu_r = vel - current_body
    nu_dot = (tau_body - coriolis - _damping(params, nu_r)) / m
    return np.concatenate((body_to_world(eta[3], vel), nu_dot))


def rk4_step(x: np.ndarray, tau_body: np.ndarray, params: PlantParams, dt: float,
             current=None) -> np.ndarray:
    """One fixed RK4 step of length ``dt`` with the wrench (and ``current``, if given,
    else ``params.current``) held constant over the step (ZOH)."""
    k1 = derivative(x, tau_body, params, current)
    k2 = derivative(x + 0.5 * dt * k1, tau_body, params, current)
    k3 = derivative(x + 0.5 * dt * k2, tau_body, params, current)
    k4 = derivative(x + dt * k3, tau_body, params, current)
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def inverse_dynamics(eta: np.ndarray, eta_dot: np.ndarray, eta_ddot: np.ndarray,
                     params: PlantParams, current=None) -> np.ndarray:
    """The body-frame wrench that makes the plant follow the world-frame motion
    (eta, eta', eta''): M nu' + C(nu) nu + D(nu_r) nu_r for the body model, J^T of
    M eta'' + D(eta') eta' for the paper model.

    Uses that ``derivative`` is affine in the wrench: tau = M (vel' - vel'(tau = 0)).
    """
    eta, eta_dot, eta_ddot = (np.asarray(a, dtype=float) for a in (eta, eta_dot, eta_ddot))
    m = np.asarray(params.mass)
    if params.model == 'paper':
        x = np.concatenate((eta, eta_dot))
        free = derivative(x, np.zeros(4), params, current)[4:]
        return world_to_body(eta[3], m * (eta_ddot - free))
    nu = world_to_body(eta[3], eta_dot)
    r = eta_dot[3]
    # nu' = J^T eta'' + (d/dt J^T) eta' = J^T eta'' + [r v, -r u, 0, 0]
    nu_dot = world_to_body(eta[3], eta_ddot) + np.array([r * nu[1], -r * nu[0], 0.0, 0.0])
    free = derivative(np.concatenate((eta, nu)), np.zeros(4), params, current)[4:]
    return m * (nu_dot - free)


def initial_state(params: PlantParams, eta0, nu0=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """State vector from a start pose and a BODY-frame start twist."""
    eta = np.array(finite_vector('initial_pose', eta0, 4))
    nu = np.array(finite_vector('initial_twist', nu0, 4))
    vel = body_to_world(eta[3], nu) if params.model == 'paper' else nu
    return np.concatenate((eta, vel))


def pose_and_body_twist(x: np.ndarray, params: PlantParams) -> tuple[np.ndarray, np.ndarray]:
    """(eta, nu): world pose and body twist, what odometry reports."""
    eta, vel = x[:4], x[4:]
    return eta, (world_to_body(eta[3], vel) if params.model == 'paper' else vel)
