# The action predicted for the most recent window of scene graphs.
# Stamp of the newest graph in the window.
std_msgs/Header header
string action
# Probability of the predicted action.
float32 confidence
# Every action label, in model output order, and its probability.
string[] labels
float32[] probabilities
# Graphs in the window, and the stamps of those graphs, oldest first.
uint32 window_size
builtin_interfaces/Time[] window_stamps
# Identifier of the model (its manifest's model_id).
string model_id
