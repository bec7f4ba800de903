# Continued training of models/dope-bread (configs/vision/dope_bread.yaml, whose validation loss
# was still falling at its last epoch): its weights, 5,000 new images (seeds 100,000+), half
# the learning rate decayed by cosine. Same validation seeds; held-out evaluation 5,000,000+.
#   manigraph vision train-dope --config configs/vision/dope_bread_continued.yaml --out models/dope-bread-continued
object: bread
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
init_from: models/dope-bread
