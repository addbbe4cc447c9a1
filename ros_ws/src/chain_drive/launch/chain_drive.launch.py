"""Start chain_drive_node with a parameter file.

ros2 launch chain_drive chain_drive.launch.py
ros2 launch chain_drive chain_drive.launch.py params_file:=/path/to/mine.yaml namespace:=bike
ros2 launch chain_drive chain_drive.launch.py lockstep:=true   # then: chain-bag play BAG --lockstep

In a namespace the node reads a file keyed "/**:" (as params/chain_drive.yaml
and the files chain-model writes are) or "/bike/chain_drive:"; it warns at
start-up about a file keyed for another node only, such as "chain_drive:".
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, OrSubstitution
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory("chain_drive"), "params", "chain_drive.yaml")
    arg = LaunchConfiguration
    return LaunchDescription(
        [
            DeclareLaunchArgument("params_file", default_value=default_params, description="ROS 2 parameter file"),
            DeclareLaunchArgument("namespace", default_value="", description="namespace of the node and its topics"),
            DeclareLaunchArgument("use_sim_time", default_value="false", description="follow /clock"),
            DeclareLaunchArgument(
                "lockstep",
                default_value="false",
                choices=["true", "false"],
                description="step once per /clock tick for a conductor such as chain-bag play --lockstep (sim time)",
            ),
            Node(
                package="chain_drive",
                executable="chain_drive_node",
                name="chain_drive",
                namespace=LaunchConfiguration("namespace"),
                parameters=[
                    LaunchConfiguration("params_file"),
                    {
                        # lockstep steps on /clock: the node's clock follows it too.
                        "use_sim_time": OrSubstitution(arg("use_sim_time"), arg("lockstep")),
                        "lockstep": arg("lockstep"),
                    },
                ],
                output="screen",
                emulate_tty=True,
            ),
        ]
    )
