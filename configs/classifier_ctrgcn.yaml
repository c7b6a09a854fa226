# dsag classifier train --config configs/classifier_ctrgcn.yaml: the full
# CTR-GCN with the schedule of the paper and of Uason-Chen/CTR-GCN's NTU
# configs (65 epochs, batch 64, lr 0.1, warm-up 5, x0.1 at 35 and 55). It is
# GPU-class: about one sequence per second per core at 52 joints on a CPU.
arch: ctrgcn
epochs: 65
batch_size: 64
base_lr: 0.1
momentum: 0.9
nesterov: true
weight_decay: 0.0004
warmup_epochs: 5
lr_steps: [35, 55]
lr_decay: 0.1
val_fraction: 0.1
channels: []          # per unit; empty: the architecture's
strides: []           # temporal stride per unit; empty: the architecture's
window: 64
rotation: 0.3         # training rotation about each axis, radians (CTR-GCN random_rot)
crop_min: 0.5         # smallest training crop ratio (CTR-GCN p_interval [0.5, 1])
face_front: false     # CTR-GCN's input: no view normalisation (configs/classifier.yaml)
hands_from_wrist: false  # every joint relative to the centre joint, as CTR-GCN
dropout: 0.0
seed: 0
