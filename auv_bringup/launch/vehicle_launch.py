"""Launch the project on a vehicle: trajectory and controller on the wall clock, the
allocator when the vehicle has thrusters, the recorder with record:=true; no simulated
plant. The vehicle's driver supplies the odometry and takes the wrench (or each
thruster's force).

    ros2 launch auv_bringup vehicle_launch.py vehicle:=bluerov2-heavy \
        odom_topic:=/mavros/local_position/odom cmd_wrench_topic:=/bluerov2/cmd_wrench \
        params_file:=my_vehicle.yaml record:=true
    auv-ctl activate     # the controller holds the pose the vehicle has now
    auv-ctl start        # the scenario's path, placed at the vehicle, from rest

``ros2 launch auv_bringup vehicle_launch.py --show-args`` explains each argument;
``auv-vehicle`` takes the same ones without ROS's launch tools. The nodes, their
parameters and remappings come from auv_bringup.vehicle_plan (docs/vehicle.md).
"""
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from auv_bringup.processes import local_environment
from auv_bringup.vehicle_plan import VEHICLE_ARGUMENTS, vehicle_plan


def _nodes(context, *_args, **_kwargs):
    plan = vehicle_plan({a.name: LaunchConfiguration(a.name).perform(context)
                         for a in VEHICLE_ARGUMENTS})
    after = [plan.params_file] if plan.params_file else []
    return [Node(package=n.package, executable=n.executable, name=n.name,
                 namespace=plan.namespace, output='screen',
                 parameters=[n.parameters, *after], remappings=list(n.remappings))
            for n in plan.nodes]


def generate_launch_description() -> LaunchDescription:
    # the project's Fast DDS profile (auv_common/ros/dds_profile.py) and discovery on
    # this host only, unless the environment says otherwise
    added = {k: v for k, v in local_environment(os.environ).items() if k not in os.environ}
    return LaunchDescription([
        *(SetEnvironmentVariable(k, v) for k, v in added.items()),
        *(DeclareLaunchArgument(a.name, description=a.description,
                                **({} if a.default is None else {'default_value': a.default}))
          for a in VEHICLE_ARGUMENTS),
        OpaqueFunction(function=_nodes),
    ])
