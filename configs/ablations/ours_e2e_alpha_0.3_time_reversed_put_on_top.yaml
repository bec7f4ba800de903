# Ablation: maniac_ours_e2e_alpha_0.3.yaml (the end-to-end choice) plus time-reversed training
# demonstrations of put on top and take down (each played backwards is the other), as the
# action choice has them. Why: on the scene-grouped folds the reversed copies were taken for
# the action model (0.842 against 0.835; put on top 11 of 12 on test), and every end-to-end
# run without them gets put on top 0 of 12 and take down 0 of 16 on test (9 % of its windows).
# On the scene-grouped folds, with class dropout and previous relations, they tied (0.821
# against 0.822); this end-to-end choice has neither, and was never run with them.
# Rule set before the runs (2026-12-20, ninth session): seeds 0, 1 and 2 on the fixed split,
# `manigraph train --config THIS --window 4 --seed S --out runs/e2e_alpha_reversed/seedS`;
# taken if the median validation weighted F1 is at least 0.882 (the choice's: the copies come
# with evidence from the folds, so validation must only not speak against them) and every
# seed keeps the reconstruction goals on validation (AUC >= 0.97, nodes exact >= 99 %,
# classes >= 90 %); only then are the three seeds and their ensemble scored on test, once.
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
time_reversed_pairs:
  - [put on top, take down]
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
