"""ROS-free core: filtering, zones, clustering, groups, tracking, metrics, datasets.

Nothing under this package may import rclpy or ROS message types; the nodes convert messages and call in here.
"""
