"""Start chain_drive_node with a parameter file.

ros2 launch chain_drive chain_drive.launch.py
ros2 launch chain_drive chain_drive.launch.py params_file:=/path/to/mine.yaml namespace:=bike
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory("chain_drive"), "params", "chain_drive.yaml")
    return LaunchDescription(
        [
            DeclareLaunchArgument("params_file", default_value=default_params, description="ROS 2 parameter file"),
            DeclareLaunchArgument("namespace", default_value="", description="namespace of the node and its topics"),
            DeclareLaunchArgument("use_sim_time", default_value="false", description="follow /clock"),
            Node(
                package="chain_drive",
                executable="chain_drive_node",
                name="chain_drive",
                namespace=LaunchConfiguration("namespace"),
                parameters=[LaunchConfiguration("params_file"), {"use_sim_time": LaunchConfiguration("use_sim_time")}],
                output="screen",
                emulate_tty=True,
            ),
        ]
    )
