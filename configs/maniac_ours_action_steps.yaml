# Our action model (maniac_ours_action.yaml) with the step one-hot on the node features
# (validation weighted F1, W=4, seeds 0-2: 0.888 / 0.888 / 0.876 against 0.885 / 0.869-0.885;
# docs/results.md). The committed models/maniac-ours-action-w* are from maniac_ours_action.yaml.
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
