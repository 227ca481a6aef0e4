# All pedestrian groups in one image.

# What `groups` means on this message (a planner must not read "no keyframe yet" as "nobody there"):
uint8 STATE_OK = 0                # groups from the latest keyframe, detected or tracked to this frame
uint8 STATE_NO_KEYFRAME_YET = 1   # no keyframe groups have arrived yet: `groups` is empty because nothing is known
uint8 STATE_KEYFRAME_LATE = 2     # keyframe groups have stopped coming (longer than the tracker's watchdog
                                  # allows): the groups are tracked or coasted from an old keyframe

# Header of the source image: stamp = the image's capture time, frame_id = the camera's optical frame.
std_msgs/Header header

# Clustering method that produced the groups: kmeans, dbscan, grid, z-kmeans, z-dbscan, or a method added later
# (see the grouping node's `method` parameter).
string method

# True if this frame is a detection keyframe (groups freshly clustered), false if the groups were tracked.
bool keyframe

# STATE_OK, STATE_NO_KEYFRAME_YET or STATE_KEYFRAME_LATE.
uint8 state

# Seconds from the stamp of the keyframe whose groups these are to this message's stamp (0 on the keyframe
# itself and while state is STATE_NO_KEYFRAME_YET).
float64 keyframe_age_sec

# Size of the source image in pixels; 0 if unknown.
uint32 image_width
uint32 image_height

Group[] groups

# Ids of groups whose tracker failed on this frame: they are left out of `groups` until the next keyframe.
uint64[] lost_group_ids

# True when group ids are kept over time by the grouping itself (temporal methods): the same id is the same group
# on every keyframe. False: ids are per-keyframe indices, made stable by the tracker.
bool persistent_ids

# Frame of the GroundPoint fields (see GroundPoint); empty when no ground positions are given.
string ground_frame_id
