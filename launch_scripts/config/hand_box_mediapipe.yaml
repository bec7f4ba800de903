# hand_box with the real MediaPipe palm detector + hand landmark networks (Apache-2.0,
# ../shared/models/mediapipe, paths relative to the repository root).
ros:
  health_period_s: 5
hand:
  backend: mediapipe
  palm_network: ../shared/models/mediapipe/palm_detection_full.onnx
  landmark_network: ../shared/models/mediapipe/hand_landmark_full.onnx
  palm_threshold: 0.5
  presence_threshold: 0.5
box:
  min_keypoints: 5
  padding_px: 8
sync:
  slop_s: 0.010
  queue_size: 10
