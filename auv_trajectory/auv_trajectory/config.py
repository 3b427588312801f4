"""Parameters of trajectory_node and the validated config they build (pure)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from auv_common.core.parameters import NodeParameters, ParamSpec
from auv_common.core.timebase import to_ns
from auv_common.core.validation import choice, finite_scalar

from .placement import LIMIT_KEYS, MotionLimits
from .scenarios import all_scenarios, scenario_names, scenario_parameters
from .scenarios.common import MOTION_LIMITS
from .trajectories import Trajectory, build_trajectory

MAX_PATH_DURATION = 1e5     # s
MIN_PATH_SPACING = 1e-2     # s
# immediate: the scenario's path as its numbers say, from the node's start (simulation);
# on_request: hold the vehicle, start the path at it on ~/start (a vehicle)
START_MODES = ('immediate', 'on_request')


@dataclass(frozen=True)
class TrajectoryNodeConfig:
    """What trajectory_node needs: the trajectory and how it is published."""

    trajectory: Trajectory
    dt_ns: int              # spacing of the published samples
    horizon_steps: int      # samples per published window
    frame_id: str
    switch_time: float = 10.0   # s: blend from the old trajectory to a new one set at run time
    path_duration: float = 0.0  # s of the planned path on reference/path; 0: none
    path_spacing: float = 1.0   # s between its poses
    start_mode: str = 'immediate'
    controller: str = 'controller'      # the node whose lifecycle on_request follows
    odom_timeout: float = 1.0           # s: an older pose of the vehicle is unknown
    limits: MotionLimits = MotionLimits()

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
    traj = build_trajectory(v)
    dt = finite_scalar('dt', v['dt'], low=0.0, high=1.0, low_open=True)
    return TrajectoryNodeConfig(trajectory=traj, dt_ns=to_ns(dt),
                                horizon_steps=int(v['horizon_steps']),
                                frame_id=str(v['frame_id']),
                                switch_time=finite_scalar('switch_time', v['switch_time'],
                                                          low=0.0),
                                path_duration=finite_scalar('path_duration', v['path_duration'],
                                                            low=0.0, high=MAX_PATH_DURATION),
                                path_spacing=finite_scalar('path_spacing', v['path_spacing'],
                                                           low=MIN_PATH_SPACING, high=1e3),
                                start_mode=choice('start_mode', v['start_mode'], START_MODES),
                                controller=_node_name('controller', v['controller']),
                                odom_timeout=finite_scalar('odom_timeout', v['odom_timeout'],
                                                           low=0.0, low_open=True, high=60.0),
                                limits=MotionLimits(**{k: v[k] for k in LIMIT_KEYS}))


def _node_name(name: str, value: str) -> str:
    """A node name, relative to the namespace or absolute (letters, digits, _ and /)."""
    parts = str(value).removeprefix('/').split('/')
    if not all(p and (p[0].isalpha() or p[0] == '_') and p.replace('_', '').isalnum()
               for p in parts):
        raise ValueError(f'{name} must be a node name such as controller or /auv/controller, '
                         f'got {value!r}')
    return str(value)


def _scenario_description() -> str:
    """'a (what), b, ... or z': every registered scenario, with its summary if any."""
    names = [f'{s.name} ({s.summary})' if s.summary else s.name for s in all_scenarios()]
    return ', '.join(names[:-1]) + ' or ' + names[-1] if len(names) > 1 else names[0]


TRAJECTORY_PARAMETERS: NodeParameters[TrajectoryNodeConfig] = NodeParameters(
    node_name='trajectory',
    specs=(
        ParamSpec('scenario', 'paper-circle', _scenario_description(),
                  choices=scenario_names()),
        *(s for s in scenario_parameters() if s not in MOTION_LIMITS),
        ParamSpec('blend_time', 0.0, 'quintic blend-in from blend_from onto the path over '
                  'this many seconds; 0 disables it', low=0.0, high=1e5),
        ParamSpec('blend_from', [0.0, 0.0, 0.0, 0.0],
                  'start pose [x, y, z, psi] of the blend-in (m, rad), vehicle at rest'),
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
        ParamSpec('start_mode', 'immediate', 'immediate: the scenario\'s path as its numbers '
                  'say, from the node\'s start (simulation); on_request (a vehicle): hold the '
                  'vehicle\'s pose (following it until the controller is active), place the '
                  'path at the vehicle\'s pose and heading on ~/start and start it from rest '
                  'within the max_* limits, ~/hold brings it to rest', read_only=True,
                  choices=START_MODES),
        ParamSpec('controller', 'controller', 'on_request: the controller node whose lifecycle '
                  'state (its transition_event topic and get_state service) the hold '
                  'follows; relative to the namespace or absolute', read_only=True),
        ParamSpec('odom_timeout', 1.0, 'on_request: the vehicle\'s pose is unknown (start '
                  'refused) when its last odometry arrived longer ago than this, s',
                  low=1e-3, high=60.0),
        *MOTION_LIMITS,
    ),
    build=_build,
)
