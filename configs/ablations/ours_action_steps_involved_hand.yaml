# ours_action_steps_involved, but an object takes part only if a chain of contacts joins
# it to a hand in some step of the window (model.involved_through_hand): a contact between
# two bystanders, e.g. a false one from the perception networks, keeps neither.
# Validation-only choice (MANIAC validation and the synthetic validation demonstrations);
# docs/results.md, Table 12.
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
  involved_through_hand: true
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
