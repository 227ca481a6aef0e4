"""The camera input stage, ROS-free: decoding camera payloads (raw encodings, JPEG/PNG) into arrays
(:mod:`~zone_group_ros.sensors.images`), shared by the nodes, the bag tools and the batch runs."""
