# dsag train: a CPU-sized DSAG for tests and `dsag demo`: 32 steps, a small
# latent code (32 steps x stride 4 = 128 frames, 4 s at 30 fps); the rest as the
# paper (configs/dsag_ntu_xpose.yaml).
frames: 32
stride: 4
actors: 2
latent: 64
components: 0         # one per class
epochs: 600           # the demo's budget; training leaves its static-pose plateau after epoch ~50-250, or later (docs/BENCHMARKS.md)
batch_size: 16
learning_rate: 0.015   # the paper's; at 0.003 the demo's samples stayed near-static (docs/BENCHMARKS.md)
weight_decay: 0.0
weight_kl: 0.01        # the paper's 0.1 collapses the posterior on the demo's 40 sequences (KL ~0.6 nats, samples near the class mean); docs/BENCHMARKS.md
duration_hidden: leaky # the release's ReLU left the duration decoder's two units dead or saturated: two lengths for six classes; docs/BENCHMARKS.md
lr_step: 100         # halved once, at epoch 100 (StepLR steps only below epoch 170, as the release)
lr_gamma: 0.5
restart_more: 3        # with restarts (the demo has 3): up to 3 more candidates while none has left the static-pose plateau by restart_epochs (3D term below restart_escape = 2 x holding each sequence's mean pose); docs/BENCHMARKS.md
seed: 0
