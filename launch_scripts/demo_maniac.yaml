description: "MANIAC test split -> scene_graph_replay -> gnn_predictor (committed model) -> /action_prediction"
# Run from the repository root, inside the private network namespace:
#   bash launch_scripts/demo_maniac.sh
environment:
  ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
grace_period_s: 5
nodes:
  - name: gnn_predictor
    executable: gnn_predictor
    # The refit of the second cross-validation's choice: chosen out of fold, reads the window
    # only, three networks (docs/results.md "Cross-validation, continued").
    args: [--config, launch_scripts/config/gnn_predictor.yaml, --model, models/maniac-ours-refit-w4]
  - name: scene_graph_replay
    executable: scene_graph_replay
    args: [--config, launch_scripts/config/replay_maniac_test.yaml]
    start_delay_s: 0.5
    # The demo ends when the replay has published the whole split.
    on_exit: shutdown
