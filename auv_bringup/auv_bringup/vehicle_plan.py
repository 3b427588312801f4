"""What runs on a vehicle (pure): the arguments of ``vehicle_launch.py`` and ``auv-vehicle``,
and from their values the nodes to start, each with its parameters and remappings.

One plan for both roads: the launch file turns each :class:`NodePlan` into a launch_ros
``Node`` (in an OpaqueFunction), ``auv-vehicle`` into a node process (processes.py).
Every node the profile or an argument implies runs: the trajectory (starting on request)
and the controller (inactive until activated) always, the allocator when there are
thrusters, the recorder with ``record``. A node's parameters are the profile's, then the
arguments', then the user's ``params_file`` (last, so it overrides any of them); the plan
is refused with the reason, before anything starts, when they do not make a valid node.
"""
from __future__ import annotations

import datetime
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, NamedTuple

from auv_adaptive_control.allocator_config import ALLOCATOR_PARAMETERS
from auv_adaptive_control.controller_config import CONTROLLER_PARAMETERS
from auv_common.core.parameters import NodeParameters
from auv_common.core.thrusters import layout
from auv_common.ros import topics
from auv_trajectory.config import TRAJECTORY_PARAMETERS

from .node_parameter_files import file_parameters, read_parameter_file
from .profiles import VehicleProfile, load_profile, profile_names, saturation_problem


class VehicleArgument(NamedTuple):
    name: str
    default: str | None         # None: required
    description: str


VEHICLE_ARGUMENTS: tuple[VehicleArgument, ...] = (
    VehicleArgument('vehicle', None, 'vehicle profile: an installed one (' +
                    ', '.join(profile_names()) + ') or the path of a profile YAML '
                    '(docs/vehicle.md)'),
    VehicleArgument('odom_topic', topics.ODOM, "the driver's odometry (nav_msgs/Odometry, "
                    'NED or REP-103 ENU); a relative name is in the namespace'),
    VehicleArgument('cmd_wrench_topic', topics.CMD_WRENCH, 'where the controller sends the '
                    'body wrench (geometry_msgs/WrenchStamped) for the driver; a relative '
                    'name is in the namespace'),
    VehicleArgument('params_file', '', 'a ROS parameters YAML (/**/controller: '
                    'ros__parameters: ...), applied after the profile: any value of any '
                    'node can be overridden there; empty: none'),
    VehicleArgument('thrusters', 'profile', "profile: the profile's thrusters (the "
                    'allocator runs if it has any); none: no allocator; or a layout '
                    '(bluerov2-heavy, vectored4, a layout .yaml) that the allocator uses'),
    VehicleArgument('thruster_topic_pattern', '', "with thrusters: also each thruster's "
                    'force (std_msgs/Float64, N) on its own topic, e.g. '
                    '/model/bluerov2_heavy/joint/thruster{number}_joint/cmd_thrust; empty: '
                    'none'),
    VehicleArgument('namespace', topics.DEFAULT_NAMESPACE, 'namespace of every node'),
    VehicleArgument('record', 'false', 'true: record the run to an MCAP bag (the remapped '
                    'topics included); the controller then commands only once the '
                    'recorder has matched its commands'),
    VehicleArgument('bag_dir', '', 'the bag directory to create (it must not exist or be '
                    'empty); empty: bags/vehicle-<date>-<time>'),
)
ARGUMENT_NAMES = tuple(a.name for a in VEHICLE_ARGUMENTS)
TRUE, FALSE = ('true', '1', 'yes'), ('false', '0', 'no')
# rclpy's own parameters, which a parameters file may set for any node
ROS_OWN_PARAMETERS = ('use_sim_time',)
# the odometry world frames the controller accepts on a vehicle: NED, and REP-105's two
# (ENU): drivers name theirs odom, or map as MAVROS does
VEHICLE_WORLD_FRAMES = ('odom_ned', 'odom', 'map')


@dataclass(frozen=True)
class NodePlan:
    name: str                                   # node name (and processes.NODE_MODULES key)
    package: str
    executable: str
    parameters: dict[str, Any]                  # the plan's values, before params_file
    remappings: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class VehiclePlan:
    namespace: str                              # '/auv'
    profile: VehicleProfile
    nodes: tuple[NodePlan, ...]
    params_file: str | None                     # absolute path, applied after each node's
    bag_dir: str | None                         # absolute path, when recording

    def node(self, name: str) -> NodePlan:
        return next(n for n in self.nodes if n.name == name)

    def topic(self, name: str) -> str:
        """The absolute topic a node of the plan uses for the relative ``name``."""
        for node in self.nodes:
            for source, target in node.remappings:
                if source == name:
                    return topics.resolve(target, self.namespace)
        return topics.resolve(name, self.namespace)


def vehicle_plan(values: Mapping[str, str], now: datetime.datetime | None = None
                 ) -> VehiclePlan:
    """The plan for these argument values (names as VEHICLE_ARGUMENTS; missing ones take
    their defaults). ValueError with the reason for a missing or unknown argument, a
    profile that does not load, thrusters the saturation exceeds, a params_file that
    cannot be read, or parameters a node would refuse."""
    args = _arguments(values)
    profile = load_profile(args['vehicle'])
    namespace = '/' + args['namespace'].strip('/')
    if namespace == '/' or not all(p.isidentifier() for p in namespace[1:].split('/')):
        raise ValueError(f'namespace must be a ROS namespace such as auv, got '
                         f'{args["namespace"]!r}')
    thrusters = _thrusters(args['thrusters'], profile)
    record = _flag('record', args['record'])
    params_file = args['params_file'] or None
    user: dict[str, Any] = {}
    if params_file:
        params_file = os.path.abspath(params_file)
        user = read_parameter_file(params_file)
    profile_values = profile.node_parameters()
    remap_odom = _remap(topics.ODOM, args['odom_topic'])
    remap_cmd = _remap(topics.CMD_WRENCH, args['cmd_wrench_topic'])
    nodes = []
    bag_dir = None
    if record:
        bag_dir = os.path.abspath(args['bag_dir'] or _default_bag_dir(now))
        recorded = [*topics.RECORDED_BY_DEFAULT,
                    *(target for _, target in (*remap_odom, *remap_cmd))]
        nodes.append(NodePlan('recorder', 'auv_bag', 'recorder_node', {
            'use_sim_time': False, 'bag_dir': bag_dir, 'topics': recorded}))
    nodes.append(NodePlan('trajectory', 'auv_trajectory', 'trajectory_node', {
        'use_sim_time': False, 'start_mode': 'on_request', **profile_values['trajectory']},
        remap_odom))
    controller = {'use_sim_time': False, 'autostart': False,
                  'odom_frame_ids': list(VEHICLE_WORLD_FRAMES), **profile_values['controller']}
    # with a recorder, no command before it has matched them (a controller that has the
    # parameter): the bag then holds every command
    if record and _declares(CONTROLLER_PARAMETERS, 'require_recorder'):
        controller['require_recorder'] = True
    nodes.append(NodePlan('controller', 'auv_adaptive_control', 'controller_node', controller,
                          (*remap_odom, *remap_cmd)))
    if thrusters is not None:
        nodes.append(NodePlan('allocator', 'auv_adaptive_control', 'allocator_node', {
            'use_sim_time': False, **profile_values.get('allocator', {}), 'layout': thrusters,
            'thruster_topic_pattern': args['thruster_topic_pattern']}, remap_cmd))
    elif args['thruster_topic_pattern']:
        raise ValueError(f'thruster_topic_pattern needs thrusters, and vehicle {profile.name} '
                         f'with thrusters:={args["thrusters"]} has none: give '
                         'thrusters:=<layout>')
    plan = VehiclePlan(namespace, profile, tuple(nodes), params_file, bag_dir)
    _check(plan, user)
    return plan


def _arguments(values: Mapping[str, str]) -> dict[str, str]:
    unknown = sorted(set(values) - set(ARGUMENT_NAMES))
    if unknown:
        raise ValueError(f'unknown argument {unknown[0]!r}; the arguments are '
                         f'{", ".join(ARGUMENT_NAMES)}')
    args = {a.name: values.get(a.name, a.default) for a in VEHICLE_ARGUMENTS}
    missing = [name for name, value in args.items() if value is None]
    if missing:
        raise ValueError(f'{missing[0]} is required: vehicle:=NAME_OR_PATH, one of '
                         f'{", ".join(profile_names())} or a profile YAML')
    return {name: str(value) for name, value in args.items()}


def _flag(name: str, value: str) -> bool:
    if value.lower() in TRUE:
        return True
    if value.lower() in FALSE:
        return False
    raise ValueError(f'{name} must be true or false, got {value!r}')


def _thrusters(value: str, profile: VehicleProfile) -> str | None:
    """The allocator's layout, or None for no allocator (the saturation is checked
    against it with the final parameters: _check)."""
    if value == 'profile':
        return profile.thrusters
    if value == 'none':
        return None
    layout(value)                       # ValueError when it is not a layout
    return value


def _remap(name: str, target: str) -> tuple[tuple[str, str], ...]:
    if not target:
        raise ValueError(f'{name}_topic must not be empty')
    return () if target == name else ((name, target),)


def _default_bag_dir(now: datetime.datetime | None) -> str:
    stamp = (now or datetime.datetime.now()).strftime('%Y%m%d-%H%M%S')
    return str(Path('bags') / f'vehicle-{stamp}')


def _declares(spec: NodeParameters, name: str) -> bool:
    return any(s.name == name for s in spec.specs)


SPECS: dict[str, NodeParameters] = {'controller': CONTROLLER_PARAMETERS,
                                    'trajectory': TRAJECTORY_PARAMETERS,
                                    'allocator': ALLOCATOR_PARAMETERS}


def _check(plan: VehiclePlan, user: Mapping[str, Any]) -> None:
    """Each node's parameters, the params_file's last, as its node would build them, and
    the controller's saturation against the allocator's thrusters."""
    where = f' (params_file {plan.params_file})' if plan.params_file else ''
    built: dict[str, Any] = {}
    for node in plan.nodes:
        spec = SPECS.get(node.name)
        if spec is None:
            continue
        values = {**node.parameters,
                  **file_parameters(user, f'{plan.namespace}/{node.name}')}
        own = {k: v for k, v in values.items() if k not in ROS_OWN_PARAMETERS}
        try:
            built[node.name] = spec.build(spec.values(own))
        except ValueError as exc:
            raise ValueError(f'{node.name}{where}: {exc}') from None
    if 'allocator' in built:
        thrusters = built['allocator'].allocator.layout
        problem = saturation_problem(built['controller'].saturation, thrusters)
        if problem:
            raise ValueError(f'vehicle {plan.profile.name} with thrusters {thrusters.name}'
                             f'{where}: {problem}')
