# dsag train: DSAG for UESTC-style data (smpl24, one actor, actions done in
# place: no trajectory branch). Keys not listed take model/dsag_config.h's
# defaults (the paper's).
frames: 64
stride: 2
actors: 1
latent: 768
components: 0
trajectory: false
epochs: 400
batch_size: 100
learning_rate: 0.015
weight_decay: 0.001
