"""Parameters of trajectory_node and the validated config they build (pure)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.timebase import to_ns
from auv_common.core.validation import finite_scalar

from .trajectories import DEFAULT_WAYPOINTS, SCENARIOS, TrajectoryParams

MAX_PATH_DURATION = 1e5     # s
MIN_PATH_SPACING = 1e-2     # s


@dataclass(frozen=True)
class TrajectoryNodeConfig:
    """What trajectory_node needs: the trajectory and how it is published."""

    trajectory: TrajectoryParams
    dt_ns: int              # spacing of the published samples
    horizon_steps: int      # samples per published window
    frame_id: str
    switch_time: float = 10.0   # s: blend from the old trajectory to a new one set at run time
    path_duration: float = 0.0  # s of the planned path on reference/path; 0: none
    path_spacing: float = 1.0   # s between its poses

    @property
    def path_times(self) -> list[float]:
        """Trajectory times (s, from the path's start) of the poses on reference/path."""
        n = int(self.path_duration / self.path_spacing + 1e-9)
        return [i * self.path_spacing for i in range(n + 1)] if self.path_duration else []

    def __post_init__(self) -> None:
        if self.dt_ns <= 0:
            raise ValueError(f'dt must be > 0 s, got {self.dt_ns} ns')
        if self.horizon_steps < 2:
            raise ValueError(f'horizon_steps must be >= 2, got {self.horizon_steps}')


def _build(v: Mapping[str, Any]) -> TrajectoryNodeConfig:
    traj = TrajectoryParams(
        scenario=v['scenario'], radius=v['radius'], angular_rate=v['angular_rate'],
        depth=v['depth'], spiral_start_depth=v['spiral_start_depth'],
        descent_rate=v['descent_rate'], heading=v['heading'],
        blend_time=v['blend_time'], blend_from=tuple(v['blend_from']),
        waypoints=tuple(v['waypoints']), waypoint_turn_fraction=v['waypoint_turn_fraction'],
        lawnmower_start=tuple(v['lawnmower_start']), lawnmower_heading=v['lawnmower_heading'],
        lawnmower_leg_length=v['lawnmower_leg_length'],
        lawnmower_spacing=v['lawnmower_spacing'], lawnmower_legs=int(v['lawnmower_legs']),
        lawnmower_speed=v['lawnmower_speed'], excite_center=tuple(v['excite_center']),
        excite_amplitude=tuple(v['excite_amplitude']),
        excite_frequency=v['excite_frequency'], ramp_time=v['ramp_time'])
    dt = finite_scalar('dt', v['dt'], low=0.0, high=1.0, low_open=True)
    return TrajectoryNodeConfig(trajectory=traj, dt_ns=to_ns(dt),
                                horizon_steps=int(v['horizon_steps']),
                                frame_id=str(v['frame_id']),
                                switch_time=finite_scalar('switch_time', v['switch_time'],
                                                          low=0.0),
                                path_duration=finite_scalar('path_duration', v['path_duration'],
                                                            low=0.0, high=MAX_PATH_DURATION),
                                path_spacing=finite_scalar('path_spacing', v['path_spacing'],
                                                           low=MIN_PATH_SPACING, high=1e3))


TRAJECTORY_PARAMETERS: NodeParameters[TrajectoryNodeConfig] = NodeParameters(
    node_name='trajectory',
    specs=(
        ParamSpec('scenario', 'paper-circle', 'paper-circle (Case 1), paper-spiral (Case 2), '
                  'helix (the spiral, yaw along the tangent), waypoints, lawnmower or excite '
                  '(persistent excitation of the 12 body-frame parameters)',
                  choices=SCENARIOS),
        ParamSpec('radius', 10.0, 'circle, spiral and helix radius R, m', low=0.0, high=1e4),
        ParamSpec('angular_rate', 0.01, 'angular rate w of the circle, spiral and helix, '
                  'rad/s', low=-10.0, high=10.0),
        ParamSpec('depth', 10.0, 'depth of the circle (z, NED: down positive), m',
                  low=-1e4, high=1e4),
        ParamSpec('spiral_start_depth', 0.0, 'depth of the spiral and helix at t = 0, m',
                  low=-1e4, high=1e4),
        ParamSpec('descent_rate', 1.0, 'spiral and helix descent rate dz/dt, m/s',
                  low=-100.0, high=100.0),
        ParamSpec('heading', math.pi / 3.0, 'desired yaw psi_d of the circle and spiral, rad '
                  '(waypoints, helix: the yaw when there is no horizontal motion at all)',
                  low=-10.0, high=10.0),
        ParamSpec('blend_time', 0.0, 'quintic blend-in from blend_from onto the path over '
                  'this many seconds; 0 disables it', low=0.0, high=1e5),
        ParamSpec('blend_from', [0.0, 0.0, 0.0, 0.0],
                  'start pose [x, y, z, psi] of the blend-in (m, rad), vehicle at rest'),
        ParamSpec('waypoints', list(DEFAULT_WAYPOINTS), 'waypoints: flat [t0, x0, y0, z0, '
                  't1, x1, y1, z1, ...] (s, m), t strictly increasing, at least 2 points; '
                  'rest-to-rest quintic segments, yaw along each segment'),
        ParamSpec('waypoint_turn_fraction', 0.25, 'waypoints: the yaw turns to the next '
                  'segment\'s heading over +- this fraction of the shorter adjacent segment '
                  'duration around each waypoint', low=1e-3, high=0.5),
        ParamSpec('lawnmower_start', [0.0, 0.0, 0.0], 'lawnmower: start point [x, y, z] of '
                  'the first leg (m); z is the survey depth'),
        ParamSpec('lawnmower_heading', 0.0, 'lawnmower: direction of the first leg, rad',
                  low=-10.0, high=10.0),
        ParamSpec('lawnmower_leg_length', 40.0, 'lawnmower: length of each straight leg, m '
                  '(at least lawnmower_speed x ramp_time)', low=1e-3, high=1e5),
        ParamSpec('lawnmower_spacing', 10.0, 'lawnmower: distance between legs, m; positive: '
                  'next leg to starboard of the first, negative: to port', low=-1e4,
                  high=1e4),
        ParamSpec('lawnmower_legs', 4, 'lawnmower: number of legs', low=1, high=10000),
        ParamSpec('lawnmower_speed', 0.5, 'lawnmower: speed along the legs, m/s', low=1e-3,
                  high=10.0),
        ParamSpec('excite_center', [0.0, 0.0, 0.0, 0.0], 'excite: pose [x, y, z, psi] (m, '
                  'rad) the sinusoids move around; the reference starts there at rest'),
        ParamSpec('excite_amplitude', [1.0, 1.0, 1.0, 1.0], 'excite: scale of the designed '
                  'sinusoids per axis x, y, z, psi (1: within 70 % of 200 N, 200 N, 300 N, '
                  '50 N m for the Table-1 vehicle)'),
        ParamSpec('excite_frequency', 0.1, 'excite: base angular frequency w0, rad/s (the '
                  'components are at w0 x sqrt of primes up to 89)', low=1e-4, high=10.0),
        ParamSpec('ramp_time', 20.0, 'lawnmower and excite: quintic ramp from rest (and, '
                  'lawnmower, back to rest at the end), s', low=1e-3, high=1e5),
        ParamSpec('switch_time', 10.0, 'a trajectory changed at run time (scenario or path '
                  'parameters) takes over with a quintic blend (1 - b) old + b new over this '
                  'many seconds, continuous in pose, rate and acceleration; 0: at once',
                  low=0.0, high=1e5),
        ParamSpec('dt', 0.01, 'spacing of the published reference samples, s (use the '
                  'plant step so lockstep samples fall on odometry stamps)', read_only=True,
                  low=1e-4, high=1.0),
        ParamSpec('horizon_steps', 50, 'samples per published reference window', low=2,
                  high=10000),
        ParamSpec('frame_id', 'odom_ned', 'world frame of the reference', read_only=True),
        ParamSpec('path_duration', 300.0, 'the planned path published once (latched) on '
                  'reference/path (nav_msgs/Path), for 3-D views without TF: this many '
                  'seconds of the trajectory from its start (again from the switch time after '
                  'a change); 0: no path', low=0.0, high=MAX_PATH_DURATION),
        ParamSpec('path_spacing', 1.0, 'seconds of trajectory time between the poses of '
                  'reference/path', low=MIN_PATH_SPACING, high=1e3),
    ),
    build=_build,
)
