# The thesis network end to end (thesis Table 7): action + VAE adjacency reconstruction,
# loss = alpha * (BCE + KL) + CE with alpha 0.7, batch 64.
dataset: maniac
root: maniac
window: 4
window_mode: demo-bounded
objective: end-to-end
alpha: 0.7
kl_weight: 1.0
epochs: 300
patience: 60
batch_size: 64
learning_rate: 0.01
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
  reconstruction: thesis-adjacency
  latent: 256
  max_nodes: 0          # = largest training window (13 / 26 / 52 for W = 1 / 2 / 4)
