# Our action model: a GRU over the per-graph embeddings of the window (the time axis), plus
# the whole-window pooling; dropout, label smoothing, class-balanced loss, AdamW with cosine
# decay. Each choice was kept only if it helped on the validation split (docs/results.md);
# class-balanced loss, mean+max readout, step features and message-free no-connection
# edges did not, so they are off.
dataset: maniac
root: maniac
window: 4
window_mode: demo-bounded
objective: action
epochs: 150
patience: 50
batch_size: 32
learning_rate: 0.001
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
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
