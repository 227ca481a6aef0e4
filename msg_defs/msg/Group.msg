# A group of pedestrians walking together, in the spirit of SPENCER's TrackedGroup.

uint8 SOURCE_DETECTED = 0   # the group comes from clustering on a detection keyframe
uint8 SOURCE_TRACKED = 1    # the group box was propagated by the visual tracker between keyframes
uint8 SOURCE_COASTED = 2    # not measured on this frame: the tracker skipped it to keep up (overload) or lost the
                            # group between keyframes; the box is predicted from the last measured one and its velocity

# Group id. Within one message ids are unique; the tracker keeps the same id for the same group
# across frames and keyframes. The grouping node numbers groups 0..K-1 per keyframe, except for methods that
# keep group ids over time (GroupArray.persistent_ids), whose ids the tracker keeps.
uint64 id

# Union of the member boxes (keyframe), or the tracked box (between keyframes), image pixels.
ImageBox box

# Pedestrian.id of each member, as of the last keyframe that saw the group.
int64[] member_ids

# The members of member_ids that the detector missed on that keyframe and that are kept in the group from their
# track (Pedestrian.predicted); a subset of member_ids, empty when every member was detected.
int64[] predicted_member_ids

# Horizontal zone index (0 = nearest zone, lowest in the image) for the zone-based methods;
# -1 for methods without zones.
int32 zone

# SOURCE_DETECTED, SOURCE_TRACKED or SOURCE_COASTED.
uint8 source

# Frames since the group was first seen (0 on its first frame), counted on the image stream.
uint32 age_frames
# Consecutive frames the group has been SOURCE_COASTED (0 when measured on this frame).
uint32 coasted_frames
# Seconds since the group was first seen, from the image header stamps.
float64 age_sec

# Image-plane velocity of the box centre, pixels per second (x right, y down); 0 when unknown.
float64 velocity_x
float64 velocity_y

# Where the group stands (see GroundPoint). On keyframe_groups (the grouping node's output): the mean of its
# members' ground points. On pedestrian_groups (the tracker's output): the ground point of the box's foot line as
# tracked on this frame, with its ground velocity.
GroundPoint ground

# Radius of the circle around `ground.position` that holds every member's ground point plus half a body width
# (0.3 m), metres; 0 when ground.valid is false.
float64 extent_radius

# The cameras that saw this group on this time step: the namespaces of the pipelines whose groups were fused into
# it (fusion_node output, e.g. "/cam1"), and, index by index, the group's id in that camera's pedestrian_groups.
# Empty in a single pipeline's output.
string[] source_cameras
uint64[] source_group_ids
