# The scene graph of one frame: objects are nodes, spatial relations are edges.
std_msgs/Header header
SceneObject[] objects
Relation[] relations
# True when the relations changed (and the change held) at this frame.
bool keyframe
# Capture stamps of the source frames the graph was built from (colour, depth, ...).
builtin_interfaces/Time[] source_stamps
# Recording (demonstration, take) the graph belongs to; when it changes, a window of graphs
# starts afresh. Empty for a live camera.
string recording_id
