# dope_pose: one DOPE-contract ONNX network per object class (DOPE's interface: 9 belief
# maps + 16 affinity fields at stride 8), here for YCB objects: a converted release of
# DOPE's weights under models/dope/, with YCB dimensions. The networks trained for the
# synthetic objects (models/dope-<object>) run from dope_pose_synthetic*.yaml. Without depth
# refinement dope_pose reads no depth, so the camera waits for one depth subscriber fewer:
#   bash launch_scripts/pipeline.sh dope_config:=my_dope.yaml camera_subscribers:=4,2,4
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
