# The end-to-end choice since 2026-12-20 (ninth session): ours_e2e_node_codes_batch_64.yaml
# with the reconstruction weight alpha 0.3 instead of 1 (loss = alpha * (reconstruction +
# KL) + cross-entropy), nothing else changed. Chosen on validation by the rule of
# configs/sweeps/ours_e2e_node_codes_batch_64_alpha.txt (median validation weighted F1 0.882
# against 0.867 at alpha 1, every seed keeping the reconstruction goals); docs/results.md
# "The reconstruction weight alpha".
dataset: maniac
root: maniac
window: 4
window_mode: demo-bounded
objective: end-to-end
alpha: 0.3
kl_weight: 0.001
epochs: 100
patience: 30
batch_size: 64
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
