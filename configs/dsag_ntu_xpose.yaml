# dsag train: the paper's DSAG settings for NTU-X (NTU RGB+D 120 through
# ExPose, 52 joints, two actors). Every key is model/dsag_config.h's
# DsagConfig; docs/MODEL.md explains each. With 120 classes the network is
# the release's Model(120, 768): 3,559,505 parameters.
frames: 64            # T (256 raw frames subsampled x4)
stride: 4
actors: 2             # one-actor sequences are duplicated into slot 2
latent: 768
components: 120       # the release's K (0: one per class)
heads: 3
hand_stream: true
attention: true
wrist_encoder: true
trajectory: true
prior: mixture
duration: cumulative  # paper; the release: sigmoid
component_choice: class   # paper; the release: uniform
duration_threshold: 0.975
duration_hidden: relu    # the release; leaky in configs/dsag_tiny.yaml (docs/MODEL.md)
weight_pose: 10
weight_6d: 10
weight_leg: 10
weight_kl: 0.1
weight_root: 1
weight_length: 2
loss_3d: true
loss_rotation: true
loss_trajectory: true
loss_length: true
leg_classes: [24, 26, 88, 89, 91]   # the release's leg_cls, as NTU source ids
epochs: 400
batch_size: 100
learning_rate: 0.015
weight_decay: 0.001
lr_step: 20
lr_gamma: 0.5
lr_step_until: 170
seed: 0
