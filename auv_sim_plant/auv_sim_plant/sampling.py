"""Odometry at a sensor's rate and delay (pure): a zero-order hold of the measurement
with a delay line, the one place the offline run lowers the rate of what the controller
sees. A sample is taken every ``every`` plant steps and reaches the controller
``delay_steps`` steps later; until the next one arrives the controller has nothing new
(its last command is held). every = 1, delay_steps = 0: every step, at once."""
from __future__ import annotations

from collections import deque
from typing import Any

from auv_common.core.validation import finite_scalar

MAX_DELAY_S = 10.0


def steps_of(name: str, seconds: float, dt: float) -> int:
    """``seconds`` as a whole number of plant steps ``dt``, or ValueError."""
    steps = round(seconds / dt)
    if abs(steps * dt - seconds) > 1e-9 * max(1.0, seconds):
        raise ValueError(f'{name} ({seconds} s) must be a whole number of plant steps '
                         f'dt ({dt} s)')
    return steps


def sampling_steps(rate: float, delay: float, dt: float) -> tuple[int, int]:
    """(every, delay_steps) of odometry at ``rate`` Hz (0: every step) arriving
    ``delay`` s late, for the plant step ``dt``."""
    finite_scalar('odom_rate', rate, low=0.0, high=1.0 / dt)
    finite_scalar('odom_delay', delay, low=0.0, high=MAX_DELAY_S)
    every = 1 if rate == 0.0 else steps_of('the odometry period 1/odom_rate', 1.0 / rate, dt)
    return max(every, 1), steps_of('odom_delay', delay, dt)


class OdometryLine:
    def __init__(self, every: int = 1, delay_steps: int = 0) -> None:
        if every < 1 or delay_steps < 0:
            raise ValueError(f'every must be >= 1 and delay_steps >= 0, got {every}, '
                             f'{delay_steps}')
        self.every, self.delay_steps = every, delay_steps
        self._line: deque[tuple[int, Any]] = deque()
        # every sample passes on at once: push(k, sample) is (k, sample)
        self.at_once = every == 1 and delay_steps == 0

    def push(self, k: int, sample: Any) -> tuple[int, Any] | None:
        """Step ``k`` with the measurement ``sample`` of its state: (k_taken, sample) of
        the measurement that reaches the controller at step k, or None."""
        if self.at_once:
            return k, sample
        if k % self.every == 0:
            self._line.append((k, sample))
        if self._line and self._line[0][0] + self.delay_steps <= k:
            return self._line.popleft()
        return None
