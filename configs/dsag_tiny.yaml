# dsag train: a CPU-sized DSAG for tests and `dsag demo`: 32 steps, a small
# latent code; the rest as the paper (configs/dsag_ntu_xpose.yaml).
frames: 32
stride: 2
actors: 2
latent: 64
components: 0         # one per class
epochs: 30
batch_size: 16
learning_rate: 0.003
weight_decay: 0.0
lr_step: 20
lr_gamma: 0.5
seed: 0
