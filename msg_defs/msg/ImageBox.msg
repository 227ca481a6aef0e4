# An axis-aligned box in image pixel coordinates.
# Frame: the image plane of the camera named by the enclosing message's header.frame_id;
# origin at the top-left corner of the top-left pixel, x to the right, y down (OpenCV convention).

float64 x        # left edge, pixels
float64 y        # top edge, pixels
float64 width    # pixels, > 0 for a valid box
float64 height   # pixels, > 0 for a valid box
