# Pair colour, depth, object poses and hand detection by capture stamp.
ros:
  health_period_s: 5
sync:
  # 40 ms, just over one frame at 30 FPS: dope_pose and hand_box each skip the frames queued
  # behind the newest, rarely the same ones, so a frame one network skipped takes the other
  # network's answer of the neighbouring frame. Frames both answered still pair exactly
  # (the nearest stamps win). docs/results.md: 148 -> 167 graphs of 235 frames, mean of five.
  slop_s: 0.040
  queue_size: 30
