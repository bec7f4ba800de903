# Ablation: maniac_ours_e2e_node_codes.yaml with weight averaging (weight_average_decay
# 0.995: an average of the weights and batch-norm statistics after every step, with a
# warm-up; validation, the checkpoint and the saved model use the average). Why: this
# model's test accuracy moves by up to 0.08 from rounding alone (docs/results.md
# "End-to-end training step"), and an average along the run is less sensitive to where the
# last steps landed. docs/results.md "Weight averaging in the end-to-end model".
# Rule set before the run (2026-12-20, eighth session): seeds 0, 1 and 2 on the fixed
# split, `manigraph train --config THIS --window 4 --seed S --out runs/e2e_weight_average/seedS`;
# taken if the median validation weighted F1 is at least 0.866 (0.01 above the 0.856 of
# maniac_ours_e2e_node_codes.yaml's runs with the same code) and every seed keeps the
# reconstruction goals on validation (AUC >= 0.97, nodes exact >= 99 %, classes >= 90 %);
# only then are the three seeds and their ensemble scored on test, once.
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
weight_average_decay: 0.995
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
