# Every object found in one image.
std_msgs/Header header
ObjectPose[] objects
