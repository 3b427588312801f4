"""Whether a navigation solution agrees with itself (pure): its positions and headings
against its own velocities and yaw rates.

A track follows the odometry: dead-reckoned from sample to sample by the velocities the
samples report, and pulled towards each accepted position with the time constant
tau = max_position_jump / max_velocity_mismatch. A sample is inconsistent when
  - its position is more than max_position_jump from the track (a jump; or a creep: a
    position moving faster than its velocity says by more than max_velocity_mismatch
    drifts that far from the track within about tau), or its heading more than
    max_heading_jump from the track's (a heading jump or creep); both bounds grow by
    the factor 1 + dt / tau over a gap of dt without samples;
  - it is the third of three successive steps, each larger than max_chatter_step (or
    max_chatter_turn) beyond what the velocity explains and each reversing the one
    before, within CHATTER_WINDOW_S (chatter: a solution that flips between two
    values). A jump and its return are two steps, one reversal: not chatter.
An inconsistent sample is not followed and does not pull the track; the track is still
dead-reckoned through it, so a jump stays a jump however long it lasts and a position
that returns to where the vehicle is becomes consistent again.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from auv_common.core.frames import wrap_angle
from auv_common.core.input_checks import InputLimits

CHATTER_WINDOW_S = 1.0
CHATTER_REVERSALS = 2         # reversals within the window that make chatter


@dataclass
class NavigationTrack:
    """The track of one odometry source (empty until its first sample)."""

    t_ns: int | None = None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)     # the track, NED
    heading: float = 0.0
    velocity: tuple[float, ...] = (0.0, 0.0, 0.0)               # the last sample's, world
    yaw_rate: float = 0.0
    last_position: tuple[float, ...] = (0.0, 0.0, 0.0)          # the last sample's
    last_heading: float = 0.0
    last_step: tuple[float, ...] | None = None      # its unexplained step, normalised
    reversals: deque = field(default_factory=deque)             # their stamps, s

    def forget(self) -> None:
        """The next sample starts a new track."""
        self.t_ns, self.last_step = None, None
        self.reversals.clear()

    def check(self, t_ns: int, position, heading: float, velocity, yaw_rate: float,
              limits: InputLimits) -> tuple[str, str] | None:
        """(rejection, why) if the sample at ``t_ns`` (NED position, heading, world
        velocity, yaw rate) disagrees with the track: ``odom_jump`` or ``odom_chatter``;
        None if it agrees. The track moves on to it either way."""
        if self.t_ns is None or t_ns <= self.t_ns:
            self._start(t_ns, position, heading, velocity, yaw_rate)
            return None
        dt = (t_ns - self.t_ns) / 1e9
        tau = limits.max_position_jump / limits.max_velocity_mismatch
        v = [0.5 * (a + b) * dt for a, b in zip(self.velocity, velocity)]
        turn = 0.5 * (self.yaw_rate + yaw_rate) * dt
        predicted = [p + d for p, d in zip(self.position, v)]
        predicted_heading = self.heading + turn
        off = [a - b for a, b in zip(position, predicted)]
        off_heading = wrap_angle(heading - predicted_heading)
        growth = 1.0 + dt / tau
        problem = None
        distance = math.hypot(*off)
        if distance > limits.max_position_jump * growth:
            problem = ('odom_jump', f'position {distance:.3g} m from where its velocity puts '
                       f'it (max_position_jump {limits.max_position_jump:g} m)')
        elif abs(off_heading) > limits.max_heading_jump * growth:
            problem = ('odom_jump', f'heading {off_heading:.3g} rad from where its yaw rate '
                       f'puts it (max_heading_jump {limits.max_heading_jump:g} rad)')
        chatter = self._chatter(t_ns, position, heading, v, turn, limits)
        if problem is None and chatter:
            problem = ('odom_chatter', chatter)
        if problem is None:
            g = min(1.0, dt / tau)
            self.position = tuple(p + g * d for p, d in zip(predicted, off))
            self.heading = wrap_angle(predicted_heading + g * off_heading)
        else:       # dead reckoning only: the sample does not pull the track
            self.position, self.heading = tuple(predicted), wrap_angle(predicted_heading)
        self.t_ns, self.velocity, self.yaw_rate = t_ns, tuple(velocity), yaw_rate
        return problem

    def _start(self, t_ns, position, heading, velocity, yaw_rate) -> None:
        self.forget()
        self.t_ns, self.position, self.heading = t_ns, tuple(position), heading
        self.velocity, self.yaw_rate = tuple(velocity), yaw_rate
        self.last_position, self.last_heading = tuple(position), heading

    def _chatter(self, t_ns: int, position, heading: float, moved, turned: float,
                 limits: InputLimits) -> str | None:
        """The chatter rule of the module docstring (the step of this sample from the
        last one, beyond what the mean velocity over the step explains)."""
        step = [(a - b - m) / limits.max_chatter_step
                for a, b, m in zip(position, self.last_position, moved)]
        step.append(wrap_angle(heading - self.last_heading - turned) / limits.max_chatter_turn)
        self.last_position, self.last_heading = tuple(position), heading
        large = math.hypot(*step) > 1.0
        previous, self.last_step = self.last_step, (step if large else None)
        now = t_ns / 1e9
        while self.reversals and now - self.reversals[0] > CHATTER_WINDOW_S:
            self.reversals.popleft()
        if large and previous is not None and sum(a * b for a, b in zip(step, previous)) < 0:
            self.reversals.append(now)
        if len(self.reversals) < CHATTER_REVERSALS:
            return None
        return (f'chattering: {len(self.reversals) + 1} steps back and forth in '
                f'{now - self.reversals[0]:.2g} s, each beyond max_chatter_step '
                f'{limits.max_chatter_step:g} m or max_chatter_turn '
                f'{limits.max_chatter_turn:g} rad of what its velocity explains')
