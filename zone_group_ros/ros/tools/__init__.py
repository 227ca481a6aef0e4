"""ROS tools that stand in for the ``ros2`` CLI here: topic, play (and its node), record, launch."""

