# One object (node) of a scene graph.
# Object class name in the graph's vocabulary (e.g. "Hand", "Bowl").
string class_name
# Stable identifier of the physical object for the whole recording.
string instance_id
# Pose of the object's box centre in the header's frame (metres); identity if unknown.
geometry_msgs/Pose pose
# Full box extents along the box axes (metres); zero if unknown.
geometry_msgs/Vector3 box_size
# Detection confidence in [0, 1].
float32 confidence
