"""The Python side of ClassifierInteropTest: dsag's weights into the
PyTorch restatement of CTR-GCN (load_state_dict strict), and PyTorch's own
torch.save(model.state_dict()) for dsag to load.

usage: interop_check.py DIR ARCH NUM_CLASS PARENTS(comma-separated)
DIR holds clf.pt (dsag's), x.npy (input) and logits_cpp.npy (dsag's logits);
writes py_state.pt and logits_py.npy.
"""
import sys

import numpy as np
import torch

sys.path.insert(0, __file__.rsplit('/', 1)[0])
import ctrgcn_reference as R

d, arch, num_class, parents = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
parents = [int(p) for p in parents.split(',')]
shape = R.CTRGCN if arch == 'ctrgcn' else R.CTRGCN_LITE
x = torch.from_numpy(np.load(d + '/x.npy'))

model = R.Model(num_class, parents, **shape)
state = torch.load(d + '/clf.pt')
model.load_state_dict(state, strict=True)
model.eval()
with torch.no_grad():
    logits = model(x).numpy()
ref = np.load(d + '/logits_cpp.npy')
err = np.abs(logits - ref).max() / (1 + np.abs(ref).max())
print('dsag -> pytorch: max relative difference %.3g' % err)
if not err <= 1e-4:
    sys.exit(1)

torch.manual_seed(5)
other = R.Model(num_class, parents, **shape)
with torch.no_grad():
    for name, t in other.state_dict().items():
        if name.endswith('running_mean'):
            t.uniform_(-0.2, 0.2)
        elif name.endswith('running_var'):
            t.uniform_(0.5, 2.0)
        elif name.endswith('alpha'):
            t.fill_(0.3)
        elif name.endswith('gcn1.bn.weight'):
            t.uniform_(0.05, 0.15)
        elif name.endswith('num_batches_tracked'):
            t.fill_(17)
other.eval()
torch.save(other.state_dict(), d + '/py_state.pt')  # an OrderedDict, as users save it
with torch.no_grad():
    np.save(d + '/logits_py.npy', other(x).numpy())
print('ok')
