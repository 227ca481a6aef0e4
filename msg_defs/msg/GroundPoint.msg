# Where a pedestrian or a group stands on the ground, from a monocular camera and the ground-plane assumption.
#
# Frame: the enclosing array's ground_frame_id. By default that is the camera's optical frame (header.frame_id:
# x right, y down, z forward, metres), and `position` is the 3-D ground contact point in it, so a planner can
# transform it with tf2 like any point of that frame. When the nodes' `ground_frame_id` parameter names another
# frame, it is a base_footprint-style frame (REP 103): origin on the ground below the camera, x forward, y left,
# z up (z = 0 for ground points).

# False: no position (no camera model yet, the box's foot line is at or above the horizon, or the box is
# invalid); every other field is then 0.
bool valid

# Ground contact point, metres.
geometry_msgs/Point position

# One-sigma uncertainty of `position`, metres: along the viewing direction (grows about with range squared)
# and across it.
float64 sigma_range
float64 sigma_lateral

# Ground velocity, metres per second, in the same frame; valid only when velocity_valid.
bool velocity_valid
geometry_msgs/Vector3 velocity
