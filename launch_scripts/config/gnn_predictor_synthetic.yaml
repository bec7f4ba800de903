# gnn_predictor of the synthetic-demonstration pipeline (launch_scripts/pipeline.yaml): the
# Table 12 model, an ensemble of six MANIAC models (models/maniac-ours-ensemble-w4, chosen on
# the validation demonstrations with every perception network in the loop; docs/results.md).
ros:
  health_period_s: 5
model: models/maniac-ours-ensemble-w4
predictor:
  window: 0              # 0: the model's window
  keyframes_only: true
print_predictions: true
