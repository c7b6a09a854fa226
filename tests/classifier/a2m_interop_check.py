"""The Python side of the a2m-gru interop test: dsag's weights into the
restated MotionDiscriminator (load_state_dict strict) with dsag's initial
hidden state, and a fresh PyTorch model saved as action2motion's checkpoints
hold it ({"model": state_dict}) for dsag to load.

usage: a2m_interop_check.py DIR NUM_CLASS INPUT_SIZE
DIR holds clf.pt, x.npy (N, 3, T, V, 1), h0.npy (layers, N, hidden),
logits_cpp.npy and features_cpp.npy; writes py_ckpt.pt, logits_py.npy and
features_py.npy (the latter two with a zero initial state).
"""
import sys

import numpy as np
import torch

sys.path.insert(0, __file__.rsplit('/', 1)[0])
import a2m_reference as R

d, num_class, input_size = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
x = torch.from_numpy(np.load(d + '/x.npy'))
motion = x[..., 0].permute(0, 3, 1, 2).contiguous()  # (N, V, 3, T), ACTOR's layout
h0 = torch.from_numpy(np.load(d + '/h0.npy'))

model = R.MotionDiscriminator(input_size, output_size=num_class)
model.load_state_dict(torch.load(d + '/clf.pt'), strict=True)
model.eval()
with torch.no_grad():
    logits = model(motion, h0).numpy()
    feats = model.features(motion, h0).numpy()
for name, got, want in (('logits', logits, np.load(d + '/logits_cpp.npy')),
                        ('features', feats, np.load(d + '/features_cpp.npy'))):
    err = np.abs(got - want).max() / (1 + np.abs(want).max())
    print('dsag -> pytorch %s: max relative difference %.3g' % (name, err))
    if not err <= 1e-4:
        sys.exit(1)

torch.manual_seed(9)
other = R.MotionDiscriminator(input_size, output_size=num_class)
other.eval()
torch.save({'model': other.state_dict(), 'epoch': 100}, d + '/py_ckpt.pt')
zeros = torch.zeros(2, x.shape[0], 128)
with torch.no_grad():
    np.save(d + '/logits_py.npy', other(motion, zeros).numpy())
    np.save(d + '/features_py.npy', other.features(motion, zeros).numpy())
print('ok')
