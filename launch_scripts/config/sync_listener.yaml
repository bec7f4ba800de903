# Pair colour, depth, object poses and hand detection by capture stamp.
ros:
  health_period_s: 5
sync:
  slop_s: 0.010
  queue_size: 30
