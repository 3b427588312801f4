"""An exciting trajectory (pure numpy): sums of sinusoids on x, y, z and psi, designed so
that the body-frame adaptive law sees persistent excitation of all 12 parameters
(docs/control.md 4) within the actuator limits.

Each axis is a sum of three sinusoids at incommensurate frequencies (w0 times square
roots of distinct primes, different for every axis, so no two signals are correlated):
a slow one of large amplitude (speeds up to a few dm/s: linear against quadratic
damping), a middle one and a fast small one (accelerations: the masses). Because the
yaw swings by about +-1.2 rad while x and y move, the body velocities u, v and the yaw
rate r all vary together, which excites the Coriolis terms (m11 u r, m22 v r,
(m22 - m11) u v). The whole signal is multiplied by a quintic ramp b(t / T_r) from 0 to
1, so the reference starts at rest at ``center`` and is C2 throughout.

With the defaults (amplitude 1, w0 = 0.1 rad/s) the body speeds reach about 0.5 m/s
(u, v), 0.8 m/s (w), 0.4 rad/s (r), and the wrench the Table-1 vehicle needs
(M nu' + C nu + D nu) peaks at about 33 %, 53 %, 49 %, 12 % of 200 N surge, 200 N sway,
300 N heave, 50 N m yaw (over 40 000 s); auv_sim_plant/test/test_excite_wrench.py
checks that it stays within 70 % with the plant's inverse dynamics, and test_paths.py
that the 12-column regressor is well conditioned along it. Forces grow with the
amplitude times w0 (damping) and w0^2 (inertia): scale with care.

For a vehicle, :meth:`Excite.within` scales the sinusoids (keeping their shape per axis)
to the largest whose bounds (:meth:`Excite.peak_rates`) meet a speed, an acceleration, a
yaw rate and a yaw acceleration (a vehicle profile's trajectory limits): the bounds add up
every component's peak, ramp included, so the reference stays within the limits at
every instant (below the binding one, as the components never all peak at once).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from auv_common.core.reference import ReferenceSample
from auv_common.core.validation import finite_scalar, finite_vector

from .profiles import smoothstep5

# the quintic ramp's largest first and second derivatives in u: 15/8 at u = 1/2, and
# 10/sqrt(3) at u = (3 -+ sqrt(3))/6
RAMP_RATE_MAX = 15.0 / 8.0
RAMP_ACCELERATION_MAX = 10.0 / math.sqrt(3.0)

# per axis x, y, z, psi: (frequency multipliers of w0, amplitudes at excite_amplitude 1
# (m or rad), phases (rad))
DESIGN = (
    ((1.0, math.sqrt(7.0), math.sqrt(47.0)), (1.8, 0.5, 0.1), (0.0, 1.3, 2.9)),
    ((math.sqrt(2.0), math.sqrt(11.0), math.sqrt(61.0)), (1.2, 0.4, 0.08), (0.7, 2.2, 4.1)),
    ((math.sqrt(3.0), math.sqrt(13.0), math.sqrt(71.0)), (2.5, 0.6, 0.15), (1.1, 3.4, 0.4)),
    ((math.sqrt(5.0), math.sqrt(19.0), math.sqrt(89.0)), (0.9, 0.3, 0.08), (2.0, 0.3, 5.3)),
)


@dataclass(frozen=True)
class Excite:
    """eta_d = center + b(t / ramp_time) f(t), f the multi-sine of DESIGN scaled per axis
    by ``amplitude`` at base frequency ``frequency`` (rad/s)."""

    center: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
    amplitude: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    frequency: float = 0.1
    ramp_time: float = 20.0

    def __post_init__(self) -> None:
        object.__setattr__(self, 'center', finite_vector('excite_center', self.center, 4))
        object.__setattr__(self, 'amplitude', finite_vector('excite_amplitude',
                                                            self.amplitude, 4,
                                                            nonnegative=True))
        finite_scalar('excite_frequency', self.frequency, low=0.0, low_open=True, high=10.0)
        finite_scalar('ramp_time', self.ramp_time, low=0.0, low_open=True)

    def peaks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per axis the largest |f|, |f'|, |f''| of the multi-sine can reach (the sum of
        its components' amplitudes, in m or rad and per s, s^2)."""
        out = [np.zeros(4), np.zeros(4), np.zeros(4)]
        for axis, (mults, amps, _) in enumerate(DESIGN):
            for k, a in zip(mults, amps):
                w = k * self.frequency
                for order in range(3):
                    out[order][axis] += self.amplitude[axis] * a * w ** order
        return out[0], out[1], out[2]

    def peak_rates(self) -> tuple[float, float, float, float]:
        """Bounds on the reference's speed and acceleration (norms over x, y, z: m/s,
        m/s^2), yaw rate and yaw acceleration (rad/s, rad/s^2), ramp included."""
        f, fd, fdd = self.peaks()
        ramp = self.ramp_time
        rate = f * RAMP_RATE_MAX / ramp + fd
        accel = f * RAMP_ACCELERATION_MAX / ramp ** 2 + 2.0 * fd * RAMP_RATE_MAX / ramp + fdd
        return (float(np.linalg.norm(rate[:3])), float(np.linalg.norm(accel[:3])),
                float(rate[3]), float(accel[3]))

    def within(self, max_speed: float, max_acceleration: float, max_yaw_rate: float,
               max_yaw_acceleration: float) -> Excite:
        """This excitation scaled (x, y, z by one factor, yaw by another) to the largest
        that stays within the limits (peak_rates)."""
        speed, accel, yaw_rate, yaw_accel = self.peak_rates()

        def factor(pairs) -> float:
            return min((limit / peak for limit, peak in pairs if peak > 0.0), default=1.0)
        move = factor(((max_speed, speed), (max_acceleration, accel)))
        turn = factor(((max_yaw_rate, yaw_rate), (max_yaw_acceleration, yaw_accel)))
        amplitude = tuple(a * move for a in self.amplitude[:3]) + (self.amplitude[3] * turn,)
        return Excite(center=self.center, amplitude=amplitude, frequency=self.frequency,
                      ramp_time=self.ramp_time)

    def multisine(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f(t), f'(t), f''(t) without the ramp."""
        f, fd, fdd = np.zeros(4), np.zeros(4), np.zeros(4)
        for axis, (mults, amps, phases) in enumerate(DESIGN):
            scale = self.amplitude[axis]
            for k, a, phi in zip(mults, amps, phases):
                w = k * self.frequency
                sn, cs = math.sin(w * t + phi), math.cos(w * t + phi)
                f[axis] += scale * a * sn
                fd[axis] += scale * a * w * cs
                fdd[axis] -= scale * a * w * w * sn
        return f, fd, fdd

    def sample(self, t: float) -> ReferenceSample:
        t = max(t, 0.0)
        f, fd, fdd = self.multisine(t)
        big_t = self.ramp_time
        b, db, ddb = smoothstep5(t / big_t)
        db, ddb = db / big_t, ddb / big_t ** 2
        return ReferenceSample(eta=np.asarray(self.center) + b * f,
                               eta_dot=db * f + b * fd,
                               eta_ddot=ddb * f + 2.0 * db * fd + b * fdd)
