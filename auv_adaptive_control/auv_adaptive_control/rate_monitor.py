"""The odometry rate and delay as the controller measures them, checked against its
gains by the gain rule (pure): what /diagnostics warns about."""
from __future__ import annotations

import math
import statistics
from collections import deque

from .gain_rule import rate_problem, rule_period_and_delay

WINDOW = 50          # samples whose median interval and age are the measured rate, delay
MIN_SAMPLES = 5      # fewer: no measurement yet
RETOLERANCE = 0.1    # relative change of rate or delay that re-evaluates the rule
DELAY_SLACK = 0.005  # s: delay jitter around zero that does not


def moved(last: tuple[float, float] | None, measured: tuple[float, float]) -> bool:
    """Whether a measured (period, delay) differs from ``last`` by RETOLERANCE."""
    if last is None:
        return True
    (p0, d0), (p1, d1) = last, measured
    return abs(p1 - p0) > RETOLERANCE * p0 or abs(d1 - d0) > RETOLERANCE * d0 + DELAY_SLACK


class OdometryRate:
    def __init__(self) -> None:
        self._intervals: deque[float] = deque(maxlen=WINDOW)
        self._ages: deque[float] = deque(maxlen=WINDOW)
        self._checked: tuple[tuple, str | None] | None = None

    def add(self, interval_s: float, age_s: float) -> None:
        """A sample accepted ``interval_s`` after the previous one (by stamp), ``age_s``
        old (node clock minus stamp) when it arrived."""
        if interval_s > 0.0:
            self._intervals.append(interval_s)
            self._ages.append(max(age_s, 0.0))

    @property
    def samples(self) -> int:
        return len(self._intervals)

    @property
    def period_and_delay(self) -> tuple[float, float] | None:
        """Median sample interval and age (s), or None before MIN_SAMPLES samples (the
        median: one gap after an outage does not move it)."""
        if len(self._intervals) < MIN_SAMPLES:
            return None
        return statistics.median(self._intervals), statistics.median(self._ages)

    def problem(self, law: str, mass, k_d, lam, damping, control_period: float | None = None,
                compensation: bool = True, max_prediction: float = 0.0) -> str | None:
        """gain_rule.rate_problem for the measured rate and delay (None until measured),
        or, for a controller commanding every ``control_period`` s, for its period and
        the delay left after prediction (gain_rule.rule_period_and_delay); evaluated
        again only when the gains change or the rate or delay by RETOLERANCE."""
        measured = self.period_and_delay
        if measured is None:
            return None
        period, delay = measured
        gains = (law, tuple(mass), tuple(k_d), tuple(lam), tuple(damping), control_period,
                 compensation, max_prediction)
        if self._checked is not None:
            (last_gains, last_period, last_delay), problem = self._checked
            if gains == last_gains and not moved((last_period, last_delay), measured):
                return problem
        # tens of milliseconds when the rule fails (the needed rate is bisected): on the
        # executor, so only when rate, delay or gains have changed noticeably
        rule_period, rule_delay = rule_period_and_delay(period, delay, control_period,
                                                        compensation, max_prediction)
        subject = None
        if (rule_period, rule_delay) != (period, delay):
            subject = (f'commands at {1.0 / rule_period:.3g} Hz with {rule_delay:.3g} s of the '
                       f'odometry delay left after prediction (odometry at {1.0 / period:.3g} '
                       f'Hz, {delay:.3g} s late) are')
        problem = rate_problem(law, rule_period, rule_delay, mass, k_d, lam, damping, subject)
        self._checked = ((gains, period, delay), problem)
        return problem


def timeout_problem(period: float, output_timeout: float, watchdog_timeout: float,
                    control_period: float | None = None, delay: float = 0.0,
                    stale_timeout: float = math.inf) -> str | None:
    """Why odometry every ``period`` s (``delay`` s late) trips the supervisor between
    samples (no command for output_timeout, no odometry for watchdog_timeout: STALE,
    zero out), or None. A controller commanding every ``control_period`` s is not held
    to output_timeout by the odometry (its own rate is checked with its configuration)
    but stops commanding once the newest state is older than ``stale_timeout``."""
    timeouts = (('watchdog_timeout', watchdog_timeout),) if control_period else (
        ('output_timeout', output_timeout), ('watchdog_timeout', watchdog_timeout))
    short = [f'{name} {value:g} s' for name, value in timeouts if period >= value]
    problems = []
    if short:
        problems.append(f'odometry every {period:.3g} s is not faster than '
                        f'{" and ".join(short)}: the controller goes STALE (zero wrench) '
                        'between samples; raise them above the odometry period')
    if control_period and period + delay >= stale_timeout:
        problems.append(f'odometry every {period:.3g} s, {delay:.3g} s late, is older than '
                        f'stale_timeout {stale_timeout:g} s before the next sample arrives: '
                        'no commands between samples (STALE); raise stale_timeout above '
                        'the period plus the delay')
    return '; '.join(problems) or None


def rate_warning(config, rate: OdometryRate) -> str | None:
    """Why the measured odometry rate and delay are too slow for the gains in force or
    the supervisor's timeouts of a ControllerNodeConfig, or None (also before a
    measurement)."""
    measured = rate.period_and_delay
    if measured is None:
        return None
    problems = [timeout_problem(measured[0], config.output_timeout, config.watchdog_timeout,
                                config.control_period, measured[1],
                                config.stale_timeout_ns / 1e9),
                rate.problem(config.law_name, config.nominal_mass, config.law.k_d,
                             config.law.lam, config.nominal_damping_linear,
                             config.control_period, config.odom_delay_compensation,
                             config.max_prediction)]
    return '; '.join(p for p in problems if p) or None
