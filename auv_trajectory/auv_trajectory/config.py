"""Parameters of trajectory_node and the validated config they build (pure)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from auv_adaptive_control.parameters import NodeParameters, ParamSpec
from auv_adaptive_control.timebase import to_ns
from auv_adaptive_control.validation import finite_scalar

from .trajectories import SCENARIOS, TrajectoryParams


@dataclass(frozen=True)
class TrajectoryNodeConfig:
    """What trajectory_node needs: the trajectory and how it is published."""

    trajectory: TrajectoryParams
    dt_ns: int              # spacing of the published samples
    horizon_steps: int      # samples per published window
    frame_id: str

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
        blend_time=v['blend_time'], blend_from=tuple(v['blend_from']))
    dt = finite_scalar('dt', v['dt'], low=0.0, high=1.0, low_open=True)
    return TrajectoryNodeConfig(trajectory=traj, dt_ns=to_ns(dt),
                                horizon_steps=int(v['horizon_steps']),
                                frame_id=str(v['frame_id']))


TRAJECTORY_PARAMETERS: NodeParameters[TrajectoryNodeConfig] = NodeParameters(
    node_name='trajectory',
    specs=(
        ParamSpec('scenario', 'paper-circle', 'paper-circle (Case 1) or paper-spiral (Case 2)',
                  choices=SCENARIOS),
        ParamSpec('radius', 10.0, 'circle radius R, m', low=0.0, high=1e4),
        ParamSpec('angular_rate', 0.01, 'angular rate w of the circle, rad/s', low=-10.0,
                  high=10.0),
        ParamSpec('depth', 10.0, 'depth of the circle (z, NED: down positive), m',
                  low=-1e4, high=1e4),
        ParamSpec('spiral_start_depth', 0.0, 'depth of the spiral at t = 0, m', low=-1e4,
                  high=1e4),
        ParamSpec('descent_rate', 1.0, 'spiral descent rate dz/dt, m/s', low=-100.0,
                  high=100.0),
        ParamSpec('heading', math.pi / 3.0, 'desired yaw psi_d, rad', low=-10.0, high=10.0),
        ParamSpec('blend_time', 0.0, 'quintic blend-in from blend_from onto the path over '
                  'this many seconds; 0 disables it', low=0.0, high=1e5),
        ParamSpec('blend_from', [0.0, 0.0, 0.0, 0.0],
                  'start pose [x, y, z, psi] of the blend-in (m, rad), vehicle at rest'),
        ParamSpec('dt', 0.01, 'spacing of the published reference samples, s (use the '
                  'plant step so lockstep samples fall on odometry stamps)', read_only=True,
                  low=1e-4, high=1.0),
        ParamSpec('horizon_steps', 50, 'samples per published reference window', low=2,
                  high=10000),
        ParamSpec('frame_id', 'odom_ned', 'world frame of the reference', read_only=True),
    ),
    build=_build,
)
