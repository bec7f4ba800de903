# Continued training of models/dope-apple (configs/vision/dope_apple.yaml) on demonstration
# frames and beside neighbours: its weights, 5,000 new images (seeds 100,000+), the recipe of
# the continued networks (configs/vision/dope_bowl_continued.yaml).
#   manigraph vision train-dope --config configs/vision/dope_apple_demo_scenes.yaml --out models/dope-apple-demo-scenes
object: apple
width: 256
height: 192
train_samples: 5000
validation_samples: 200
train_seed: 100000
validation_seed: 1000000
epochs: 12
batch_size: 16
learning_rate: 0.0005
lr_schedule: cosine
peak_weight: 20.0
affinity_weight: 1.0
symmetric_loss: true
# 40 % of the images are frames of scripted demonstrations holding an apple (demonstration
# seeds 50,000,000+, never scored), 30 % of the rest have a neighbour beside it: in the
# take-down demonstrations the apple network missed the apple half hidden behind the cup on
# the box (score 0.00-0.26 against 0.69-0.92 with the other objects moved away; docs/results.md).
scenes:
  neighbour_fraction: 0.3
  demo_scene_fraction: 0.4
seed: 0
network:
  backbone:
    - {channels: 24, kernel: 3, stride: 2, dilation: 1}
    - {channels: 32, kernel: 3, stride: 2, dilation: 1}
    - {channels: 64, kernel: 3, stride: 2, dilation: 1}
    - {channels: 64, kernel: 3, stride: 1, dilation: 1}
    - {channels: 64, kernel: 3, stride: 1, dilation: 2}
    - {channels: 64, kernel: 3, stride: 1, dilation: 4}
    - {channels: 64, kernel: 3, stride: 1, dilation: 1}
  heads: [[belief, 9], [affinity, 16]]
init_from: models/dope-apple
