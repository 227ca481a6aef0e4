"""ros2 launch zone_group_ros pipeline.launch.py [config:=/path/to/params.yaml] [namespace:=cam1]

The same nodes that ``zone-group launch`` starts (detector, grouping, tracker, markers), for ROS 2 installs that
have ``launch_ros``. Play a converted bag beside it with ``ros2 bag play BAG`` or ``zone-group play BAG``.

``namespace:=cam1`` puts every node and topic under ``/cam1`` (the nodes' topic names are relative, and the shipped
configs' ``/**/<node>:`` sections serve a node in any namespace): one launch per camera, side by side in one domain.
Play a camera's bag into it with ``zone-group play BAG --namespace cam1`` (or ``ros2 bag play BAG --remap
/camera/image_raw/compressed:=/cam1/camera/image_raw/compressed ...``).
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
    namespace = LaunchConfiguration('namespace')
    nodes = [
        Node(package='zone_group_ros', executable=name, name=name, namespace=namespace, parameters=[config],
             output='screen')
        for name in ('detector_node', 'grouping_node', 'tracker_node', 'markers_node')
    ]
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value=str(default_config),
                              description='parameter YAML for the nodes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node and topic (e.g. cam1: /cam1/pedestrian_groups)'),
        *nodes,
    ])
