# Ablation: ours_action_steps_time_reversed_put_on_top.yaml plus class substitution: in every
# training window each object that is not a hand takes another class of its group with
# probability 0.5 (in all its steps alike, drawn afresh each epoch). The groups are the
# categories of ours_action_steps_previous_categories.yaml (common sense, fixed before any run
# of that file), less body (hands keep their class) and the one-class toy group. Why: the test
# demonstrations pair actions with objects their training demonstrations lack (a banana cut,
# a pepper chopped, a spoon taken down, a carrot uncovered); swapped windows show each action
# with such combinations. docs/results.md "Class substitution on the scene-grouped folds".
dataset: maniac
root: maniac
window: 4
window_mode: demo-bounded
objective: action
epochs: 150
patience: 50
batch_size: 32
learning_rate: 0.003
weight_decay: 0.0001
lr_schedule: cosine
label_smoothing: 0.1
class_balanced: false
seed: 0
threads: 1
time_reversed_pairs:
  - [put on top, take down]
class_substitution:
  rate: 0.5
  groups:
    - [Knife, Chopper, Spoon]
    - [Bowl, Box, Cup, Plate]
    - [Apple, Banana, Bread, Carrot, Cucumber, Liquid, Pepper, Sausage, Slice]
model:
  hidden: 64
  edge_hidden: 64
  share_edge_network: false
  edge_type_speedup: true
  head: temporal-gru
  gru_hidden: 64
  step_features: true
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
