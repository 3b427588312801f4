"""4-DOF vehicle dynamics (pure numpy): the paper's decoupled plant and the body plant.

``paper`` (docs/control.md section 1, eqs. 27/34): M eta'' + D(eta') eta' = tau_world, with
state x = [eta, eta'] in the world frame.
``body`` (docs/control.md section 3): eta' = J(psi) nu, M nu' + C(nu) nu + D(nu_r) nu_r = tau,
with state x = [eta, nu], tau in the body frame and nu_r = nu - J^T V_c.

Both take the wrench in the BODY frame, as the ``cmd_wrench`` topic carries it; the paper
plant rotates it to the world frame (a vehicle whose world-frame dynamics are
decoupled), so the paper's law, whose world-frame force the controller rotates into the
body frame, drives it exactly as printed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_common.core.frames import (
    body_to_world,
    cs_to_body,
    cs_to_world,
    rotate_to_body,
    world_to_body,
)
from auv_common.core.validation import choice, finite_vector
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS

PLANT_MODELS = ('paper', 'body')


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
                           finite_vector('damping_linear', self.damping_linear, 4,
                                         nonnegative=True))
        object.__setattr__(self, 'damping_quadratic',
                           finite_vector('damping_quadratic', self.damping_quadratic, 4,
                                   nonnegative=True))
        object.__setattr__(self, 'current', finite_vector('current', self.current, 3))
        if self.model == 'paper' and any(self.current):
            raise ValueError('current must be [0, 0, 0] for the paper model, which has no '
                             f'relative velocity; got {list(self.current)}')


def _floats(a) -> list[float]:
    return a.tolist() if isinstance(a, np.ndarray) else [float(v) for v in a]


def _current(params: PlantParams, current) -> list[float]:
    """The world-frame current over a step, as floats; refused for the paper model."""
    if current is None:
        return list(params.current)
    vc = _floats(current)
    if params.model == 'paper' and any(vc):
        raise ValueError('current must be [0, 0, 0] for the paper model, which has no '
                         f'relative velocity; got {vc}')
    return vc


def rates(x, tau_body, params, vc, xp=math) -> tuple:
    """x' (8 entries) from the state ``x`` (8), body wrench (4) and world current ``vc``
    (3), each a sequence of floats, or of equal-shape numpy arrays (one entry per run of
    a batch, auv_bringup.batch) with ``xp`` = frames.ARRAY_MATH. ``params``: anything
    with ``model``, ``mass``, ``damping_linear``, ``damping_quadratic`` (floats or
    arrays per axis), e.g. a :class:`PlantParams`.

    Scalar Python on purpose: for 8 states, float arithmetic is several times faster
    than numpy's per-call overhead, and it does the same IEEE operations in the same
    order as the array form, so results are bit-equal.
    """
    return _MODEL_RATES[params.model](x, tau_body, params.mass, params.damping_linear,
                                      params.damping_quadratic, vc, xp)


def _paper_rates(x, tau_body, mass, linear, quadratic, vc, xp, cos_sin=None) -> tuple:
    """:func:`rates` of the paper model, x = [eta, eta'], with the parameters per axis:
    the world-frame force J(psi) tau_body, the damping D(eta') eta' per world axis.
    ``cos_sin``: cos and sin of x[3], if the caller has them."""
    _, _, _, psi, v0, v1, v2, v3 = x
    m0, m1, m2, m3 = mass
    l0, l1, l2, l3 = linear
    q0, q1, q2, q3 = quadratic
    c, s = (xp.cos(psi), xp.sin(psi)) if cos_sin is None else cos_sin
    f0, f1, f2, f3 = cs_to_world(c, s, tau_body)
    return (v0, v1, v2, v3,
            damped_acceleration(f0, v0, l0, q0, m0),
            damped_acceleration(f1, v1, l1, q1, m1),
            damped_acceleration(f2, v2, l2, q2, m2),
            damped_acceleration(f3, v3, l3, q3, m3))


def _body_rates(x, tau_body, mass, linear, quadratic, vc, xp, cos_sin=None) -> tuple:
    """:func:`rates` of the body model, x = [eta, nu], with the parameters per axis
    (``cos_sin`` as for :func:`_paper_rates`)."""
    _, _, _, psi, v0, v1, v2, v3 = x
    t0, t1, t2, t3 = tau_body
    m0, m1, m2, m3 = mass
    l0, l1, l2, l3 = linear
    q0, q1, q2, q3 = quadratic
    nu = (v0, v1, v2, v3)
    c, s = (xp.cos(psi), xp.sin(psi)) if cos_sin is None else cos_sin
    cx, cy, cn = coriolis(mass, nu)
    r0, r1, r2 = relative_velocity(c, s, nu, vc)
    return (*cs_to_world(c, s, nu),
            damped_acceleration(t0 - cx, r0, l0, q0, m0),
            damped_acceleration(t1 - cy, r1, l1, q1, m1),
            damped_acceleration(t2, r2, l2, q2, m2),
            damped_acceleration(t3 - cn, v3, l3, q3, m3))


_MODEL_RATES = {'paper': _paper_rates, 'body': _body_rates}


def damped_acceleration(force, vel, linear, quadratic, mass):
    """M^-1 (force - D(vel) vel) on one axis, D(v) = linear + quadratic |v|: floats, or
    arrays that broadcast (every axis of every run of a batch at once, in
    :func:`stacked_rates`)."""
    return (force - (linear + quadratic * abs(vel)) * vel) / mass


def coriolis(mass, nu) -> tuple:
    """C(nu) nu of the rigid body with added mass, (surge, sway, yaw) entries (heave has
    none in 4 DOF), from the diagonal ``mass`` and body twist ``nu``."""
    m0, m1 = mass[0], mass[1]
    v0, v1, _, v3 = nu
    return -m1 * v1 * v3, m0 * v0 * v3, (m1 - m0) * v0 * v1


def relative_velocity(c, s, nu, vc) -> tuple:
    """nu_r = nu - J(psi)^T V_c, linear entries (surge, sway, heave), for the world
    current ``vc`` (3), with c = cos(psi), s = sin(psi)."""
    c0, c1, c2, _ = cs_to_body(c, s, (vc[0], vc[1], vc[2], 0.0))
    return nu[0] - c0, nu[1] - c1, nu[2] - c2


def stacked_rates(x: np.ndarray, tau_body: np.ndarray, params, vc, xp,
                  cos_sin: tuple | None = None) -> np.ndarray:
    """:func:`rates` of a batch of runs held as stacked arrays: ``x`` (8, N),
    ``tau_body`` (4, N), ``params`` with (4, N) arrays (or anything that broadcasts),
    ``vc`` three (N,) arrays; returns x' (8, N). The same operations as :func:`rates`
    entry by entry (bit-equal), with the four axes' damping in one call. ``cos_sin``:
    cos and sin of x[3], if the caller has them."""
    vel = x[4:]
    c, s = (xp.cos(x[3]), xp.sin(x[3])) if cos_sin is None else cos_sin
    if params.model == 'paper':
        force, relative = np.array(cs_to_world(c, s, tau_body)), vel
        position_rates = vel
    else:
        cx, cy, cn = coriolis(params.mass, vel)
        t0, t1, t2, t3 = tau_body
        force = np.array((t0 - cx, t1 - cy, t2, t3 - cn))
        relative = np.array((*relative_velocity(c, s, vel, vc), vel[3]))
        position_rates = np.array(cs_to_world(c, s, vel))
    return np.concatenate((position_rates,
                           damped_acceleration(force, relative, params.damping_linear,
                                               params.damping_quadratic, params.mass)))


def derivative(x: np.ndarray, tau_body: np.ndarray, params: PlantParams,
               current=None) -> np.ndarray:
    """x' for state ``x`` (8,) under the body-frame wrench ``tau_body`` (4,).

    ``paper``: x = [eta, eta'], M eta'' = J(psi) tau - D(eta') eta'. ``body``:
    x = [eta, nu], eta' = J(psi) nu, M nu' = tau - C(nu) nu - D(nu_r) nu_r with
    D(v) v = (linear + quadratic |v|) v per axis and nu_r = nu - J^T V_c.
    ``current``: the world-frame current (3,) to use instead of ``params.current`` (a
    time-varying current, held by the caller over a step); body model only.
    """
    return np.array(rates(_floats(x), _floats(tau_body), params, _current(params, current)))


def rk4_step(x: np.ndarray, tau_body: np.ndarray, params: PlantParams, dt: float,
             current=None) -> np.ndarray:
    """One fixed RK4 step of length ``dt`` with the wrench (and ``current``, if given,
    else ``params.current``) held constant over the step (ZOH)."""
    return np.array(rk4_values(x, tau_body, params, dt, current))


def rk4_values(x, tau_body, params: PlantParams, dt: float, current=None) -> list[float]:
    """:func:`rk4_step` for any sequences (the plant node keeps its state as floats)."""
    return rk4(_floats(x), _floats(tau_body), params, _current(params, current), dt)


def rk4(x, tau_body, params, vc, dt: float, xp=math, cos_sin: tuple | None = None) -> list:
    """:func:`rk4_step` on sequences of 8 floats or of arrays (see :func:`rates`);
    ``cos_sin`` of x[3], if known."""
    f = _MODEL_RATES[params.model]       # the model and its parameters looked up once
    m, lin, quad = params.mass, params.damping_linear, params.damping_quadratic
    h2 = 0.5 * dt
    k1 = f(x, tau_body, m, lin, quad, vc, xp, cos_sin)
    k2 = f(_stage(x, h2, k1), tau_body, m, lin, quad, vc, xp)
    k3 = f(_stage(x, h2, k2), tau_body, m, lin, quad, vc, xp)
    k4 = f(_stage(x, dt, k3), tau_body, m, lin, quad, vc, xp)
    h6 = dt / 6.0
    # written out, as _stage: x + h/6 (k1 + 2 k2 + 2 k3 + k4)
    x0, x1, x2, x3, x4, x5, x6, x7 = x
    a0, a1, a2, a3, a4, a5, a6, a7 = k1
    b0, b1, b2, b3, b4, b5, b6, b7 = k2
    c0, c1, c2, c3, c4, c5, c6, c7 = k3
    d0, d1, d2, d3, d4, d5, d6, d7 = k4
    return [x0 + h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0), x1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
            x2 + h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2), x3 + h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
            x4 + h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4), x5 + h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5),
            x6 + h6 * (a6 + 2.0 * b6 + 2.0 * c6 + d6), x7 + h6 * (a7 + 2.0 * b7 + 2.0 * c7 + d7)]


def _stage(x, h: float, k) -> tuple:
    """x + h k for the 8 entries of a state, written out: a comprehension over 8 floats
    costs twice as much."""
    x0, x1, x2, x3, x4, x5, x6, x7 = x
    k0, k1, k2, k3, k4, k5, k6, k7 = k
    return (x0 + h * k0, x1 + h * k1, x2 + h * k2, x3 + h * k3,
            x4 + h * k4, x5 + h * k5, x6 + h * k6, x7 + h * k7)


def stacked_rk4(x: np.ndarray, tau_body: np.ndarray, params, vc, dt: float, xp,
                cos_sin: tuple | None = None) -> np.ndarray:
    """:func:`rk4` on the stacked arrays of :func:`stacked_rates` (the same operations
    in the same order, entry by entry: bit-equal); ``cos_sin`` of x[3], if known."""
    h2 = 0.5 * dt
    k1 = stacked_rates(x, tau_body, params, vc, xp, cos_sin)
    k2 = stacked_rates(x + h2 * k1, tau_body, params, vc, xp)
    k3 = stacked_rates(x + h2 * k2, tau_body, params, vc, xp)
    k4 = stacked_rates(x + dt * k3, tau_body, params, vc, xp)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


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


def pose_and_body_twist_values(x, params: PlantParams) -> tuple[list[float], list[float]]:
    """:func:`pose_and_body_twist` of a state given as floats, as float lists."""
    eta, vel = list(x[:4]), list(x[4:])
    return eta, (list(rotate_to_body(eta[3], vel)) if params.model == 'paper' else vel)
