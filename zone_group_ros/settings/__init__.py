"""Settings of every stage: the declarative parameter specs (:mod:`~zone_group_ros.settings.spec`) and the shipped
parameter files (:mod:`~zone_group_ros.settings.files`). ROS-free; the nodes turn specs into rclpy descriptors."""
