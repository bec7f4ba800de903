# Ablation: maniac_ours_e2e_histogram.yaml plus time-reversed training demonstrations of put
# on top and take down (each played backwards is the other; reconstruction targets are the
# reversed graphs). Taken for the action model on the scene-grouped folds (docs/results.md
# "Time-reversed copies on the scene-grouped folds"); this asks the same of the end-to-end model.
dataset: maniac
root: maniac
window: 4
window_mode: demo-bounded
objective: end-to-end
alpha: 1.0
kl_weight: 0.001
epochs: 100
patience: 30
batch_size: 32
learning_rate: 0.003
weight_decay: 0.0001
lr_schedule: cosine
label_smoothing: 0.1
class_balanced: false
balanced_relations: true   # touching pairs are rare next to "not connected" ones
seed: 0
threads: 1
time_reversed_pairs:
  - [put on top, take down]
selection: action-and-reconstruction   # an end-to-end checkpoint must reconstruct too
model:
  hidden: 64
  edge_hidden: 64
  share_edge_network: false
  edge_type_speedup: true
  head: temporal-gru
  gru_hidden: 64
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: count-slots
  latent: 128
  max_nodes: 0
  step_features: true     # the decoder must know which step a slot belongs to
  canonical_slots: true   # slots ordered by (step, class): what the counts spell out
  vae_skip: true          # class and step reach the latent unmixed
  initial_logvar: -6.0    # start nearly deterministic: exact counts drown in unit noise
  histogram_code: true    # the counts come from the code's histogram part
