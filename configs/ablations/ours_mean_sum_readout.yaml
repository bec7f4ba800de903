# Ablation: the temporal head reads each step's mean and scaled sum (the sum keeps how many
# nodes of a kind there are, so an object appearing or vanishing changes it).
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
  readout: mean-sum
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
