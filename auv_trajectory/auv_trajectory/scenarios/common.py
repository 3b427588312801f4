"""Node parameters that several scenarios read (one ParamSpec each, shared)."""
from __future__ import annotations

import math

from auv_common.core.parameters import ParamSpec

RADIUS = ParamSpec('radius', 10.0, 'circle, spiral and helix radius R, m', low=0.0, high=1e4)
ANGULAR_RATE = ParamSpec('angular_rate', 0.01, 'angular rate w of the circle, spiral and '
                         'helix, rad/s', low=-10.0, high=10.0)
SPIRAL_START_DEPTH = ParamSpec('spiral_start_depth', 0.0, 'depth of the spiral and helix at '
                               't = 0, m', low=-1e4, high=1e4)
DESCENT_RATE = ParamSpec('descent_rate', 1.0, 'spiral and helix descent rate dz/dt, m/s',
                         low=-100.0, high=100.0)
HEADING = ParamSpec('heading', math.pi / 3.0, 'desired yaw psi_d of the circle and spiral, '
                    'rad (waypoints, helix: the yaw when there is no horizontal motion at '
                    'all)', low=-10.0, high=10.0)
RAMP_TIME = ParamSpec('ramp_time', 20.0, 'lawnmower and excite: quintic ramp from rest '
                      '(and, lawnmower, back to rest at the end), s', low=1e-3, high=1e5)
# what the trajectory may ask of a vehicle (a vehicle profile sets them: its trajectory
# limits): a path started on request (start_mode on_request) is placed and blended within
# them, and the excite scenario scales to them when asked (excite_within_limits)
MAX_SPEED = ParamSpec('max_speed', 0.5, 'the vehicle\'s speed limit, m/s: a path started on '
                      'request faster than this is refused; excite_within_limits scales to it',
                      low=1e-3, high=100.0)
MAX_ACCELERATION = ParamSpec('max_acceleration', 0.2, 'the vehicle\'s acceleration limit, '
                             'm/s^2: a path started on request starts from rest and comes to '
                             'rest within it; excite_within_limits scales to it', low=1e-3,
                             high=100.0)
MAX_YAW_RATE = ParamSpec('max_yaw_rate', 0.5, 'the vehicle\'s yaw rate limit, rad/s (as '
                         'max_speed)', low=1e-3, high=100.0)
MAX_YAW_ACCELERATION = ParamSpec('max_yaw_acceleration', 0.5, 'the vehicle\'s yaw '
                                 'acceleration limit, rad/s^2 (as max_acceleration)',
                                 low=1e-3, high=100.0)
MOTION_LIMITS = (MAX_SPEED, MAX_ACCELERATION, MAX_YAW_RATE, MAX_YAW_ACCELERATION)
