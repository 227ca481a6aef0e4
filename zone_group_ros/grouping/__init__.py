"""The paper's grouping (Chen, Banitaan and Maleki, IEEE Access 2023), ROS-free.

Modules in the order the data passes them: ``filtering`` (validation, pedestrian classes, far-away filter),
``zones`` (horizontal zones from foot-line gaps), ``clustering`` (kmeans, dbscan, grid, z-kmeans, z-dbscan) and
``groups`` (the one entry point, ``group_frame``, with its ``GroupingParams``).
"""

