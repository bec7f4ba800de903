# scene_graph_replay: the MANIAC test split, every keyframe, 50 graphs per second.
ros:
  health_period_s: 5
replay:
  source:
    kind: maniac
    split: test        # root unset: $MANIGRAPH_SHARED/datasets/maniac
  rate_hz: 50
  wait_for_subscribers: 1
  wait_timeout_s: 20
  linger_s: 1
