# The cross-validation's end-to-end choice trained on the fixed split like Table 7's other
# columns: maniac_ours_e2e_node_codes.yaml plus class dropout 0.6 with unseen classes as
# "unknown" and the previous step's relations, the options the cross-validations took for
# the end-to-end model (docs/results.md "Cross-validation, continued" and "Node codes": the
# demonstration-grouped folds took class dropout + previous relations, the scene-grouped
# folds then took node codes on top). Chosen on those folds only; Table 7 scores it once.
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
  class_dropout: 0.6      # training hides classes, so the action is read from the contacts too
  unknown_unseen_classes: true   # a class training never had is read as "unknown"
  previous_relations: true       # each pair also sees its relation in the step before
