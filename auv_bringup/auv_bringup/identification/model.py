"""The body-frame 4-DOF model that ``auv-bag identify`` estimates (pure numpy): its
parameters, its equation in linear-in-parameters form, and the model simulated under a
recorded wrench.

    M nu' + C(nu) nu + D(nu) nu = tau + b

with M = diag(mass_x, mass_y, mass_z, inertia_yaw) (added mass included), the Coriolis
terms of the body model (or none, for a vehicle whose axes do not couple), D(nu) =
linear + quadratic |nu| per axis and b an optional constant force per axis (buoyancy,
trim). The equation's rows are the adaptive law's
regressor (auv_adaptive_control's Slotine-Li law) with the reference velocity equal to
the velocity, so the law, the plant and the identification share one equation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_adaptive_control.laws.slotine_li import slotine_li_regressor
from auv_common.core.validation import finite_vector
from auv_sim_plant.dynamics import PlantParams, damped_acceleration, rk4

AXES = ('x', 'y', 'z', 'yaw')
VELOCITIES = ('u', 'v', 'w', 'r')
# in the order of the law's parameter vector theta (m11..m44, Xu..Nr, Xuu..Nrr)
PARAMETERS: tuple[str, ...] = (
    'mass_x', 'mass_y', 'mass_z', 'inertia_yaw',
    'linear_damping_x', 'linear_damping_y', 'linear_damping_z', 'linear_damping_yaw',
    'quadratic_damping_x', 'quadratic_damping_y', 'quadratic_damping_z',
    'quadratic_damping_yaw')
BIASES: tuple[str, ...] = ('bias_x', 'bias_y', 'bias_z', 'bias_yaw')
UNITS = {'mass': 'kg', 'inertia': 'kg m^2', 'linear_damping': 'N s/m',
         'quadratic_damping': 'N s^2/m^2', 'bias': 'N'}
MAX_STEP_S = 0.01           # integration step of the simulated model, at most
STILL_RMS = 1e-6            # m/s, rad/s: an axis whose velocity varies less did not move


def axis_of(name: str) -> int:
    """The axis (0..3) whose own motion a parameter multiplies."""
    return AXES.index(name.rsplit('_', 1)[1])


def unit_of(name: str) -> str:
    """The SI unit of a parameter (the yaw entries per radian)."""
    if name == 'inertia_yaw':
        return UNITS['inertia']
    kind = name.rsplit('_', 1)[0]
    unit = UNITS[kind]
    if name.endswith('_yaw') and kind != 'bias':
        unit = {'N s/m': 'N m s', 'N s^2/m^2': 'N m s^2'}[unit]
    return 'N m' if name == 'bias_yaw' else unit


def motion_rows(nu: np.ndarray, coriolis: bool = True) -> np.ndarray:
    """(n, 4, 12): the rows that give C(nu) nu + D(nu) nu from the 12 parameters at each
    body twist ``nu`` (n, 4) (the regressor at zero acceleration); without ``coriolis``
    D(nu) nu only (a vehicle whose axes do not couple)."""
    zero = np.zeros(4)
    rows = np.array([slotine_li_regressor(row, row, zero) for row in np.asarray(nu, float)])
    if not coriolis:            # the masses' entries off their own axis are C(nu) nu's
        for axis in range(4):
            rows[:, [a for a in range(4) if a != axis], axis] = 0.0
    return rows.reshape(len(rows), 4, len(PARAMETERS))


def acceleration_rows(nu_dot: np.ndarray) -> np.ndarray:
    """(n, 4, 12): the rows that give M nu' from the 12 parameters."""
    nu_dot = np.asarray(nu_dot, dtype=float)
    rows = np.zeros((len(nu_dot), 4, len(PARAMETERS)))
    for axis in range(4):
        rows[:, axis, axis] = nu_dot[:, axis]
    return rows


@dataclass(frozen=True)
class BodyModel:
    """Values of the model's parameters (SI units, per axis x, y, z, yaw)."""

    mass: tuple[float, ...]
    linear_damping: tuple[float, ...]
    quadratic_damping: tuple[float, ...]
    bias: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, 'mass', finite_vector('mass', self.mass, 4, positive=True))
        for key in ('linear_damping', 'quadratic_damping', 'bias'):
            object.__setattr__(self, key, finite_vector(key, getattr(self, key), 4))

    @classmethod
    def from_values(cls, values: dict[str, float]) -> BodyModel:
        """The model of ``values`` (name -> value; biases 0 when absent)."""
        get = [float(values[n]) for n in PARAMETERS]
        return cls(tuple(get[:4]), tuple(get[4:8]), tuple(get[8:]),
                   tuple(float(values.get(n, 0.0)) for n in BIASES))

    def value(self, name: str) -> float:
        """The value of the parameter ``name`` (PARAMETERS, BIASES)."""
        kind, axis = name.rsplit('_', 1)
        table = {'mass': self.mass, 'inertia': self.mass,
                 'linear_damping': self.linear_damping,
                 'quadratic_damping': self.quadratic_damping, 'bias': self.bias}
        return float(table[kind][AXES.index(axis)])

    def plant(self) -> PlantParams:
        """The body plant of this model (damping clipped at zero: a plant refuses less)."""
        return PlantParams(model='body', mass=self.mass,
                           damping_linear=tuple(max(v, 0.0) for v in self.linear_damping),
                           damping_quadratic=tuple(max(v, 0.0)
                                                   for v in self.quadratic_damping))


def simulate_twist(model: BodyModel, t: np.ndarray, eta0: np.ndarray, nu0: np.ndarray,
                   t_cmd: np.ndarray, tau: np.ndarray, coriolis: bool = True) -> np.ndarray:
    """The body twist (len(t), 4) of ``model`` started at (eta0, nu0) at t[0] under the
    wrench ``tau[k]`` held from ``t_cmd[k]`` to the next command (plus the bias), by the
    body plant's RK4 (without ``coriolis``: its damped axes alone) in steps of at most
    MAX_STEP_S that fall on every sample and command."""
    params = model.plant()
    vc = [0.0, 0.0, 0.0]
    step = rk4 if coriolis else _decoupled_rk4
    t = np.asarray(t, dtype=float)
    events = np.union1d(t, t_cmd[(t_cmd > t[0]) & (t_cmd < t[-1])])
    held = np.searchsorted(t_cmd, events, side='right') - 1    # the command in force
    bias = np.asarray(model.bias)
    x = [*map(float, eta0), *map(float, nu0)]
    out = np.zeros((len(t), 4))
    out[0] = nu0
    at = 1
    for i in range(len(events) - 1):
        force = (tau[held[i]] if held[i] >= 0 else np.zeros(4)) + bias
        span = events[i + 1] - events[i]
        n = max(1, int(np.ceil(span / MAX_STEP_S - 1e-9)))
        force_list = force.tolist()
        for _ in range(n):
            x = step(x, force_list, params, vc, span / n)
        if not np.all(np.isfinite(x)):
            out[at:] = np.nan
            return out
        while at < len(t) and t[at] <= events[i + 1]:
            out[at] = x[4:]
            at += 1
    return out


def _decoupled_rk4(x, force, params: PlantParams, vc, dt: float) -> list[float]:
    """One RK4 step of the body twist of uncoupled axes, M nu' = force - D(nu) nu (the
    plant's damping per axis); the pose is not needed and kept."""
    m, lin, quad = params.mass, params.damping_linear, params.damping_quadratic

    def rates(nu):
        return [damped_acceleration(f, v, a, b, c)
                for f, v, a, b, c in zip(force, nu, lin, quad, m)]
    nu = x[4:]
    k1 = rates(nu)
    k2 = rates([v + 0.5 * dt * k for v, k in zip(nu, k1)])
    k3 = rates([v + 0.5 * dt * k for v, k in zip(nu, k2)])
    k4 = rates([v + dt * k for v, k in zip(nu, k3)])
    return [*x[:4], *(v + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d)
                      for v, a, b, c, d in zip(nu, k1, k2, k3, k4))]


def velocity_fit_percent(measured: np.ndarray, simulated: np.ndarray) -> list[float | None]:
    """Per axis 100 (1 - ||v - v_sim|| / ||v - mean v||) (None for an axis that did not
    move, or a simulation that diverged)."""
    out: list[float | None] = []
    for axis in range(measured.shape[1]):
        v, s = measured[:, axis], simulated[:, axis]
        spread = float(np.linalg.norm(v - np.mean(v))) if len(v) else 0.0
        if spread <= STILL_RMS * np.sqrt(len(v)) or not np.all(np.isfinite(s)):
            out.append(None)
            continue
        out.append(100.0 * (1.0 - float(np.linalg.norm(v - s)) / spread))
    return out
