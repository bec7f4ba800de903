# gnn_predictor with the committed MANIAC model (window of 4 keyframes).
ros:
  health_period_s: 5
model: models/maniac-ours-action-w4
predictor:
  window: 0              # 0: the model's window
  keyframes_only: true
  smoothing_decay: 0.0    # 0: each window alone (see docs/results.md "Smoothing over a demonstration's windows")
print_predictions: true
