"""The launch arguments of the controller side that every launch file of the project
declares alike (controller_launch.py here, sim_launch.py of auv_sim_plant), so that their
names, defaults and descriptions stay in step. Data only: the launch files turn each
entry into a DeclareLaunchArgument, and this module imports nothing of ``launch`` (it is
importable wherever the package is)."""
from __future__ import annotations

from typing import NamedTuple

from auv_adaptive_control.laws import law_names


class LaunchArgument(NamedTuple):
    name: str
    default: str
    description: str


def controller_arguments(**defaults: str) -> list[LaunchArgument]:
    """The controller's shared launch arguments, with ``defaults`` replacing the default
    of the arguments they name (ValueError for a name that is not among them)."""
    args = [
        LaunchArgument('namespace', 'auv', 'namespace of every node'),
        LaunchArgument('law', 'paper', 'control law: ' + ', '.join(law_names())),
        LaunchArgument('gains', 'default',
                       'default or auto (the gain rule for the odometry or control rate)'),
        LaunchArgument('thrusters', 'none',
                       'none, bluerov2-heavy, vectored4 or a layout .yaml (allocation)'),
        LaunchArgument('record', 'false', 'record every topic to an MCAP bag'),
        LaunchArgument('bag_dir', 'bags/launch', 'where the recorder writes its bags'),
    ]
    unknown = set(defaults) - {a.name for a in args}
    if unknown:
        raise ValueError(f'not a shared launch argument: {", ".join(sorted(unknown))}')
    return [a._replace(default=defaults.get(a.name, a.default)) for a in args]
