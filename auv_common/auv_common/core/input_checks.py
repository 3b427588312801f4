"""What the controller refuses (pure): input checks and plausibility bounds.

Each check returns a reason (str) for rejecting a message, or None. The node counts
and reports rejections; nothing derived from a rejected message reaches cmd_wrench.
Bounds apply to every sample, the first one included: a finite but absurd value is as
dangerous as a NaN, since the law answers it with an absurd wrench. Every check but
the first reads the numbers in NED / FRD (frames.py converts them first).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from auv_common.core import frames

QUATERNION_NORM_TOLERANCE = 1e-3


@dataclass(frozen=True)
class InputLimits:
    """Plausibility bounds of odometry and reference samples (SI units, world frame)."""

    max_speed: float = 10.0              # m/s, |linear velocity|
    max_yaw_rate: float = 5.0            # rad/s, |angular velocity|
    max_acceleration: float = 100.0      # m/s^2
    max_position_jump: float = 1.0       # m from where the odometry's velocity puts it
    max_distance: float = 10_000.0       # m, |position| from the origin
    # the 4-DOF laws take roll and pitch as zero: beyond this, odometry is not followed
    # and a reference is refused
    max_roll_pitch: float = 0.5          # rad
    max_yaw_acceleration: float = 10.0   # rad/s^2, of a reference
    max_heading_jump: float = 0.3        # rad from where the odometry's yaw rate puts it
    max_velocity_mismatch: float = 1.0   # m/s the position may drift from its velocity
    max_position_step: float = 0.25      # m from the last sample beyond its velocity
    max_heading_step: float = 0.1        # rad from the last sample beyond its yaw rate
    max_reference_step: float = 0.25     # m: a reference moving more than its velocity


def odometry_problem(position, orientation, linear, angular) -> str | None:
    values = (*position, *orientation, *linear, *angular)
    if not all(map(math.isfinite, values)):
        return 'non-finite value'
    norm = math.hypot(*orientation)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        return f'orientation quaternion norm {norm:.6g} is not 1'
    return None


def odometry_bounds_problem(position, linear, angular, limits: InputLimits) -> str | None:
    """Speed, turn rate and distance of one sample (norms: the same in any convention)."""
    speed = math.hypot(*linear)
    if speed > limits.max_speed:
        return f'speed {speed:.3g} m/s > max_speed {limits.max_speed:g}'
    turn = math.hypot(*angular)
    if turn > limits.max_yaw_rate:
        return f'turn rate {turn:.3g} rad/s > max_yaw_rate {limits.max_yaw_rate:g}'
    distance = math.hypot(*position)
    if distance > limits.max_distance:
        return f'position {distance:.3g} m from the origin > max_distance {limits.max_distance:g}'
    return None


def attitude_problem(orientation_ned_frd, limits: InputLimits) -> str | None:
    """Roll or pitch (ZYX) of an FRD body in NED beyond ``max_roll_pitch``: the 4-DOF
    laws would read its heave and heading wrongly (an inverted vehicle reads as level
    with its heave reversed; a pitch beyond 90 degrees as a heading turned by pi)."""
    if orientation_ned_frd[0] == 0.0 and orientation_ned_frd[1] == 0.0:
        return None                             # a yaw only: level
    roll, pitch = frames.quaternion_to_roll_pitch(*orientation_ned_frd)
    bound = limits.max_roll_pitch
    if abs(roll) > bound or abs(pitch) > bound:
        what = ' (inverted)' if abs(roll) > 0.5 * math.pi else ''
        return (f'roll {roll:.3g} rad{what}, pitch {pitch:.3g} rad beyond max_roll_pitch '
                f'{bound:g}: the 4-DOF laws take the vehicle as level')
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


# --- reference windows (arrays per point, as ReferenceWindow.arrays gives them, NED) ---
# numpy on arrays of a few dozen rows: what each call costs is its overhead, so the peaks
# are taken of squared norms (einsum) and the yaw-only rotations of a 4-DOF path skip
# the roll and pitch arithmetic
def _peak_norm(a: np.ndarray) -> float:
    squares = np.einsum('ij,ij->i', a, a)
    return math.sqrt(float(squares.max())) if squares.size else 0.0


def reference_bounds_problem(fields: Mapping[str, np.ndarray],
                             limits: InputLimits) -> str | None:
    """The peaks of a reference window against the bounds."""
    checks = (('speed', 'linear_velocity', 'max_speed', 'm/s'),
              ('acceleration', 'linear_acceleration', 'max_acceleration', 'm/s^2'),
              ('distance', 'translation', 'max_distance', 'm'),
              ('turn rate', 'angular_velocity', 'max_yaw_rate', 'rad/s'))
    for what, name, bound, unit in checks:
        peak = _peak_norm(fields[name])
        if peak > getattr(limits, bound):
            return f'{what} {peak:.3g} {unit} > {bound} {getattr(limits, bound):g}'
    yaw_acc = _peak_abs(fields['angular_acceleration'][:, 2])
    if yaw_acc > limits.max_yaw_acceleration:
        return (f'yaw acceleration {yaw_acc:.3g} rad/s^2 > max_yaw_acceleration '
                f'{limits.max_yaw_acceleration:g}')
    return None


def _yaw_only(q: np.ndarray) -> bool:
    return not q[:, :2].any()


def reference_attitude_problem(fields: Mapping[str, np.ndarray],
                               limits: InputLimits) -> str | None:
    """Roll or pitch in a window's rotations beyond ``max_roll_pitch``: a 4-DOF law
    tracks the heading only, and past the bound the heading itself is not meaningful."""
    q = fields['rotation']
    if _yaw_only(q):
        return None
    roll, pitch = frames.quaternion_to_roll_pitch(q[:, 0], q[:, 1], q[:, 2], q[:, 3],
                                                  frames.ARRAY_MATH)
    peak = float(np.max(np.maximum(np.abs(roll), np.abs(pitch)), initial=0.0))
    if peak > limits.max_roll_pitch:
        return (f'roll or pitch {peak:.3g} rad beyond max_roll_pitch {limits.max_roll_pitch:g}'
                ': a 4-DOF law tracks x, y, z and heading only')
    return None


def headings(fields: Mapping[str, np.ndarray]) -> np.ndarray:
    """The heading (ZYX yaw) of every point of a window."""
    q = fields['rotation']
    if _yaw_only(q):
        return 2.0 * np.arctan2(q[:, 2], q[:, 3])
    return frames.quaternion_to_yaw(q[:, 0], q[:, 1], q[:, 2], q[:, 3], frames.ARRAY_MATH)


def _peak_abs(a: np.ndarray) -> float:
    return float(np.abs(a).max()) if a.size else 0.0


def _peak_turn(turned: np.ndarray) -> float:
    return _peak_abs((turned + math.pi) % (2.0 * math.pi) - math.pi)


def reference_jump_problem(t_ns: np.ndarray, fields: Mapping[str, np.ndarray],
                           heading: np.ndarray, limits: InputLimits) -> str | None:
    """Successive points of one window (``heading``: theirs) that move further than
    their velocities say (by more than ``max_reference_step``, or ``max_heading_jump``
    in heading)."""
    if len(t_ns) < 2:
        return None
    half_dt = (t_ns[1:] - t_ns[:-1]) * 0.5e-9
    tr, vel = fields['translation'], fields['linear_velocity']
    moved = tr[1:] - tr[:-1] - (vel[1:] + vel[:-1]) * half_dt[:, None]
    step = _peak_norm(moved)
    if step > limits.max_reference_step:
        return (f'points {step:.3g} m apart beyond what their velocity says '
                f'(max_reference_step {limits.max_reference_step:g})')
    rate = fields['angular_velocity'][:, 2]
    turn = _peak_turn(heading[1:] - heading[:-1] - (rate[1:] + rate[:-1]) * half_dt)
    if turn > limits.max_heading_jump:
        return (f'points {turn:.3g} rad apart in heading beyond what their yaw rate says '
                f'(max_heading_jump {limits.max_heading_jump:g})')
    return None


def reference_step_problem(previous_t_ns: np.ndarray, previous: Mapping[str, np.ndarray],
                           previous_heading: np.ndarray, t_ns: np.ndarray,
                           fields: Mapping[str, np.ndarray], heading: np.ndarray,
                           limits: InputLimits) -> str | None:
    """A window that disagrees with the previous one where their times overlap (by more
    than ``max_reference_step``, or ``max_heading_jump`` in heading): a path that jumps
    between windows, which the law would answer with a step of force each time."""
    first, last = np.searchsorted(t_ns, (previous_t_ns[0], previous_t_ns[-1] + 1))
    if first >= last:
        return None
    t = t_ns[first:last]
    at = np.searchsorted(previous_t_ns, t)
    if (previous_t_ns[at] == t).all():          # on the same time grid (the usual case)
        before, before_heading = previous['translation'][at], previous_heading[at]
    else:
        columns = previous['translation'].T
        before = np.column_stack([np.interp(t, previous_t_ns, c) for c in columns])
        before_heading = np.interp(t, previous_t_ns, np.unwrap(previous_heading))
    step = _peak_norm(fields['translation'][first:last] - before)
    if step > limits.max_reference_step:
        return (f'{step:.3g} m from the previous window at the same time '
                f'(max_reference_step {limits.max_reference_step:g})')
    turn = _peak_turn(heading[first:last] - before_heading)
    if turn > limits.max_heading_jump:
        return (f'{turn:.3g} rad in heading from the previous window at the same time '
                f'(max_heading_jump {limits.max_heading_jump:g})')
    return None
