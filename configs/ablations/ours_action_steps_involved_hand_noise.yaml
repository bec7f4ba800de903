# ours_action_steps_involved_hand trained on noisy graphs (detection_noise): every epoch
# each training window loses some objects in some steps and has some contacts flipped, as
# our perception networks do to the graphs of the synthetic demonstrations (a false contact
# on a bystander, a contact missed while the hand moves). Validation-only choice: MANIAC
# validation picks the checkpoint, the synthetic validation demonstrations with every
# network in the loop pick the variant (docs/results.md, Table 12).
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
detection_noise:
  drop_object: 0.1
  flip_contact: 0.05
model:
  hidden: 64
  edge_hidden: 64
  share_edge_network: false
  edge_type_speedup: true
  head: temporal-gru
  gru_hidden: 64
  step_features: true
  drop_uninvolved_objects: true
  involved_through_hand: true
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
