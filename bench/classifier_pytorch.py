"""PyTorch eager side of bench/classifier_vs_pytorch.sh: the restated
reference CTR-GCN (tests/classifier/ctrgcn_reference.py) or action2motion's
GRU (tests/classifier/a2m_reference.py), same shapes, threads and batch as
bench/classifier_bench.cc; prints one JSON line.

usage: classifier_pytorch.py ARCH TOPOLOGY BATCH THREADS SECONDS [train]
"""
import json
import os
import sys
import time

import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'tests', 'classifier'))
import a2m_reference as A  # noqa: E402
import ctrgcn_reference as R  # noqa: E402

PARENTS = {
    'smplh52': [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
                20, 22, 23, 20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35,
                21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50],
    'ntu25': [-1, 0, 20, 2, 20, 4, 5, 6, 20, 8, 9, 10, 0, 12, 13, 14, 0, 16, 17, 18, 1, 7, 7, 11, 11],
}
arch, topo, batch, threads, seconds = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
train = len(sys.argv) > 6 and sys.argv[6] == 'train'
torch.set_num_threads(threads)
torch.manual_seed(0)
parents = PARENTS[topo]
if arch == 'a2m-gru':
    model = A.MotionDiscriminator(3 * len(parents), output_size=120)
    x = torch.randn(batch, len(parents), 3, 60)  # one actor, 60 frames, its (bs, J, 3, T) layout
else:
    shape, window = (R.CTRGCN, 64) if arch == 'ctrgcn' else (R.CTRGCN_LITE, 32)
    model = R.Model(120, parents, **shape)
    x = torch.randn(batch, 3, window, len(parents), 2)
y = torch.randint(0, 120, (batch,))
opt = torch.optim.SGD(model.parameters(), lr=0.01, momentum=0.9, nesterov=True)


phase = [0.0, 0.0, 0.0]  # forward, backward, optimiser step (train)


def step():
    if train:
        model.train()
        t0 = time.perf_counter()
        opt.zero_grad()
        loss = torch.nn.functional.cross_entropy(model(x), y)
        t1 = time.perf_counter()
        loss.backward()
        t2 = time.perf_counter()
        opt.step()
        t3 = time.perf_counter()
        phase[0] += t1 - t0
        phase[1] += t2 - t1
        phase[2] += t3 - t2
    else:
        model.eval()
        with torch.inference_mode():
            model.features(x)


step()
phase = [0.0, 0.0, 0.0]
n, t0 = 0, time.time()
while time.time() - t0 < seconds:
    step()
    n += batch
result = {'impl': 'pytorch', 'arch': arch, 'topology': topo, 'mode': 'train' if train else 'features',
          'batch': batch, 'threads': threads, 'sequences_per_s': round(n / (time.time() - t0), 2),
          'malloc_tuned': 'MALLOC_MMAP_THRESHOLD_' in os.environ}
if train:
    steps = n / batch
    result.update({'ms_' + k: round(1e3 * v / steps, 2) for k, v in zip(('forward', 'backward', 'step'), phase)})
print(json.dumps(result))
