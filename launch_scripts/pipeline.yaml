description: "RealSense bag -> camera_driver -> dope_pose + hand_box (ONNX networks) -> sync_listener -> scene_graph_builder -> gnn_predictor -> /action_prediction"
# Run from the repository root, inside the private network namespace:
#   bash launch_scripts/pipeline.sh [bag:=FILE truth:=FILE recording:=ID dope_config:=FILE hand_config:=FILE predictor_config:=FILE]
# Default: the built-in pushing demonstration, whose objects (a small box, a cup) have
# trained DOPE-contract networks; the hand is found by the trained OpenPose-contract hand
# network (hand_config:=launch_scripts/config/hand_box_mediapipe.yaml runs the real
# MediaPipe networks instead); the probe scores the graphs against its ground truth.
environment:
  ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
grace_period_s: 5
arguments:
  bag: runs/synth/synth_pushing_0.bag
  truth: runs/synth/synth_pushing_0.truth.json
  recording: synth_pushing_0
  dope_config: launch_scripts/config/dope_pose_synthetic.yaml
  hand_config: launch_scripts/config/hand_box_synthetic.yaml
  builder_config: launch_scripts/config/builder_synthetic.yaml
  sync_config: launch_scripts/config/sync_listener.yaml
  # The Table 12 model (an ensemble); launch_scripts/config/gnn_predictor.yaml runs one model.
  predictor_config: launch_scripts/config/gnn_predictor_synthetic.yaml
  report: runs/pipeline_report.json
  # Matched subscribers camera_driver waits for (colour, depth, camera info): depth has one
  # fewer (2) with a dope_config whose depth refinement is off.
  camera_subscribers: "4,3,4"
nodes:
  # Scores the graphs against the ground truth and times image -> graph -> prediction.
  - name: pipeline_probe
    executable: pipeline_probe
    args: [--truth, $(var truth), --report, $(var report)]
    on_exit: shutdown_on_failure
  - name: gnn_predictor
    executable: gnn_predictor
    args: [--config, $(var predictor_config)]
  - name: scene_graph_builder
    executable: scene_graph_builder
    args: [--config, $(var builder_config), --recording-id, $(var recording)]
  - name: sync_listener
    executable: sync_listener
    args: [--config, $(var sync_config)]
  - name: dope_pose
    executable: dope_pose
    args: [--config, $(var dope_config)]
  - name: hand_box
    executable: hand_box
    args: [--config, $(var hand_config)]
  - name: camera_driver
    executable: camera_driver
    # The first frame waits until every subscriber matched: colour goes to dope_pose,
    # hand_box, sync_listener and the probe; depth to the first three; camera info to them
    # and scene_graph_builder (a camera info that never arrives leaves hand_box without
    # intrinsics).
    args: [--config, launch_scripts/config/camera_bag.yaml, --bag, $(var bag), --wait-for-subscribers, $(var camera_subscribers)]
    # Networks load before the first frame.
    start_delay_s: 2.5
    on_exit: shutdown
