# scene_graph_builder on synchronised frames of the synthetic demonstrations.
ros:
  health_period_s: 5
input: synchronized_frame
builder:
  touching_margin_m: 0.02
  # The thesis's 2D-box + depth-range hand test calls a hand hovering over an object seen
  # obliquely touching (0.80 of frames right vs 0.99; docs/results.md): the 3D point test.
  hand_test: point_to_box
  hand_contact_distance_m: 0.035
  hold_frames: 5
  # A network missing an object for one or two frames: the object stays at its last pose
  # (chosen on the validation demonstrations with the networks in the loop, 0.928 per
  # window against 0.906 without; longer holds and confirmation lost: docs/results.md).
  object_tracks: {max_missed_frames: 2, min_consecutive_frames: 1}
  # The generator's object names -> MANIAC classes (the rest match case-insensitively).
  class_map:
    cleaver: Chopper
    cucumber: Cucumber
    knife: Knife
    bread: Bread
    bowl: Bowl
    ball: Ball
    small_box: Box
    big_box: Box
    spoon: Spoon
    cup: Cup
    liquid: Liquid
