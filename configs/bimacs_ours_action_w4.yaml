# Bimacs-format training on the ZED recording: leave one subject out (test_subject), the
# validation take of the other subject held out, both hands (left hand mirrored), 2 of 3
# idle/hold windows dropped from training (Dreher et al.).
# The choice until the thirtieth session (2026-12-25), and the base of the candidates in
# configs/bimacs_candidates.txt; configs/bimacs_ours_action.yaml is the choice now.
dataset: bimacs
root: bimacs_zed
window: 4
objective: action
epochs: 15
patience: 5
batch_size: 128
learning_rate: 0.003
weight_decay: 0.0001
lr_schedule: cosine
label_smoothing: 0.1
test_subject: 2
validation_take: 9
drop_idle_hold: true
model:
  edge_hidden: 64
  share_edge_network: false
  head: temporal-gru
  head_dropout: 0.3
  conv_dropout: 0.1
  step_features: true
  reconstruction: none
