"""Launch the controller alone: the controller (inactive until activated), and optionally
the thruster allocator and the recorder. The vehicle's driver supplies odometry and takes
the wrench (or the thruster setpoints); the reference comes from any publisher of the
reference topic. With the project's trajectory and a vehicle profile, use
vehicle_launch.py instead (docs/vehicle.md).

    ros2 launch auv_bringup controller_launch.py
    ros2 launch auv_bringup controller_launch.py thrusters:=bluerov2-heavy \
        record:=true bag_dir:=bags/dive1
    ros2 lifecycle set /auv/controller configure && ros2 lifecycle set /auv/controller activate

Remap the driver's topics with a namespace or --ros-args remappings; the whole simulated
system (plant, trajectory, controller) is launched by sim_launch.py.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from auv_bringup.launch_arguments import controller_arguments
from auv_common.ros.dds_profile import PROFILES_ENV, with_profile

PACKAGE = 'auv_adaptive_control'


def _config(name: str) -> str:
    return os.path.join(get_package_share_directory(PACKAGE), 'config', name)


def generate_launch_description() -> LaunchDescription:
    arg = LaunchConfiguration
    ns = arg('namespace')
    sim_time = {'use_sim_time': PythonExpression(["'", arg('use_sim_time'), "' == 'true'"])}
    profile = with_profile(os.environ).get(PROFILES_ENV)
    with_thrusters = PythonExpression(["'", arg('thrusters'), "' != 'none'"])
    return LaunchDescription([
        *([SetEnvironmentVariable(PROFILES_ENV, profile)] if profile else []),
        *(DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
          for a in controller_arguments(bag_dir='bags/vehicle')),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='the nodes run on /clock (true) or the wall clock'),
        DeclareLaunchArgument('expected_odom_rate', default_value='0.0',
                              description='odometry rate (Hz) gains:=auto chooses the gains for'),
        DeclareLaunchArgument('expected_odom_delay', default_value='0.0',
                              description='odometry delay (s) gains:=auto allows for'),
        DeclareLaunchArgument('autostart', default_value='false',
                              description='activate at once (false: ros2 lifecycle set ...)'),
        Node(package=PACKAGE, executable='controller_node', name='controller', namespace=ns,
             output='screen',
             parameters=[_config('controller.yaml'), sim_time,
                         {'law': arg('law'), 'gain_preset': arg('gains'),
                          'expected_odom_rate': ParameterValue(arg('expected_odom_rate'),
                                                               value_type=float),
                          'expected_odom_delay': ParameterValue(arg('expected_odom_delay'),
                                                                value_type=float),
                          'autostart': PythonExpression(
                              ["'", arg('autostart'), "' == 'true'"])}]),
        Node(package=PACKAGE, executable='allocator_node', name='allocator', namespace=ns,
             output='screen', condition=IfCondition(with_thrusters),
             parameters=[_config('allocator.yaml'), sim_time, {'layout': arg('thrusters')}]),
        Node(package='auv_bag', executable='recorder_node', name='recorder', namespace=ns,
             output='screen', condition=IfCondition(arg('record')),
             parameters=[{'bag_dir': arg('bag_dir')}, sim_time]),
    ])
