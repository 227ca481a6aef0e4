"""Groups fused around the vehicle: the groups of several cameras' pipelines brought into one vehicle frame
through TF, the same group seen by two cameras merged, fused ids kept over time (ROS-free; the node is
``zone_group_ros.ros.fusion_node``)."""
