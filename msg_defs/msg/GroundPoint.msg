# Where a pedestrian or a group stands on the ground, from a monocular camera and the ground-plane assumption.
#
# Frame: the enclosing array's ground_frame_id (metres). When that is the camera's optical frame
# (header.frame_id: x right, y down, z forward), `position` is the 3-D ground contact point in it, so a planner can
# transform it with tf2 like any point of that frame. Otherwise it is a body frame of REP 103 (x forward, y left,
# z up): the vehicle frame when the camera's mounting comes from TF, or a frame on the ground below the camera
# when it comes from parameters (see docs/parameters.md, `ground_frame_id`).

# False: no position (no camera model yet, the box's foot line is at or above the horizon, or the box is
# invalid); every other field is then 0.
bool valid

# Ground contact point, metres.
geometry_msgs/Point position

# One-sigma uncertainty of `position`, metres: along the viewing direction (grows about with range squared)
# and across it.
float64 sigma_range
float64 sigma_lateral

# Ground velocity, metres per second, in the same frame; valid only when velocity_valid, which is never true for
# a physically implausible speed (over the nodes' max_speed) or a jump from re-anchoring at a keyframe.
bool velocity_valid
geometry_msgs/Vector3 velocity
