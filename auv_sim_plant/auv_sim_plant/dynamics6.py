"""6-DOF body plant (pure numpy): Fossen's model of a rigid vehicle in water.

    eta' = J(Theta) nu,     M nu' + C(nu) nu + D(nu) nu + g(eta) = tau

State x = [eta, nu] (12): eta = [x, y, z, phi, theta, psi] in the world frame (NED,
ZYX Euler angles; the kinematics are singular only at theta = +-90 deg, which a
vehicle held level by its own righting moment does not reach), nu = [u, v, w, p, q, r]
in the body frame (FRD), tau = [X, Y, Z, K, M, N] in the body frame.

M = M_RB + M_A (rigid body about the body origin, with the centre of gravity at r_g,
plus a diagonal added mass); C(nu) from M by Fossen's skew-symmetric parametrisation,
so it does no work; D(nu) = linear + quadratic |nu| per axis; g(eta) the restoring
forces of the weight W at r_g and the buoyancy B at r_b. Fixed-step RK4 with the
wrench held over the step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_common.core.validation import finite_scalar, finite_vector
from auv_common.core.vehicle_parameters import DAMPING_LINEAR, DAMPING_QUADRATIC, MASS

GRAVITY = 9.81


def skew(a) -> np.ndarray:
    """S(a): S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


@dataclass(frozen=True)
class Body6Params:
    """A vehicle for the 6-DOF plant; validated, with M and its inverse kept."""

    name: str
    mass: float                                   # kg, rigid body
    inertia: tuple[float, float, float]           # Ix, Iy, Iz about the CG, kg m^2
    added_mass: tuple[float, ...]                 # -X_u', -Y_v', -Z_w', -K_p', -M_q', -N_r'
    damping_linear: tuple[float, ...]             # -X_u, ..., -N_r (6)
    damping_quadratic: tuple[float, ...]          # -X_u|u|, ..., -N_r|r| (6)
    weight: float                                 # W, N
    buoyancy: float                               # B, N
    r_g: tuple[float, float, float] = (0.0, 0.0, 0.0)    # CG in the body frame, m
    r_b: tuple[float, float, float] = (0.0, 0.0, 0.0)    # CB in the body frame, m
    # the vehicle's own roll and pitch loop (an autopilot's attitude hold, below the
    # 4-DOF controller): K = -k phi - c p, M = -k theta - c q with (k N m/rad,
    # c N m s/rad); (0, 0): roll and pitch are left to the righting moment
    attitude_hold: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        finite_scalar('mass', self.mass, low=0.0, low_open=True)
        for key, size, kw in (('inertia', 3, dict(positive=True)),
                              ('added_mass', 6, dict(nonnegative=True)),
                              ('damping_linear', 6, dict(nonnegative=True)),
                              ('damping_quadratic', 6, dict(nonnegative=True)),
                              ('r_g', 3, {}), ('r_b', 3, {}),
                              ('attitude_hold', 2, dict(nonnegative=True))):
            object.__setattr__(self, key, finite_vector(key, getattr(self, key), size, **kw))
        for key in ('weight', 'buoyancy'):
            finite_scalar(key, getattr(self, key), low=0.0)
        m, rg = self.mass, np.array(self.r_g)
        s = skew(rg)
        m_rb = np.zeros((6, 6))
        m_rb[:3, :3] = m * np.eye(3)
        m_rb[:3, 3:] = -m * s
        m_rb[3:, :3] = m * s
        m_rb[3:, 3:] = np.diag(self.inertia) - m * s @ s      # parallel axes
        total = m_rb + np.diag(self.added_mass)
        object.__setattr__(self, '_m', total)
        object.__setattr__(self, '_m_rows', tuple(map(tuple, total.tolist())))
        object.__setattr__(self, '_m_inv_rows',
                           tuple(map(tuple, np.linalg.inv(total).tolist())))

    @property
    def m(self) -> np.ndarray:
        """M = M_RB + M_A (6 x 6)."""
        return self._m

    @property
    def hold_max_dt(self) -> float:
        """The longest step the attitude hold, sampled once per step, is run at: a
        tenth of a period of its faster (roll or pitch) natural frequency; inf without
        a hold."""
        k = self.attitude_hold[0]
        if k == 0.0:
            return math.inf
        inertia = min(self._m[3, 3], self._m[4, 4])
        return 0.1 * 2.0 * math.pi / math.sqrt(k / inertia)

    @property
    def bg_z(self) -> float:
        """Metacentric height of a submerged vehicle: how far the CG is below the CB."""
        return self.r_g[2] - self.r_b[2]


# von Benzon et al. (2022), BlueROV2 Heavy (docs/vehicles.md): m = 13.5 kg,
# rho = 1000 kg/m^3, V = 0.0134 m^3, g = 9.82 m/s^2 (their value), CB 1 cm above the CG.
# Its righting moment (1.3 N m/rad) is far below the Munk moments of sway and heave at
# a transit's speed ((Z_w' - Y_v') v w: 4.5 N m at 0.6 m/s each), so like the real
# vehicle (ArduSub's stabilised modes) it holds roll and pitch with its thrusters; the
# gains are chosen, not published: about 11 rad/s, damping ratio about 0.65.
_RHO, _VOLUME, _G_VB = 1000.0, 0.0134, 9.82
BLUEROV2_HEAVY = Body6Params(
    name='bluerov2-heavy', mass=13.5, inertia=(0.26, 0.23, 0.37),
    added_mass=(6.36, 7.12, 18.68, 0.189, 0.135, 0.222),
    damping_linear=(13.7, 0.0, 33.0, 0.0, 0.8, 0.0),
    damping_quadratic=(141.0, 217.0, 190.0, 1.19, 0.47, 1.5),
    weight=13.5 * _G_VB, buoyancy=_RHO * _G_VB * _VOLUME,
    r_g=(0.0, 0.0, 0.0), r_b=(0.0, 0.0, -0.01), attitude_hold=(50.0, 6.0))

# The paper's vehicle (Table 1: m11..m33, m44 and damping of x, y, z, yaw, added mass
# included) lifted to 6 DOF. Its roll and pitch terms are chosen, not published: a
# rigid mass of 90 kg, neutrally buoyant, the CG 10 cm below the CB (stiff enough that
# the Munk moments of its unequal added masses heel it by less than 5 deg while it
# transits to the circle), roll and pitch inertia (with added inertia) 20 kg m^2,
# damping 10 N m s and 20 N m s^2.
_PAPER_RIGID_MASS = 90.0        # kg
_PAPER_ROLL_PITCH = {'inertia': 20.0, 'linear': 10.0, 'quadratic': 20.0}
PAPER_6DOF = Body6Params(
    name='paper', mass=_PAPER_RIGID_MASS,
    inertia=(_PAPER_ROLL_PITCH['inertia'], _PAPER_ROLL_PITCH['inertia'], MASS[3]),
    added_mass=(*(m - _PAPER_RIGID_MASS for m in MASS[:3]), 0.0, 0.0, 0.0),
    damping_linear=(*DAMPING_LINEAR[:3], _PAPER_ROLL_PITCH['linear'],
                    _PAPER_ROLL_PITCH['linear'], DAMPING_LINEAR[3]),
    damping_quadratic=(*DAMPING_QUADRATIC[:3], _PAPER_ROLL_PITCH['quadratic'],
                       _PAPER_ROLL_PITCH['quadratic'], DAMPING_QUADRATIC[3]),
    weight=_PAPER_RIGID_MASS * GRAVITY, buoyancy=_PAPER_RIGID_MASS * GRAVITY,
    r_g=(0.0, 0.0, 0.1), r_b=(0.0, 0.0, 0.0))

VEHICLES = {'paper': PAPER_6DOF, 'bluerov2-heavy': BLUEROV2_HEAVY}


def _cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _matvec(m, v) -> list[float]:
    return [sum(mij * vj for mij, vj in zip(row, v)) for row in m]


def rotation(phi: float, theta: float, psi: float) -> tuple[tuple[float, ...], ...]:
    """R(Theta), ZYX: body -> world (NED)."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta),
                              math.sin(theta), math.cos(psi), math.sin(psi))
    return ((cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st),
            (sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf),
            (-st, ct * sf, ct * cf))


def euler_rates(phi: float, theta: float, w) -> tuple[float, float, float]:
    """T(Theta) w: body angular rates [p, q, r] -> [phi', theta', psi']."""
    cf, sf, ct, tt = math.cos(phi), math.sin(phi), math.cos(theta), math.tan(theta)
    p, q, r = w
    return (p + (sf * q + cf * r) * tt, cf * q - sf * r, (sf * q + cf * r) / ct)


def coriolis(m, nu) -> list[float]:
    """C(nu) nu for the symmetric M (Fossen's parametrisation, C skew-symmetric):
    with a = M11 nu1 + M12 nu2, b = M21 nu1 + M22 nu2, it is [nu2 x a, nu1 x a + nu2 x b]
    (for a rigid body at its CG: m omega x v and omega x I omega)."""
    mv = _matvec(m, nu)
    a, b, v, w = mv[:3], mv[3:], nu[:3], nu[3:]
    return [*_cross(w, a), *(i + j for i, j in zip(_cross(v, a), _cross(w, b)))]


def restoring(params: Body6Params, phi: float, theta: float) -> list[float]:
    """g(eta): the weight and buoyancy as a body-frame wrench, moved to the left side."""
    w, b = params.weight, params.buoyancy
    xg, yg, zg = params.r_g
    xb, yb, zb = params.r_b
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return [(w - b) * st, -(w - b) * ct * sf, -(w - b) * ct * cf,
            -(yg * w - yb * b) * ct * cf + (zg * w - zb * b) * ct * sf,
            (zg * w - zb * b) * st + (xg * w - xb * b) * ct * cf,
            -(xg * w - xb * b) * ct * sf - (yg * w - yb * b) * st]


def rates(x, tau, params: Body6Params) -> list[float]:
    """x' (12 floats) for state ``x`` (12) under the body wrench ``tau`` (6), floats:
    for 12 states plain float arithmetic is several times faster than numpy calls."""
    phi, theta, psi = x[3], x[4], x[5]
    nu = x[6:]
    c = coriolis(params._m_rows, nu)
    g = restoring(params, phi, theta)
    force = [t - ci - (lin + quad * abs(n)) * n - gi for t, ci, n, lin, quad, gi in
             zip(tau, c, nu, params.damping_linear, params.damping_quadratic, g)]
    return [*_matvec(rotation(phi, theta, psi), nu[:3]), *euler_rates(phi, theta, nu[3:]),
            *_matvec(params._m_inv_rows, force)]


def derivative(x, tau, params: Body6Params) -> np.ndarray:
    """x' (12) for state ``x`` (12) under the body wrench ``tau`` (6)."""
    return np.array(rates([float(v) for v in x], [float(v) for v in tau], params))


def rk4_step(x, tau, params: Body6Params, dt: float) -> np.ndarray:
    """One RK4 step of length ``dt`` with ``tau`` held."""
    x, tau = [float(v) for v in x], [float(v) for v in tau]
    h2 = 0.5 * dt
    k1 = rates(x, tau, params)
    k2 = rates([a + h2 * b for a, b in zip(x, k1)], tau, params)
    k3 = rates([a + h2 * b for a, b in zip(x, k2)], tau, params)
    k4 = rates([a + dt * b for a, b in zip(x, k3)], tau, params)
    h6 = dt / 6.0
    return np.array([a + h6 * (b + 2.0 * c + 2.0 * d + e)
                     for a, b, c, d, e in zip(x, k1, k2, k3, k4)])


def energy(x: np.ndarray, params: Body6Params) -> float:
    """Kinetic energy 0.5 nu^T M nu plus the potential of W at the CG and B at the CB
    (NED: z down, so the weight's potential falls with depth and the buoyancy's rises)."""
    nu = x[6:]
    r = np.array(rotation(x[3], x[4], x[5]))
    z_g = x[2] + (r @ np.array(params.r_g))[2]
    z_b = x[2] + (r @ np.array(params.r_b))[2]
    return 0.5 * nu @ params.m @ nu - params.weight * z_g + params.buoyancy * z_b


def initial_state(eta0, nu0=(0.0,) * 6) -> np.ndarray:
    return np.concatenate((finite_vector('initial_pose', eta0, 6),
                           finite_vector('initial_twist', nu0, 6)))
