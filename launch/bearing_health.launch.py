"""
Launch a vibration_source / defect_estimator pair (real ROS 2 Jazzy installs).

``ros2 launch bearing_health bearing_health.launch.py [config:=default_6205.yaml]
[namespace:=/line1/motor3]``: both nodes read the same parameter file and share a namespace,
so several pairs (a fleet) run side by side and report on /diagnostics independently.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node


def generate_launch_description():
    """Return the launch description: a source and an estimator in one namespace."""
    config_dir = os.path.join(get_package_share_directory('bearing_health'), 'config')
    config = PathJoinSubstitution([config_dir, LaunchConfiguration('config')])
    namespace = LaunchConfiguration('namespace')
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value='default_6205.yaml',
                              description='parameter file in share/bearing_health/config'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the pair, e.g. /line1/motor3'),
        Node(package='bearing_health', executable='vibration_source', name='vibration_source',
             namespace=namespace, parameters=[config], output='screen'),
        Node(package='bearing_health', executable='defect_estimator', name='defect_estimator',
             namespace=namespace, parameters=[config], output='screen'),
    ])
