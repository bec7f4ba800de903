# One camera frame with the detections made from it, paired by capture stamp
# (approximate-time synchronisation; see sync_listener).
# Stamp of the colour image.
std_msgs/Header header
sensor_msgs/Image color
# Depth aligned to colour (16UC1, millimetres).
sensor_msgs/Image depth
sensor_msgs/CameraInfo camera_info
ObjectPoseArray object_poses
HandDetection hand
