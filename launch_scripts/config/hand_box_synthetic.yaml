# hand_box with the OpenPose-contract hand keypoint network trained on the generator's
# articulated hand (models/hand-openpose; `manigraph vision train-hand`): the camera image
# letterboxed to 368 x 368, 22 heatmaps at stride 8.
ros:
  health_period_s: 5
hand:
  backend: openpose
  network: models/hand-openpose/model.onnx
  input_size: 368
  # No false hands on held-out images without a hand at 0.2 (5 of 34 at 0.1).
  threshold: 0.2
box:
  min_keypoints: 5
  padding_px: 8
  # Depth at the keypoints (the hand's own surface, not the table between fingers), moved
  # behind it by half the generator's hand thickness (3 cm): the hand's centre, which the
  # builder's point-to-box test expects.
  depth_from: keypoints
  surface_to_center_m: 0.015
sync:
  slop_s: 0.010
  queue_size: 10
