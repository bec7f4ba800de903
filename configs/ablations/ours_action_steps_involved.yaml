# ours_action_steps without the uninvolved objects: each window first loses every object
# that is not a hand and touches nothing in any of its steps (bystanders), in training and
# inference alike, so the network cannot learn which bystander sets go with which action.
# Validation-only choice; docs/results.md.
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
  drop_uninvolved_objects: true   # bystanders (objects nothing touches in the window) are left out
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
