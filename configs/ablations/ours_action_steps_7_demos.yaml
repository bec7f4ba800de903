# Learning curve: `ours_action_steps` trained on the first 7 of the 10 training
# demonstrations of each action, scored on the same validation demonstrations (11-13).
# Had fewer demonstrations scored clearly lower, a refit on training + validation
# (`train_on_validation`) would be expected to help; they did not (docs/results.md,
# "Learning curve").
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
training_demonstrations: 7
model:
  hidden: 64
  edge_hidden: 64
  share_edge_network: false
  edge_type_speedup: true
  head: temporal-gru
  gru_hidden: 64
  step_features: true    # each node also knows its step: messages along temporal edges then say which way time runs
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
