"""zone_group_ros: pedestrian group detection with zone-based clustering, and group tracking, for ROS 2."""

__version__ = '0.1.0'
