# camera_driver playing a RealSense .bag (the path comes from the launch argument `bag`).
ros:
  health_period_s: 5
camera:
  align_depth: true
  end_of_bag_timeout_s: 2.0
linger_after_end_s: 1.5
