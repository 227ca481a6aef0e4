# All pedestrians found in one image.

# Header of the source image: stamp = the image's capture time, frame_id = the camera's optical frame.
std_msgs/Header header

# Size of the source image in pixels (needed by the far-away filter and the grid method); 0 if unknown.
uint32 image_width
uint32 image_height

Pedestrian[] pedestrians

# Frame of the pedestrians' GroundPoint fields (see GroundPoint); empty when no ground positions are given.
string ground_frame_id
