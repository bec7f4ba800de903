# Ablation: ours_action_steps plus time-reversed training demonstrations of put on top and
# take down only (each played backwards is the other); hiding and uncover stay as they are, since
# their reversed copies lowered both on the scene-grouped folds (docs/results.md "Time-reversed
# copies on the scene-grouped folds").
dataset: maniac
root: maniac
window: 4
window_mode: demo-bounded
objective: action
epochs: 150
patience: 50
batch_size: 32
learning_rate: 0.003
weight_decay: 0.0001
lr_schedule: cosine
label_smoothing: 0.1
class_balanced: false
seed: 0
threads: 1
time_reversed_pairs:
  - [put on top, take down]
model:
  hidden: 64
  edge_hidden: 64
  share_edge_network: false
  edge_type_speedup: true
  head: temporal-gru
  gru_hidden: 64
  step_features: true
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
