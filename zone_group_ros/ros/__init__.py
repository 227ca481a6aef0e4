"""Thin ROS 2 wrappers: message conversion, nodes, and the DDS-side tools (topic, play, record)."""
