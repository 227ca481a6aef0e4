"""Thin ROS 2 wrappers: the nodes, message conversion (``conversions``, the only place), and the tools in ``tools``."""
