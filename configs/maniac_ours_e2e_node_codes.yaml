# Our end-to-end model with node codes: maniac_ours_e2e_histogram.yaml with a variational
# code of 16 numbers per node beside the window's code (model.node_codes: each node's
# sample joins the decoder vector of the slot it fills). Chosen for the contacts on
# validation (touching F1 0.663 against 0.321, weighted F1 0.870 against 0.879, seeds 0
# and 1) and on the scene-grouped folds (0.599 against 0.348); docs/results.md "Node codes".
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
  node_codes: 16          # a code per node: the contacts need not survive one pooled vector
