"""The paper's vehicle, Table 1 of Sahu & Subudhi, *Adaptive Tracking Control of an
Autonomous Underwater Vehicle* (full reference in CITATION.cff; docs/control.md 1), and
the parameter vectors the laws estimate, derived from it (pure).

Everything else (the controller's nominal vehicle, the simulated plants, the 6-DOF
paper vehicle, the tests) takes these numbers from here; only
test_vehicle_parameters.py types them again, to pin them to the printed table.
"""
from __future__ import annotations

from typing import Sequence

# Per axis surge x, sway y, heave z, yaw psi (SI units; yaw in kg m^2, N m s, N m s^2):
# masses m11..m44 (added mass included) and the damping X = (Xu + Xuu |u|) u, ...
MASS: tuple[float, ...] = (100.0, 109.0, 125.0, 28.8)
DAMPING_LINEAR: tuple[float, ...] = (10.0, 0.0, 10.0, 1.8)
DAMPING_QUADRATIC: tuple[float, ...] = (222.15, 400.18, 225.76, 11.78)


def alpha_of(mass: Sequence[float], damping_quadratic: Sequence[float]) -> list[float]:
    """The paper law's alpha (eq. 38): masses and quadratic damping, interleaved
    [m11, d11, m22, d22, m33, d33, m44, d44]."""
    return [v for m, d in zip(mass, damping_quadratic) for v in (float(m), float(d))]


def body_theta_of(mass: Sequence[float], damping_linear: Sequence[float],
                  damping_quadratic: Sequence[float]) -> list[float]:
    """The body-frame laws' theta: [m11..m44, Xu, Yv, Zw, Nr, Xuu, Yvv, Zww, Nrr]."""
    return [float(v) for v in (*mass, *damping_linear, *damping_quadratic)]


# Table 1 as the laws' parameter vectors
PAPER_ALPHA: tuple[float, ...] = tuple(alpha_of(MASS, DAMPING_QUADRATIC))
PAPER_BODY_THETA: tuple[float, ...] = tuple(body_theta_of(MASS, DAMPING_LINEAR,
                                                          DAMPING_QUADRATIC))
