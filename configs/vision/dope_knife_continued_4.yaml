# A fourth continuation for the knife (models/dope-knife-continued_3): 5,000 more new images
# (seeds 400,000+), same recipe as configs/vision/dope_knife_continued.yaml.
#   manigraph vision train-dope --config configs/vision/dope_knife_continued_4.yaml --out models/dope-knife-continued_4
object: knife
width: 256
height: 192
train_samples: 5000
validation_samples: 200
train_seed: 400000
validation_seed: 1000000
epochs: 12
batch_size: 16
learning_rate: 0.0005
lr_schedule: cosine
peak_weight: 20.0
affinity_weight: 1.0
symmetric_loss: true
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
init_from: models/dope-knife-continued_3
