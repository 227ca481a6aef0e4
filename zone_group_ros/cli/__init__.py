"""The ``zone-group`` command: ``main`` (the dispatcher) and one module per subcommand. Subcommands that are
ROS tools live in ``zone_group_ros.ros.tools``. The commands parse arguments and print; what they compute lives in
the packages below (``evaluation``, ``datasets``, ``grouping``, ...), which never import ``cli``.
"""

