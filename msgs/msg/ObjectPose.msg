# One object found by the pose estimator (DOPE contract).
string class_name
string instance_id
# Pose of the cuboid centre in the camera frame (metres).
geometry_msgs/Pose pose
# Cuboid dimensions x, y, z (metres).
geometry_msgs/Vector3 dimensions
# The 8 projected cuboid corners and the centroid in image pixels (z unused).
geometry_msgs/Point[] projected_cuboid
float32 score
