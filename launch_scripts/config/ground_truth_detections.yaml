# TEST SOURCE: the generator's ground truth as detections, at the default noise
# (2 mm / 1 deg object poses, 3 mm / 1.5 px hand, 2 % of frames dropped).
ros:
  health_period_s: 5
detections:
  position_noise_m: 0.002
  rotation_noise_deg: 1.0
  hand_position_noise_m: 0.003
  hand_box_noise_px: 1.5
  drop_probability: 0.02
  seed: 0
