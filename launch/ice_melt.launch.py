"""The ice_melt_sim node with its parameters file, optionally recording a bag and logging to rerun.

    ros2 launch ice_melt_sim ice_melt.launch.py [scene:=icicle] [device:=cuda:0] [record_bag:=/tmp/run]
        [rerun:=save:/tmp/run.rrd] [namespace:=sim1] [params_file:=.../params.yaml] [rviz:=true]

(Not run here: the PyPI wheels have no launch packages. test/test_launch.py checks statically that
every executable, parameter and argument named here exists.)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("ice_melt_sim")
    args = [
        DeclareLaunchArgument("scene", default_value="ice_cube_in_tray", description="scene file or built-in name"),
        DeclareLaunchArgument("device", default_value="", description="cpu, cuda:0; empty: Warp's default"),
        DeclareLaunchArgument("params_file", default_value=os.path.join(share, "config", "params.yaml")),
        DeclareLaunchArgument("record_bag", default_value="", description="new rosbag2 folder; empty: off"),
        DeclareLaunchArgument("rerun", default_value="", description="save:PATH.rrd, spawn, serve; empty: off"),
        DeclareLaunchArgument("namespace", default_value=""),
        DeclareLaunchArgument("rviz", default_value="false", description="also start RViz with rviz/ice_melt.rviz"),
    ]
    node = Node(
        package="ice_melt_sim", executable="ice_melt_node", name="ice_melt_sim",
        namespace=LaunchConfiguration("namespace"), output="screen",
        parameters=[LaunchConfiguration("params_file"), {
            "scene": LaunchConfiguration("scene"), "device": LaunchConfiguration("device"),
            "record_bag": LaunchConfiguration("record_bag"), "rerun": LaunchConfiguration("rerun")}])
    rviz = Node(package="rviz2", executable="rviz2", arguments=["-d", os.path.join(share, "rviz", "ice_melt.rviz")],
                condition=IfCondition(LaunchConfiguration("rviz")))
    return LaunchDescription(args + [node, rviz])
