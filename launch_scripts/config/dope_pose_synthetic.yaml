# dope_pose with the DOPE-contract networks trained on the generator's objects
# (models/README.md; `manigraph vision train-dope`). Trained at 256x192: frames are resized
# to that height. The objects of the pushing, put-on-top and take-down demonstrations (small
# box, cup, big box) have networks; the other catalogue objects do not yet (docs/results.md).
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
  # RGB-D: each pose slid along its viewing ray onto the aligned depth (the colour-only
  # poses of these networks are right across the ray but often centimetres off along it;
  # held-out detection 0.77-0.80 -> 0.98-0.99, docs/results.md). Then each pose is fitted
  # to the depth in all six degrees of freedom (the slide fixes distance, not orientation:
  # rotation 5-6 deg -> 1-2 deg median; fit settings chosen on seeds 6,000,000-6,000,299).
  depth_refinement:
    enabled: true
    fit_pose: true
    # A thin or flat object's PnP distance can be tens of centimetres off; the slide along
    # the ray corrects it from the depth (0.8 m instead of 0.25: detected more often for every
    # object on the tuning seeds 6,000,000+, e.g. bread 0.74 -> 0.87; docs/results.md).
    max_shift_m: 0.8
  # With the articulated hand over an object the networks also fire weakly (0.1-0.4) on the
  # hand and the object under it; real detections score 0.7-1.0 (held-out detection is the
  # same at 0.5). Objects cannot share space: of two overlapping boxes the weaker goes.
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
sync:
  slop_s: 0.010
  queue_size: 10
# Run the networks on the newest complete frame only (frames queued behind it are dropped,
# counted in the stats): when they take longer than a frame interval a backlog only adds latency.
latest_frame_only: true
