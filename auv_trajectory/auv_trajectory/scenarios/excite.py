"""Persistent excitation of the 12 body-frame parameters (excite.Excite)."""
from __future__ import annotations

from typing import Any, Mapping

from auv_common.core.parameters import ParamSpec

from ..excite import Excite
from .base import register_scenario
from .common import MAX_ACCELERATION, MAX_SPEED, MAX_YAW_ACCELERATION, MAX_YAW_RATE, RAMP_TIME


class ExciteScenario:
    name = 'excite'
    summary = 'persistent excitation of the 12 body-frame parameters'
    duration = 600.0
    parameters = (
        ParamSpec('excite_center', [0.0, 0.0, 0.0, 0.0], 'excite: pose [x, y, z, psi] (m, '
                  'rad) the sinusoids move around; the reference starts there at rest'),
        ParamSpec('excite_amplitude', [1.0, 1.0, 1.0, 1.0], 'excite: scale of the designed '
                  'sinusoids per axis x, y, z, psi (1: within 70 % of 200 N, 200 N, 300 N, '
                  '50 N m for the Table-1 vehicle)'),
        ParamSpec('excite_frequency', 0.1, 'excite: base angular frequency w0, rad/s (the '
                  'components are at w0 x sqrt of primes up to 89)', low=1e-4, high=10.0),
        ParamSpec('excite_within_limits', False, 'excite: scale the sinusoids (their shape '
                  'per axis from excite_amplitude) to the largest that keeps the reference '
                  'within max_speed and max_acceleration, its yaw within max_yaw_rate and '
                  'max_yaw_acceleration (a vehicle profile\'s limits): the identification '
                  'dive, docs/identification.md'),
        RAMP_TIME, MAX_SPEED, MAX_ACCELERATION, MAX_YAW_RATE, MAX_YAW_ACCELERATION)

    def build(self, values: Mapping[str, Any]) -> Excite:
        path = Excite(center=tuple(values['excite_center']),
                      amplitude=tuple(values['excite_amplitude']),
                      frequency=values['excite_frequency'], ramp_time=values['ramp_time'])
        if not values['excite_within_limits']:
            return path
        return path.within(values['max_speed'], values['max_acceleration'],
                           values['max_yaw_rate'], values['max_yaw_acceleration'])


register_scenario(ExciteScenario())
