# OpenPose-contract hand keypoint network for the generator's articulated hand
# (manigraph vision train-hand). Images rendered at 368 x 276 and letterboxed to 368 x 368,
# as hand_box letterboxes a 4:3 camera image.
input_size: 368
train_samples: 2500
validation_samples: 200
train_seed: 0
validation_seed: 1000000
epochs: 10
batch_size: 16
learning_rate: 0.001
peak_weight: 20.0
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
  heads: [[heatmaps, 22]]
