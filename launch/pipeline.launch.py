"""ros2 launch zone_group_ros pipeline.launch.py [config:=/path/to/params.yaml]

The same nodes that ``zone-group launch`` starts (detector, grouping, tracker, markers), for ROS 2 installs that
have ``launch_ros``. Play a converted bag beside it with ``ros2 bag play BAG`` or ``zone-group play BAG``.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    default_config = Path(get_package_share_directory('zone_group_ros')) / 'config' / 'synthetic.yaml'
    config = LaunchConfiguration('config')
    nodes = [
        Node(package='zone_group_ros', executable=name, name=name, parameters=[config], output='screen')
        for name in ('detector_node', 'grouping_node', 'tracker_node', 'markers_node')
    ]
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value=str(default_config),
                              description='parameter YAML for the nodes'),
        *nodes,
    ])
