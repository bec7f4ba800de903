# The generator's ground truth as detections, at the default noise (as
# launch_scripts/config/ground_truth_detections.yaml), except that an object showing fewer
# than 100 pixels of a 640 x 480 frame is not reported: a covered object leaves the scene
# graph, as MANIAC's segments do (its uncovered apple comes into view only as the bowl lifts).
ros:
  health_period_s: 5
detections:
  position_noise_m: 0.002
  rotation_noise_deg: 1.0
  hand_position_noise_m: 0.003
  hand_box_noise_px: 1.5
  drop_probability: 0.02
  min_visible_pixels: 100
  seed: 0
