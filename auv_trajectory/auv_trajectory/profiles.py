"""Smooth time profiles shared by the trajectories (pure): the quintic smoothstep, its
integral, polynomials with their derivatives, and the heading of a planar velocity."""
from __future__ import annotations

import math

import numpy as np


def smoothstep5(u: float) -> tuple[float, float, float]:
    """Quintic 10u^3 - 15u^4 + 6u^5 on [0, 1] and its first two derivatives in u."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def smoothstep5_integral(u: float) -> float:
    """Integral of smoothstep5 from 0 to u (u in [0, 1]): 2.5u^4 - 3u^5 + u^6; 1/2 at 1."""
    u = min(max(u, 0.0), 1.0)
    return u ** 4 * (2.5 - 3.0 * u + u * u)


# Septic Hermite profiles on [0, 1] with zero acceleration and jerk at both ends
# (ascending coefficients): a U-turn joined C3 to straight legs.
TURN_ALONG = (0.0, 1.0, 0.0, 0.0, -5.0, 6.0, -2.0)          # p = 0 at 0 and 1, p' = 1, -1
TURN_ACROSS = (0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0)  # p = 0 -> 1, p' = 0 at both


def poly_derivatives(coeffs, u: float, order: int) -> list[float]:
    """[p(u), p'(u), ..., p^(order)(u)] of the polynomial with ascending ``coeffs``."""
    c = [float(v) for v in coeffs]
    out = []
    for _ in range(order + 1):
        acc = 0.0
        for v in reversed(c):
            acc = acc * u + v
        out.append(acc)
        c = [j * c[j] for j in range(1, len(c))]
    return out


def heading_of(vel: np.ndarray, acc: np.ndarray, jerk: np.ndarray,
               reference: float) -> tuple[float, float, float]:
    """Yaw along a planar velocity and its two time derivatives.

    psi = angle of (x', y') measured as ``reference`` + the angle from the direction
    ``reference`` (so psi is continuous as long as the velocity stays within +-pi of that
    direction); psi' = (x'y'' - y'x'') / |v|^2; psi'' its derivative (needs the jerk).
    The speed must not be zero.
    """
    vx, vy = float(vel[0]), float(vel[1])
    ax, ay = float(acc[0]), float(acc[1])
    jx, jy = float(jerk[0]), float(jerk[1])
    cr, sr = math.cos(reference), math.sin(reference)
    psi = reference + math.atan2(cr * vy - sr * vx, cr * vx + sr * vy)
    q = vx * vx + vy * vy
    c = vx * ay - vy * ax
    c_dot = vx * jy - vy * jx
    q_dot = 2.0 * (vx * ax + vy * ay)
    return psi, c / q, (c_dot * q - c * q_dot) / (q * q)
