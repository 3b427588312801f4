"""What the controller refuses (pure): input checks and plausibility bounds.

Each check returns a reason (str) for rejecting a message, or None. The node counts
and reports rejections; nothing derived from a rejected message reaches cmd_wrench.
Bounds apply to every sample, the first one included: a finite but absurd value is as
dangerous as a NaN, since the law answers it with an absurd wrench.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

QUATERNION_NORM_TOLERANCE = 1e-3


class OutOfBounds(ValueError):
    """A well-formed input whose values are physically implausible."""


@dataclass(frozen=True)
class InputLimits:
    """Plausibility bounds of odometry and reference samples (SI units, world frame)."""

    max_speed: float = 10.0              # m/s, |linear velocity|
    max_yaw_rate: float = 5.0            # rad/s
    max_acceleration: float = 100.0      # m/s^2
    max_position_jump: float = 1.0       # m beyond max_speed * dt between samples
    max_distance: float = 10_000.0       # m, |position| from the origin


def odometry_problem(position, orientation, linear, angular) -> str | None:
    values = (*position, *orientation, *linear, *angular)
    if not all(map(math.isfinite, values)):
        return 'non-finite value'
    norm = math.hypot(*orientation)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        return f'orientation quaternion norm {norm:.6g} is not 1'
    return None


def odometry_bounds_problem(position, linear, angular, limits: InputLimits) -> str | None:
    """Speed, yaw rate and distance of one sample (norms: the same in any convention)."""
    speed = math.hypot(*linear)
    if speed > limits.max_speed:
        return f'speed {speed:.3g} m/s > max_speed {limits.max_speed:g}'
    if abs(angular[2]) > limits.max_yaw_rate:
        return f'yaw rate {angular[2]:.3g} rad/s beyond max_yaw_rate {limits.max_yaw_rate:g}'
    distance = math.hypot(*position)
    if distance > limits.max_distance:
        return f'position {distance:.3g} m from the origin > max_distance {limits.max_distance:g}'
    return None


def jump_problem(previous, position, dt_s: float, limits: InputLimits) -> str | None:
    """A position change faster than ``max_speed`` plus ``max_position_jump`` is
    implausible for a vehicle: a glitch of the navigation filter, not motion."""
    if previous is None:
        return None
    dist = math.dist(previous, position)
    if dist > limits.max_speed * max(dt_s, 0.0) + limits.max_position_jump:
        return f'position jumped {dist:.3g} m in {dt_s:.3g} s'
    return None


def acceleration_problem(previous_velocity, velocity, dt_s: float,
                         limits: InputLimits) -> str | None:
    """The velocity change between two samples over their time step."""
    if previous_velocity is None or dt_s <= 0.0:
        return None
    acc = math.dist(previous_velocity, velocity) / dt_s
    if acc > limits.max_acceleration:
        return f'acceleration {acc:.3g} m/s^2 > max_acceleration {limits.max_acceleration:g}'
    return None


def reference_bounds_problem(fields: dict[str, np.ndarray], limits: InputLimits) -> str | None:
    """The peaks of a reference window (arrays per point, as cdr.reference_arrays gives
    them) against the bounds."""
    checks = (('speed', 'linear_velocity', 'max_speed', 'm/s'),
              ('acceleration', 'linear_acceleration', 'max_acceleration', 'm/s^2'),
              ('distance', 'translation', 'max_distance', 'm'))
    for what, name, bound, unit in checks:
        peak = float(np.max(np.linalg.norm(fields[name], axis=1), initial=0.0))
        if peak > getattr(limits, bound):
            return f'{what} {peak:.3g} {unit} > {bound} {getattr(limits, bound):g}'
    yaw_rate = float(np.max(np.abs(fields['angular_velocity'][:, 2]), initial=0.0))
    if yaw_rate > limits.max_yaw_rate:
        return f'yaw rate {yaw_rate:.3g} rad/s > max_yaw_rate {limits.max_yaw_rate:g}'
    return None
