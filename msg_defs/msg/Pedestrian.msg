# One pedestrian seen in one image (in the spirit of vision_msgs/Detection2D, which is not used
# so that the package needs no vision_msgs).

# Identity of this pedestrian. For detector output: the detection's index within this frame
# (0..N-1). For ground truth: the dataset's track id. For tracked individuals: the track id.
int64 id

# Bounding box in image pixels (see ImageBox for the frame convention).
ImageBox box

# Detector confidence in [0, 1]; 1.0 for ground truth.
float32 score

# Class name as the source names it, e.g. "person" (COCO), "Pedestrian" (KITTI), "1" (MOT class id).
string class_name

# Fraction of the person that is visible in [0, 1], when the source knows it (MOT gt); -1 when unknown.
float32 visibility
