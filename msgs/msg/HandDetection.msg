# One detected hand: 2D box from its keypoints, 3D position from depth.
std_msgs/Header header
# Box in image pixels: x_min, y_min, x_max, y_max.
float32[4] box
# 21 keypoints (wrist, then 4 per finger from base to tip): x, y in pixels, z = score.
geometry_msgs/Point[] keypoints
# Hand position in the camera frame (metres), from the mean valid depth inside the box.
geometry_msgs/Point position
# False when no valid depth was found inside the box (position is then meaningless).
bool position_valid
float32 score
