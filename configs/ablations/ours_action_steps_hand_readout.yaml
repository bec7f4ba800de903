# ours_action_steps + the hand readout: beside the mean over all nodes, the mean over the
# objects a hand touches (per step and per window), so the head sees which object is
# handled (take down: the cup off the box; uncover: the bowl off the apple). Validation-only
# choice; docs/results.md.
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
  step_features: true
  readout: mean-hand     # mean over all nodes beside the mean over the objects a hand touches
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
