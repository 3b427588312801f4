"""Launch the project on a vehicle: trajectory and controller on the wall clock, no
simulated plant (sim_launch.py with plant:=false use_sim_time:=false, which this file
sets whatever ``--show-args`` lists for them; every other argument of sim_launch.py
applies). The controller starts inactive:

    ros2 launch auv_bringup vehicle_launch.py record:=true bag_dir:=bags/dive1
    ros2 lifecycle set /auv/controller configure && ros2 lifecycle set /auv/controller activate
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource


def generate_launch_description() -> LaunchDescription:
    sim = os.path.join(get_package_share_directory('auv_bringup'), 'launch', 'sim_launch.py')
    return LaunchDescription([IncludeLaunchDescription(
        PythonLaunchDescriptionSource(sim),
        launch_arguments={'plant': 'false', 'use_sim_time': 'false'}.items())])
