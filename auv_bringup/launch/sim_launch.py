"""Launch the simulated loop: trajectory, plant and controller (and optionally the recorder).

    ros2 launch auv_bringup sim_launch.py
    ros2 launch auv_bringup sim_launch.py clock_mode:=realtime record:=true \
        bag_dir:=bags/run1
    ros2 launch auv_bringup sim_launch.py plant_model:=body6 vehicle:=bluerov2-heavy \
        odom_rate:=5.0 odom_delay:=0.1 gains:=auto law:=slotine-li
    ros2 launch auv_bringup sim_launch.py clock_mode:=realtime thrusters:=vectored4
    ros2 launch auv_bringup sim_launch.py clock_mode:=realtime odom_rate:=5.0 \
        odom_delay:=0.1 control_rate:=20.0 gains:=auto law:=slotine-li

Parameters come from each package's config/*.yaml; the plant is the simulation's time
source (/clock), the other nodes run on sim time, and the controller activates itself
(autostart). The trajectory runs the scenario's path where its numbers put it, from the
start: for a real vehicle use vehicle_launch.py (a vehicle profile, the driver's topics,
the path placed at the vehicle on request; docs/vehicle.md).

Vehicles and sensors (all off by default): ``plant_model`` (paper, body, body6) and
``vehicle`` (of body6), odometry at ``odom_rate`` Hz (0: every plant step) ``odom_delay``
s late, ``thrusters`` (a layout: allocation and the plant's thruster model in the loop;
allocator_node in real time, the plant itself in lockstep), ``control_rate`` (Hz: the
controller commands at this rate from the newest odometry state predicted to the
command's time; 0: it answers each sample; realtime only), ``gains`` default|auto (auto:
the gain rule for ``control_rate``, else for ``odom_rate`` or the plant's 100 Hz when it
is 0, and ``odom_delay``), ``trail_length`` (poses on odom/trail).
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
from auv_common.ros.topics import RECORDER_LAG_LIMIT


def _config(package: str, name: str) -> str:
    return os.path.join(get_package_share_directory(package), 'config', name)


def generate_launch_description() -> LaunchDescription:
    ns = LaunchConfiguration('namespace')
    use_sim_time = LaunchConfiguration('use_sim_time')
    sim_time = {'use_sim_time': PythonExpression(["'", use_sim_time, "' == 'true'"])}
    # the project's Fast DDS profile (auv_common/ros/dds_profile.py), unless the
    # environment names one
    profile = with_profile(os.environ).get(PROFILES_ENV)
    arg = LaunchConfiguration
    thrusters = arg('thrusters')
    # in lockstep the plant allocates each stamped command itself: no allocator node
    with_allocator = PythonExpression(["'", thrusters, "' != 'none' and '",
                                       arg('clock_mode'), "' == 'realtime'"])
    plant_options = {
        'model': arg('plant_model'), 'vehicle': arg('vehicle'),
        'odom_rate': ParameterValue(arg('odom_rate'), value_type=float),
        'odom_delay': ParameterValue(arg('odom_delay'), value_type=float),
        'trail_length': ParameterValue(arg('trail_length'), value_type=int),
        'thrusters': ParameterValue(PythonExpression(
            ["'' if '", thrusters, "' == 'none' else '", thrusters, "'"]), value_type=str),
        # recorded in lockstep: a loop faster than its recording waits for the recorder
        'recorder_lag_limit': ParameterValue(PythonExpression(
            [f"{RECORDER_LAG_LIMIT} if '", arg('record'), "' == 'true' else 0"]),
            value_type=int)}
    # gains:=auto: the gain rule for the odometry the plant sends (its step: 100 Hz)
    controller_options = {
        'law': arg('law'), 'gain_preset': arg('gains'),
        'expected_odom_rate': ParameterValue(PythonExpression(
            ['float(', arg('odom_rate'), ') or 100.0']), value_type=float),
        'expected_odom_delay': ParameterValue(arg('odom_delay'), value_type=float),
        'control_rate': ParameterValue(arg('control_rate'), value_type=float)}
    return LaunchDescription([
        *([SetEnvironmentVariable(PROFILES_ENV, profile)] if profile else []),
        # namespace, law, gains, thrusters, record, bag_dir: as controller_launch.py
        *(DeclareLaunchArgument(a.name, default_value=a.default, description=a.description)
          for a in controller_arguments()),
        DeclareLaunchArgument('use_sim_time', default_value='true',
                              description='the nodes run on /clock (true) or the wall clock'),
        DeclareLaunchArgument('plant', default_value='true',
                              description='start the simulated plant (false on a vehicle)'),
        DeclareLaunchArgument('clock_mode', default_value='lockstep',
                              description='plant clock: lockstep or realtime'),
        DeclareLaunchArgument('plant_model', default_value='paper',
                              description='plant: paper, body (4-DOF) or body6 (6-DOF)'),
        DeclareLaunchArgument('vehicle', default_value='paper',
                              description='the 6-DOF vehicle: paper or bluerov2-heavy'),
        DeclareLaunchArgument('odom_rate', default_value='0.0',
                              description='odometry rate, Hz; 0: every plant step'),
        DeclareLaunchArgument('odom_delay', default_value='0.0',
                              description='odometry delay, s (whole plant steps)'),
        DeclareLaunchArgument('control_rate', default_value='0.0',
                              description='controller rate, Hz, from the newest predicted '
                              'odometry state; 0: each sample answered (realtime only)'),
        DeclareLaunchArgument('trail_length', default_value='0',
                              description='poses of the vehicle trail on odom/trail; 0: none'),
        Node(package='auv_trajectory', executable='trajectory_node', name='trajectory',
             namespace=ns, output='screen',
             parameters=[_config('auv_trajectory', 'trajectory.yaml'), sim_time]),
        Node(package='auv_adaptive_control', executable='controller_node', name='controller',
             namespace=ns, output='screen',
             # a simulation commands at once; on a vehicle (plant:=false) the controller
             # starts inactive: ros2 lifecycle set /auv/controller configure, then activate
             parameters=[_config('auv_adaptive_control', 'controller.yaml'), sim_time,
                         controller_options,
                         {'autostart': PythonExpression(
                             ["'", LaunchConfiguration('plant'), "' == 'true'"])}]),
        Node(package='auv_adaptive_control', executable='allocator_node', name='allocator',
             namespace=ns, output='screen', condition=IfCondition(with_allocator),
             parameters=[_config('auv_adaptive_control', 'allocator.yaml'), sim_time,
                         {'layout': thrusters}]),
        Node(package='auv_sim_plant', executable='plant_node', name='plant', namespace=ns,
             output='screen', condition=IfCondition(LaunchConfiguration('plant')),
             parameters=[_config('auv_sim_plant', 'plant.yaml'), plant_options,
                         {'clock_mode': LaunchConfiguration('clock_mode')}]),
        Node(package='auv_bag', executable='recorder_node', name='recorder',
             namespace=ns, output='screen', condition=IfCondition(LaunchConfiguration('record')),
             parameters=[{'bag_dir': LaunchConfiguration('bag_dir')}, sim_time]),
    ])
