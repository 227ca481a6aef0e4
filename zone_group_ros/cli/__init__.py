"""The ``zone-group`` command: ``main`` (the dispatcher) and one module per subcommand. Subcommands that are
ROS tools live in ``zone_group_ros.ros.tools``, the report in ``zone_group_ros.evaluation.report``.
"""

