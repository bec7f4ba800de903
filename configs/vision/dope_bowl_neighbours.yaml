# Continued training of models/dope-bowl-continued with neighbours: its weights, 5,000 new
# images (seeds 200,000+), the same recipe as configs/vision/dope_bowl_continued.yaml.
#   manigraph vision train-dope --config configs/vision/dope_bowl_neighbours.yaml --out models/dope-bowl-neighbours
object: bowl
width: 256
height: 192
train_samples: 5000
validation_samples: 200
train_seed: 200000
validation_seed: 1000000
epochs: 12
batch_size: 16
learning_rate: 0.0005
lr_schedule: cosine
peak_weight: 20.0
affinity_weight: 1.0
symmetric_loss: true
# Half the images have another object right next to the bowl as the camera sees it:
# in the take-down demonstrations the bowl network lost the bowl beside the apple
# (score 0.49 against 0.75-0.86 with the apple moved away; docs/results.md).
scenes:
  neighbour_fraction: 0.5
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
init_from: models/dope-bowl-continued
