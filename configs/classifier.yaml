# dsag classifier train: the CPU-sized default (ctrgcn-lite). Every key is
# classifier/train.h's TrainOptions; configs/classifier_ctrgcn.yaml holds the
# paper's schedule for the full network; `--arch a2m-gru` trains action2motion's
# evaluator with the same schedule (docs/BENCHMARKS.md). The test
# ClassifierConfigTest.ShippedConfigsLoad keeps these files loadable.
arch: ctrgcn-lite
epochs: 100           # 6 steps per epoch on the 20 x 12 synthetic corpus's 100 training sequences
batch_size: 16
# SGD, Nesterov momentum, CTR-GCN's schedule: linear warm-up, then x lr_decay
# after each of lr_steps.
base_lr: 0.1
momentum: 0.9
nesterov: true
weight_decay: 0.0004
warmup_epochs: 5
lr_steps: [70, 90]
lr_decay: 0.1
val_fraction: 0.1    # of the training split, stratified; picks the best epoch
channels: []          # per unit; empty: the architecture's
strides: []           # temporal stride per unit; empty: the architecture's
window: 0            # 0: the architecture's (ctrgcn-lite 32 frames, ctrgcn 64, a2m-gru 60)
# Milder than CTR-GCN's 0.3 and 0.5 (configs/classifier_ctrgcn.yaml), which
# underfit small corpora (docs/BENCHMARKS.md).
rotation: 0.1         # training rotation about each axis, radians (CTR-GCN random_rot)
crop_min: 0.8         # smallest training crop ratio (CTR-GCN p_interval [crop_min, 1])
# Turn each sequence about the up axis so that actor 1 faces one way at its
# first frame (2s-AGCN's view normalisation; CTR-GCN does not): estimator
# outputs are in camera coordinates, and the same action seen by another
# camera is otherwise another motion to learn from few samples.
face_front: true
# Joints below a wrist (the fingers) relative to it, so that the input batch
# norm scales finger motion by its own spread, not by the arm's: a pinch and
# a fist differ by a few centimetres at the same arm pose.
hands_from_wrist: true
dropout: 0.0
seed: 0
