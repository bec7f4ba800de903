# Ablation: maniac_ours_e2e_node_codes.yaml at batch 64 instead of 32 (same learning rate and
# schedule). Why: one end-to-end epoch is still above the <= 1 s speed goal at batch 32
# (1.00-1.02 s on both cores with the packed pair loss), and half the steps halve the
# per-step costs (the optimizer's pass over 2.85M parameters, every small operation); the
# action model's sweep found batch 64 within the seed spread on validation (0.882 against
# 0.880). docs/results.md "End-to-end model at batch 64".
# Rule set before the run (2026-12-20, eighth session): seeds 0, 1 and 2 on the fixed
# split, `manigraph train --config THIS --window 4 --seed S --out runs/e2e_batch_64/seedS`;
# taken if the median validation weighted F1 is at least 0.846 (at most 0.01 below the
# 0.856 of maniac_ours_e2e_node_codes.yaml's runs: a change for speed must not cost more
# than the seed spread) and every seed keeps the reconstruction goals on validation (AUC >=
# 0.97, nodes exact >= 99 %, classes >= 90 %); only then are the three seeds and their
# ensemble scored on test, once, and reported beside batch 32.
dataset: maniac
root: maniac
window: 4
window_mode: demo-bounded
objective: end-to-end
alpha: 1.0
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
