# DOPE-contract network for the generator's cleaver (manigraph vision train-dope).
object: cleaver
width: 256
height: 192
train_samples: 5000
validation_samples: 200
train_seed: 0
validation_seed: 1000000
epochs: 16
batch_size: 16
learning_rate: 0.001
peak_weight: 20.0
affinity_weight: 1.0
# Best of the equivalent corner labellings (symmetry about the vertical axis; docs/results.md).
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
