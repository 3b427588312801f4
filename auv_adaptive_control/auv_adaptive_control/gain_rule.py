"""Gains for a sample rate and a delay (pure): the discrete-time analysis of the
tracking-error loop under the law (docs/sensor-rates.md derives it).

Per axis, near the reference with the estimate at the nominal vehicle, the law is a
PD loop on the error e of a mass M with the nominal linear damping d (the quadratic
damping, which depends on the speed, left out: it only helps):

    M e'' + d e' = u,   u = -kp e - kv e'
    paper, pd:                  kp = K_D Lambda,  kv = K_D
    slotine-li, computed-torque: kp = K_D Lambda,  kv = K_D + M Lambda

The state is measured every T seconds and the command computed from it acts d seconds
later (d = n T + delta, 0 <= delta < T), held until the next one: exactly, over one
period, x(k+1) = Phi(T) x(k) + Gamma1 u(k-n-1) + Gamma0 u(k-n) with Phi(t) = e^(A t),
G(t) = int_0^t e^(A s) B ds, Gamma0 = G(T - delta), Gamma1 = Phi(T - delta) G(delta).
The loop converges iff every eigenvalue of that
(n + 3)-state recursion lies inside the unit circle.

The rule: keep the given gains if the loop has two margins: it still converges with
the gains doubled (a gain margin of 2: a vehicle half as heavy as the controller
assumes, or an estimate twice too large) and with the odometry one more period late (a
delay margin of one sample: the phase a lightly damped loop such as the paper law's
lacks first). Otherwise lower Lambda (the fast pole, and the stiffness K_D Lambda) by
the largest factor that restores both, and K_D as well only if Lambda alone cannot.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from auv_common.core.validation import finite_scalar, finite_vector

from .laws import get_law

GAIN_MARGIN = 2.0
MAX_PERIOD = 10.0                # s
MIN_PERIOD = 1e-3                # s: the fastest rate the rule is asked about
MIN_SCALE = 1e-4                 # below this a gain is as good as off: refused
BISECTION_STEPS = 40


def loop_gains(law: str, k_d: float, lam: float, mass: float) -> tuple[float, float]:
    """(kp, kv) of one axis: the law's linear feedback on the error and its rate (the
    registered law says whether the rate feedback has the M Lambda term)."""
    momentum = get_law(law).momentum_feedback
    return k_d * lam, k_d + (mass * lam if momentum else 0.0)


def _zoh(a: float, tau: float, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^(A tau), int_0^tau e^(A s) B ds) of e'' = -a e' + u / M, state [e, e']."""
    if a * tau < 1e-6:            # the double integrator (series to first order in a)
        return (np.array([[1.0, tau - a * tau * tau / 2.0], [0.0, 1.0 - a * tau]]),
                np.array([tau * tau / 2.0, tau]) / mass)
    decay = np.exp(-a * tau)
    grow = (1.0 - decay) / a
    return np.array([[1.0, grow], [0.0, decay]]), np.array([(tau - grow) / a, grow]) / mass


def closed_loop_radius(kp: float, kv: float, mass: float, period: float, delay: float,
                       damping: float = 0.0) -> float:
    """Spectral radius of the sampled, delayed PD loop of one axis (< 1: converges);
    ``damping``: the plant's linear damping (N s/m or N m s), 0 to leave it out."""
    n = int(delay // period)
    delta = delay - n * period
    if delta > period * (1.0 - 1e-12):      # rounding of delay // period
        n, delta = n + 1, 0.0
    a_damp = damping / mass
    phi, _ = _zoh(a_damp, period, mass)
    phi_rest, gamma0 = _zoh(a_damp, period - delta, mass)
    gamma1 = phi_rest @ _zoh(a_damp, delta, mass)[1]
    # state [e, e', u(k-1), ..., u(k-n-1)]: n + 3 entries; u(k) = -kp e(k) - kv e'(k)
    size = n + 3
    a = np.zeros((size, size))
    feedback = -np.array([kp, kv])
    a[:2, :2] = phi
    if n == 0:                    # u(k) acts after delta within this period
        a[:2, :2] += np.outer(gamma0, feedback)
    else:
        a[:2, 1 + n] += gamma0    # u(k-n) is buffer entry n (entries start at u(k-1))
    a[:2, 2 + n] += gamma1        # u(k-n-1)
    a[2, :2] = feedback           # the newest buffer entry becomes u(k)
    for i in range(3, size):
        a[i, i - 1] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def converges(law: str, k_d: float, lam: float, mass: float, period: float, delay: float,
              margin: float = 1.0, damping: float = 0.0) -> bool:
    """Whether the loop of one axis converges with its gains multiplied by ``margin``."""
    kp, kv = loop_gains(law, k_d, lam, mass)
    return closed_loop_radius(margin * kp, margin * kv, mass, period, delay, damping) < 1.0


def robust(law: str, k_d: float, lam: float, mass: float, period: float, delay: float,
           damping: float = 0.0, margin: float = GAIN_MARGIN) -> bool:
    """The rule's test of one axis: converges with the gains x ``margin`` and with the
    odometry one period later than ``delay``."""
    return (converges(law, k_d, lam, mass, period, delay, margin, damping)
            and converges(law, k_d, lam, mass, period, delay + period, 1.0, damping))


def _largest_scale(ok) -> float | None:
    """The largest c in [MIN_SCALE, 1] with ok(c) (bisection, ok monotone near it)."""
    if ok(1.0):
        return 1.0
    if not ok(MIN_SCALE):
        return None
    low, high = MIN_SCALE, 1.0
    for _ in range(BISECTION_STEPS):
        mid = (low * high) ** 0.5
        low, high = (mid, high) if ok(mid) else (low, mid)
    return low


def gains_for_rate(law: str, period: float, delay: float, mass: Sequence[float],
                   k_d: Sequence[float], lam: Sequence[float],
                   damping: Sequence[float] = (0.0,) * 4,
                   margin: float = GAIN_MARGIN) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(K_D, Lambda) for odometry every ``period`` s arriving ``delay`` s late, from the
    given (default) gains, per axis, for the nominal ``mass`` (4) and linear ``damping``
    (4, the nominal vehicle's: what the plant surely adds to the loop)."""
    period = finite_scalar('sample period', period, low=0.0, high=MAX_PERIOD, low_open=True)
    delay = finite_scalar('delay', delay, low=0.0, high=MAX_PERIOD)
    mass = finite_vector('mass', mass, 4, positive=True)
    k_d = finite_vector('k_d', k_d, 4, positive=True)
    lam = finite_vector('lambda', lam, 4, positive=True)
    damping = finite_vector('damping', damping, 4, nonnegative=True)
    out_kd, out_lam = [], []
    for m, kd, la, dl in zip(mass, k_d, lam, damping):
        c = _largest_scale(lambda c: robust(law, kd, c * la, m, period, delay, dl, margin))
        if c is not None:
            out_kd.append(kd)
            out_lam.append(c * la)
            continue
        c = _largest_scale(lambda c: robust(law, c * kd, c * la, m, period, delay, dl,
                                            margin))
        if c is None:
            raise ValueError(f'no gains converge with odometry every {period} s, {delay} s '
                             'late (the loop is too slow for this vehicle)')
        out_kd.append(c * kd)
        out_lam.append(c * la)
    return tuple(out_kd), tuple(out_lam)


AXES = ('x', 'y', 'z', 'yaw')
RATE_BISECTION_STEPS = 12     # the needed rate to 0.3 % (a message, not a gain)


def fastest_needed_rate(law: str, k_d: float, lam: float, mass: float, delay: float,
                        damping: float = 0.0) -> float | None:
    """The lowest odometry rate (Hz) at which one axis passes the rule's test with its
    gains and ``delay``, or None if none up to 1 / MIN_PERIOD does."""
    if not robust(law, k_d, lam, mass, MIN_PERIOD, delay, damping):
        return None
    low, high = MIN_PERIOD, MAX_PERIOD      # robust at low; find the largest such period
    if robust(law, k_d, lam, mass, high, delay, damping):
        return 1.0 / high
    for _ in range(RATE_BISECTION_STEPS):
        mid = (low * high) ** 0.5
        low, high = (mid, high) if robust(law, k_d, lam, mass, mid, delay, damping) else (low, mid)
    return 1.0 / low


def rate_problem(law: str, period: float, delay: float, mass: Sequence[float],
                 k_d: Sequence[float], lam: Sequence[float],
                 damping: Sequence[float] = (0.0,) * 4,
                 subject: str | None = None) -> str | None:
    """Why odometry every ``period`` s, ``delay`` s late, is too slow for the gains (the
    axes that fail the rule's test and the rate each needs), or None. ``subject``: what
    the message says is too slow (default: the odometry at that rate and delay)."""
    slow = []
    for axis, m, kd, la, dl in zip(AXES, mass, k_d, lam, damping):
        if robust(law, kd, la, m, period, delay, dl):
            continue
        need = fastest_needed_rate(law, kd, la, m, delay, dl)
        slow.append(f'{axis} needs {need:.3g} Hz' if need else
                    f'{axis} keeps them at no rate with this delay')
    if not slow:
        return None
    subject = subject or f'odometry at {1.0 / period:.3g} Hz, {delay:.3g} s late, is'
    return (f'{subject} too slow for K_D and '
            f'Lambda with the margins of the gain rule ({"; ".join(slow)}): gain_preset '
            'auto lowers them for the rate')


def rule_period_and_delay(odom_period: float | None, odom_delay: float,
                          control_period: float | None = None, compensation: bool = True,
                          max_prediction: float = 0.0) -> tuple[float, float]:
    """(period, delay) the rule is applied to for odometry every ``odom_period`` s
    (None: not known) ``odom_delay`` s late and a controller that commands every
    ``control_period`` s (None: it answers each sample).

    A controller at its own rate that predicts the newest state to the time of each
    command through the nominal model (prediction.py) closes, on the rule's nominal
    plant, a loop at its own period without delay, except for the part of the newest
    sample's age (up to the delay plus one odometry period) beyond the prediction's
    horizon ``max_prediction``. Without the prediction the feedback is only as new as
    the odometry: the rule then sees the odometry's period and delay."""
    if control_period is not None and compensation:
        oldest = odom_delay + (odom_period or 0.0)
        return control_period, max(0.0, oldest - max_prediction)
    if odom_period is None:
        raise ValueError('the odometry rate is needed: without delay compensation the '
                         'feedback is only as new as the odometry')
    return odom_period, odom_delay
