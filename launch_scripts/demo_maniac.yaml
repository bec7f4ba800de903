description: "MANIAC test split -> scene_graph_replay -> gnn_predictor (committed model) -> /action_prediction"
# Run from the repository root, inside the private network namespace:
#   bash launch_scripts/demo_maniac.sh
environment:
  ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
grace_period_s: 5
nodes:
  - name: gnn_predictor
    executable: gnn_predictor
    args: [--config, launch_scripts/config/gnn_predictor.yaml]
  - name: scene_graph_replay
    executable: scene_graph_replay
    args: [--config, launch_scripts/config/replay_maniac_test.yaml]
    start_delay_s: 0.5
    # The demo ends when the replay has published the whole split.
    on_exit: shutdown
