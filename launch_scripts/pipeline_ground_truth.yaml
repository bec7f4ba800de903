description: "RealSense bag -> camera_driver -> ground_truth_detections (TEST SOURCE, not a network) -> sync_listener -> scene_graph_builder -> gnn_predictor -> /action_prediction"
# Run from the repository root, inside the private network namespace:
#   bash launch_scripts/pipeline_ground_truth.sh [bag:=FILE truth:=FILE recording:=ID]
# (the wrapper renders the built-in demonstration first when it is missing).
environment:
  ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
grace_period_s: 5
arguments:
  bag: runs/synth/synth_put_on_top_0.bag
  truth: runs/synth/synth_put_on_top_0.truth.json
  recording: synth_put_on_top_0
  report: runs/pipeline_ground_truth_report.json
nodes:
  # Scores the graphs against the ground truth and times image -> graph -> prediction.
  - name: pipeline_probe
    executable: pipeline_probe
    args: [--truth, $(var truth), --report, $(var report)]
    on_exit: shutdown_on_failure
  - name: gnn_predictor
    executable: gnn_predictor
    args: [--config, launch_scripts/config/gnn_predictor.yaml]
  - name: scene_graph_builder
    executable: scene_graph_builder
    args: [--config, launch_scripts/config/builder_synthetic.yaml, --recording-id, $(var recording)]
  - name: sync_listener
    executable: sync_listener
    args: [--config, launch_scripts/config/sync_listener.yaml]
  - name: ground_truth_detections
    executable: ground_truth_detections
    args: [--config, launch_scripts/config/ground_truth_detections.yaml, --truth, $(var truth)]
  - name: camera_driver
    executable: camera_driver
    # Colour goes to ground_truth_detections, sync_listener and the probe; depth to
    # sync_listener; camera info to sync_listener and scene_graph_builder.
    args: [--config, launch_scripts/config/camera_bag.yaml, --bag, $(var bag), --wait-for-subscribers, "3,1,2"]
    # Let every subscriber match before the first frame (sensor topics are best effort).
    start_delay_s: 1.5
    # The run ends when the bag has been played.
    on_exit: shutdown
