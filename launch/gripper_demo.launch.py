"""The gripper demo: the node on gripper_lift (paused, logging to rerun and recording a bag) and
the driver that unpauses it, closes the fingers, lifts the cube and holds it. The same settings as
scripts/gripper_demo.sh (config/gripper_demo.yaml).

    ros2 launch ice_melt_sim gripper_demo.launch.py [device:=cuda:0] [duration_s:=8.0] [out:=out/gripper_demo]

(Not run here: the PyPI wheels have no launch packages; test/test_launch.py checks it statically.)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("ice_melt_sim")
    settings = os.path.join(share, "config", "gripper_demo.yaml")
    out = LaunchConfiguration("out")
    return LaunchDescription([
        DeclareLaunchArgument("device", default_value="cpu"),
        DeclareLaunchArgument("duration_s", default_value="8.0"),
        DeclareLaunchArgument("out", default_value="out/gripper_demo", description="folder for gripper.rrd and bag/"),
        Node(package="ice_melt_sim", executable="ice_melt_node", name="ice_melt_sim", output="screen",
             parameters=[settings, {"device": LaunchConfiguration("device"),
                                    "rerun": ["save:", PathJoinSubstitution([out, "gripper.rrd"])],
                                    "record_bag": PathJoinSubstitution([out, "bag"])}]),
        Node(package="ice_melt_sim", executable="ice_melt_gripper_driver", name="gripper_driver", output="screen",
             parameters=[settings, {"duration_s": LaunchConfiguration("duration_s")}]),
    ])
