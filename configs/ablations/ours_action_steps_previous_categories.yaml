# ours_action_steps + previous_relations + class_categories: every node also reads the category of
# its class (body, utensil, container, food, toy; common sense, fixed before any run), which class
# dropout leaves in place. The same network as ours_action_steps_previous_relations.yaml otherwise.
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
model:
  hidden: 64
  edge_hidden: 64
  share_edge_network: false
  edge_type_speedup: true
  head: temporal-gru
  gru_hidden: 64
  step_features: true
  previous_relations: true   # each edge also reads its pair's relation one step earlier: a contact beginning differs from one ending
  head_dropout: 0.3
  conv_dropout: 0.1
  reconstruction: none
  class_categories:
    Hand: body
    Arm: body
    Body: body
    Knife: utensil
    Chopper: utensil
    Spoon: utensil
    Bowl: container
    Box: container
    Cup: container
    Plate: container
    Apple: food
    Banana: food
    Bread: food
    Carrot: food
    Cucumber: food
    Liquid: food
    Pepper: food
    Sausage: food
    Slice: food
    Ball: toy
