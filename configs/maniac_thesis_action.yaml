# The thesis network, action recognition only (thesis Table 6), on MANIAC.
# Train: manigraph train --config configs/maniac_thesis_action.yaml --window 4 --out runs/x
dataset: maniac
root: maniac            # resolved against $MANIGRAPH_SHARED/datasets
window: 4
window_mode: demo-bounded
objective: action
epochs: 300
patience: 60
batch_size: 32
learning_rate: 0.01     # thesis: 0.01 (0.001 for single graphs)
seed: 0
threads: 1
model:
  hidden: 64
  edge_hidden: 64
  share_edge_network: true
  edge_type_speedup: true
  head: thesis-lstm
  lstm_input: 8
  lstm_hidden: 8
  lstm_layers: 4
  head_dropout: 0.1
  reconstruction: none
