"""What the controller refuses and when it stops (pure): input checks and the watchdog.

Each check returns a reason (str) for rejecting a message, or None. The node counts
and reports rejections; nothing derived from a rejected message reaches cmd_wrench.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

QUATERNION_NORM_TOLERANCE = 1e-3


def odometry_problem(position, orientation, linear, angular) -> str | None:
    values = (*position, *orientation, *linear, *angular)
    if not all(map(math.isfinite, values)):
        return 'non-finite value'
    norm = math.hypot(*orientation)
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        return f'orientation quaternion norm {norm:.6g} is not 1'
    return None


def jump_problem(previous, position, dt_s: float, max_speed: float) -> str | None:
    """A position change faster than ``max_speed`` (m/s) plus 1 m is implausible for a
    vehicle: a glitch of the navigation filter, not motion."""
    if previous is None or max_speed <= 0.0:
        return None
    dist = math.dist(previous, position)
    if dist > max_speed * max(dt_s, 0.0) + 1.0:
        return f'position jumped {dist:.3g} m in {dt_s:.3g} s'
    return None


@dataclass
class Watchdog:
    """Trips when either input has not arrived for ``timeout_s`` (node clock), but only
    once armed (the node arms it with its first command): before that nothing has been
    commanded, so there is nothing to stop, and discovery may take a while."""

    timeout_s: float
    last_odom: float | None = None
    last_reference: float | None = None
    tripped: bool = False
    armed: bool = False

    def feed_odom(self, now: float) -> None:
        self.last_odom = now

    def feed_reference(self, now: float) -> None:
        self.last_reference = now

    def check(self, now: float) -> tuple[bool, str]:
        """(tripped, reason); updates ``tripped``."""
        if not self.armed or self.last_odom is None:
            return False, 'waiting for the first command'
        late = []
        if now - self.last_odom > self.timeout_s:
            late.append(f'odometry {now - self.last_odom:.2f} s old')
        if self.last_reference is None or now - self.last_reference > self.timeout_s:
            late.append('reference ' + ('missing' if self.last_reference is None
                                        else f'{now - self.last_reference:.2f} s old'))
        self.tripped = bool(late)
        return self.tripped, ', '.join(late) or 'inputs fresh'
