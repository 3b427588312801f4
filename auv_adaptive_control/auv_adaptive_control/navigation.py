"""Whether a navigation solution agrees with itself (pure): its positions and headings
against its own velocities and yaw rates.

A track follows the odometry: dead-reckoned from sample to sample by the body velocities
the samples report, turned by the track's own heading (dead-reckoned by the yaw rates:
a heading that jumps does not turn the track), and pulled towards each accepted sample
with the time constant tau = max_position_jump / max_velocity_mismatch. A velocity
change beyond max_acceleration is refused first and not used at all. A sample within
max_position_step of the track (and max_heading_step of its heading) agrees; one
further off disagrees when
  - its step from the sample before, beyond what their mean velocity explains, is longer
    than max_position_step (or turns further than max_heading_step): a jump, each step
    of a solution that chatters between two values, each step of one that creeps
    faster than its velocity says;
  - or its position is more than max_position_jump from the track (its heading more
    than max_heading_jump): a jump that stays, or a creep in steps too small to see
    alone (faster than its velocity by more than max_velocity_mismatch, it drifts that
    far from the track within about tau).
Each bound grows by the factor 1 + dt / tau over a gap of dt between samples. A sample
that disagrees is not followed and does not pull the track; the track is still
dead-reckoned through it, so a jump stays a jump however long it lasts, and a solution
that comes back to where the vehicle is agrees again.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from auv_common.core.frames import rotate_to_world, wrap_angle
from auv_common.core.input_checks import InputLimits, acceleration_problem


@dataclass
class NavigationTrack:
    """The track of one odometry source (empty until its first sample)."""

    t_ns: int | None = None
    position: tuple[float, ...] = (0.0, 0.0, 0.0)       # the track, NED
    heading: float = 0.0
    velocity: tuple[float, ...] = (0.0, 0.0, 0.0)       # the last sample's, FRD body
    yaw_rate: float = 0.0
    last_position: tuple[float, ...] = (0.0, 0.0, 0.0)  # the last sample's
    last_heading: float = 0.0

    def forget(self) -> None:
        """The next sample starts a new track."""
        self.t_ns = None

    def check(self, t_ns: int, position, heading: float, velocity, yaw_rate: float,
              limits: InputLimits) -> tuple[str, str] | None:
        """(rejection, why) if the sample at ``t_ns`` (NED position, heading, FRD body
        velocity, yaw rate) disagrees with the track: ``odom_bounds`` (its acceleration)
        or ``odom_jump``; None if it agrees. The track moves on to it unless its
        acceleration is refused. (Scalar arithmetic: it runs for every sample.)"""
        if self.t_ns is None or t_ns <= self.t_ns:
            self._start(t_ns, position, heading, velocity, yaw_rate)
            return None
        dt = (t_ns - self.t_ns) * 1e-9
        turned = 0.5 * (self.yaw_rate + yaw_rate) * dt
        predicted_heading = self.heading + turned
        before = _world(self.heading, self.velocity)
        now = _world(predicted_heading, velocity)
        problem = acceleration_problem(before, now, dt, limits)
        if problem:
            return 'odom_bounds', problem
        half = 0.5 * dt
        mx, my, mz = (before[0] + now[0]) * half, (before[1] + now[1]) * half, \
            (before[2] + now[2]) * half
        x, y, z = position
        (lx, ly, lz), (tx, ty, tz) = self.last_position, self.position
        step = math.hypot(x - lx - mx, y - ly - my, z - lz - mz)
        step_heading = wrap_angle(heading - self.last_heading - turned)
        ox, oy, oz = x - tx - mx, y - ty - my, z - tz - mz
        off_heading = wrap_angle(heading - predicted_heading)
        distance = math.hypot(ox, oy, oz)
        growth = 1.0 + dt * limits.max_velocity_mismatch / limits.max_position_jump
        if (distance <= limits.max_position_step * growth
                and abs(off_heading) <= limits.max_heading_step * growth):
            problem = None                      # on the track (back on it after a jump)
        elif step > limits.max_position_step * growth:
            problem = (f'position stepped {step:.3g} m beyond what its velocity says '
                       f'(max_position_step {limits.max_position_step:g} m)')
        elif abs(step_heading) > limits.max_heading_step * growth:
            problem = (f'heading stepped {step_heading:.3g} rad beyond what its yaw rate '
                       f'says (max_heading_step {limits.max_heading_step:g} rad)')
        elif distance > limits.max_position_jump * growth:
            problem = (f'position {distance:.3g} m from where its velocity puts it '
                       f'(max_position_jump {limits.max_position_jump:g} m)')
        elif abs(off_heading) > limits.max_heading_jump * growth:
            problem = (f'heading {off_heading:.3g} rad from where its yaw rate puts it '
                       f'(max_heading_jump {limits.max_heading_jump:g} rad)')
        # dead reckoning, and drawn towards the sample (time constant tau) if it agrees
        g = 0.0 if problem else min(1.0, growth - 1.0)
        self.position = (tx + mx + g * ox, ty + my + g * oy, tz + mz + g * oz)
        self.heading = wrap_angle(predicted_heading + g * off_heading)
        self.t_ns, self.velocity, self.yaw_rate = t_ns, velocity, yaw_rate
        self.last_position, self.last_heading = position, heading
        return None if problem is None else ('odom_jump', problem)

    def _start(self, t_ns, position, heading, velocity, yaw_rate) -> None:
        self.t_ns, self.position, self.heading = t_ns, tuple(position), heading
        self.velocity, self.yaw_rate = tuple(velocity), yaw_rate
        self.last_position, self.last_heading = tuple(position), heading


def _world(heading: float, body) -> tuple[float, float, float]:
    """An FRD body vector in NED, turned by ``heading`` (frames.rotate_to_world)."""
    x, y, z, _ = rotate_to_world(heading, (body[0], body[1], body[2], 0.0))
    return (x, y, z)
