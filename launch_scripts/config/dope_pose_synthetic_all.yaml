# dope_pose with every DOPE-contract network trained on the generator's objects (14 of its 15;
# models/README.md; held-out detection per object in docs/results.md), for cucumber, knife,
# carrot, sausage, cleaver, bread and plate the continued ones (models/dope-<object>-continued*,
# the last continuation of each), for bowl and apple the ones also trained on demonstration
# frames (models/dope-<object>-demo-scenes: they lost the bowl beside the apple and the apple
# half hidden behind a stack; validation demonstrations 0.921 -> 0.930 per window).
# What the Table 12 analogue runs with `--dope-config`; the default pipeline
# (dope_pose_synthetic.yaml) runs only the networks of its demonstration's objects (each
# network costs ~4-9 ms per frame on this CPU).
# Same post-processing as dope_pose_synthetic.yaml (RGB-D slide + pose fit, min_score,
# max_overlap). The one object without a network, the liquid (inside the bowl: the camera
# does not see it), stays ground truth in evaluate-demos.
ros:
  health_period_s: 5
dope:
  input_height: 192
  models:
    - class_name: small_box
      network: models/dope-small_box/model.onnx
      dimensions_cm: [7.0, 7.0, 6.0]
    - class_name: cup
      network: models/dope-cup/model.onnx
      dimensions_cm: [9.0, 9.0, 8.0]
    - class_name: big_box
      network: models/dope-big_box/model.onnx
      dimensions_cm: [11.0, 11.0, 6.0]
    - class_name: bowl
      network: models/dope-bowl-demo-scenes/model.onnx
      dimensions_cm: [15.0, 15.0, 7.0]
    - class_name: apple
      network: models/dope-apple-demo-scenes/model.onnx
      dimensions_cm: [6.5, 6.5, 5.5]
    - class_name: ball
      network: models/dope-ball/model.onnx
      dimensions_cm: [5.0, 5.0, 5.0]
    - class_name: bread
      network: models/dope-bread-continued/model.onnx
      dimensions_cm: [13.0, 10.0, 8.0]
    - class_name: plate
      network: models/dope-plate-continued_2/model.onnx
      dimensions_cm: [18.0, 18.0, 1.5]
    - class_name: cucumber
      network: models/dope-cucumber-continued/model.onnx
      dimensions_cm: [20.0, 4.5, 4.5]
    - class_name: knife
      network: models/dope-knife-continued_4/model.onnx
      dimensions_cm: [20.0, 2.0, 5.0]
    - class_name: carrot
      network: models/dope-carrot-continued_2/model.onnx
      dimensions_cm: [15.0, 3.0, 3.0]
    - class_name: sausage
      network: models/dope-sausage-continued/model.onnx
      dimensions_cm: [12.0, 3.0, 3.0]
    - class_name: spoon
      network: models/dope-spoon/model.onnx
      dimensions_cm: [2.5, 2.5, 14.0]
    - class_name: cleaver
      network: models/dope-cleaver-continued_3/model.onnx
      dimensions_cm: [16.0, 3.0, 7.0]
  depth_refinement:
    enabled: true
    fit_pose: true
    # A thin or flat object's PnP distance can be tens of centimetres off; the slide along
    # the ray corrects it from the depth (0.8 m instead of 0.25: detected more often for every
    # object on the tuning seeds 6,000,000+, e.g. bread 0.74 -> 0.87; docs/results.md).
    max_shift_m: 0.8
  # Near a symmetric object's labelling boundary a network mixes two corner labellings,
  # and a hand can misplace a corner; PnP over all nine points then bends the pose. Up to
  # three points are left out for the pose most points agree on, a corner counting as any
  # of its images under the cuboid's symmetry about its vertical axis (these objects are
  # uniformly coloured). Chosen on the tuning seeds 6,000,000+: plate 0.94 -> 0.99, carrot
  # 0.94 -> 0.98, knife 0.94 -> 0.99, no object worse (docs/results.md).
  robust_pnp:
    outlier_px: 4.0
    max_dropped: 3
    yaw_symmetric: true
  min_score: 0.5
  max_overlap: 0.3
  # A scene holds a few of the fourteen objects, and a network costs the same whether it
  # finds its object or not: after a full first frame, a network whose object was not found
  # in the last 30 frames searches on every fourth frame only (staggered): 5.1 networks
  # per frame instead of 14 on the built-in demonstration. Validation (seeds 0-4): 0.921 per
  # window against 0.928 with every network on every frame (docs/results.md).
  schedule:
    search_every: 4
    keep_running_frames: 30
sync:
  slop_s: 0.010
  queue_size: 10
# Run the networks on the newest complete frame only (frames queued behind it are dropped,
# counted in the stats): when they take longer than a frame interval a backlog only adds latency.
latest_frame_only: true
