# dope_pose: one DOPE-contract ONNX network per object class (DOPE's interface: 9 belief
# maps + 16 affinity fields at stride 8). The networks for the synthetic objects are trained
# in the next issue and will live under models/dope/; until then pass your own config
# (a converted release of DOPE's weights, with YCB dimensions by default):
#   bash launch_scripts/pipeline.sh dope_config:=my_dope.yaml
ros:
  health_period_s: 5
dope:
  input_height: 400
  models:
    - class_name: sugar_box
      network: models/dope/sugar_box.onnx
# Run the networks on the newest complete frame only (frames queued behind it are dropped,
# counted in the stats): when they take longer than a frame interval a backlog only adds latency.
latest_frame_only: true
