# One pedestrian seen in one image (in the spirit of vision_msgs/Detection2D, which is not used
# so that the package needs no vision_msgs).

# Identity of this pedestrian. For detector output: the detection's index within this frame
# (0..N-1). For ground truth: the dataset's track id. For tracked individuals: the track id.
int64 id

# Bounding box in image pixels (see ImageBox for the frame convention).
ImageBox box

# Detector score: a confidence in [0, 1] for the ssdlite, fasterrcnn and onnx backends; the linear SVM's margin
# (roughly -0.5 to 3) for hog; 1.0 for ground truth; 0 for a predicted pedestrian (see `predicted`).
float32 score

# Class name as the source names it, e.g. "person" (COCO), "Pedestrian" (KITTI), "1" (MOT class id).
string class_name

# Fraction of the person that is visible in [0, 1], when the source knows it (MOT gt); -1 when unknown.
float32 visibility

# Track id across keyframes, from the grouping node's association (or the dataset's own id when it runs with
# track_ids = given); -1 when the pedestrian is not tracked (the detector's output).
int64 track_id

# Image-plane velocity of the box's foot point (bottom centre), pixels per second (x right, y down), estimated
# over keyframes by the association; 0 when unknown (first sighting, or not tracked).
float64 velocity_x
float64 velocity_y

# Position on the ground (see GroundPoint); valid = false when unknown.
GroundPoint ground

# True when the detector missed this tracked pedestrian on this keyframe and the grouping kept it from its track
# (tracks through misses): `box` and `ground` are predicted from its velocity, `score` is 0. False for detections.
bool predicted

# Consecutive keyframes on which the detector has missed this pedestrian (0 for a detection).
uint32 missed_keyframes
