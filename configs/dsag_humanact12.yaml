# dsag train: DSAG for HumanAct12-style data (smpl24: a body-only skeleton,
# so the network has one stream; one actor; the trajectory kept). Keys not
# listed take model/dsag_config.h's defaults (the paper's).
frames: 64
stride: 1             # HumanAct12 sequences are short (tens of frames at 12-20 fps)
actors: 1
latent: 768
components: 0         # one per class
epochs: 400
batch_size: 100
learning_rate: 0.015
weight_decay: 0.001
