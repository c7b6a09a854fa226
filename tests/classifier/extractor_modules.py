"""TorchScript modules for tests/classifier/extractor_test.cc, written with
Debian's python3-torch as a user brings another paper's evaluator: a GRU over
flattened joints (action2motion's layout, "ntc") and a small network over
CTR-GCN's (N, 3, T, V, M) ("nctvm"), plus modules that break the contract.
Also writes the joints they are run on and what PyTorch computes for them.

    extractor_modules.py OUT_DIR
"""
import json
import sys

import numpy as np
import torch

out = sys.argv[1]
torch.manual_seed(0)
rng = np.random.default_rng(0)
N, T, J = 5, 60, 24
joints = (rng.standard_normal((N, T, J, 3)) * 0.3).astype(np.float32)
labels = np.array([0, 1, 2, 0, 1], dtype=np.int64)
np.savez(f"{out}/set.npz", joints=joints, labels=labels)
classes = ["warm_up", "walk", "run"]


class Gru(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.gru = torch.nn.GRU(J * 3, 16, 2, batch_first=True)
        self.fc = torch.nn.Linear(16, 30)
        self.out = torch.nn.Linear(30, 3)

    def forward(self, x):
        h, _ = self.gru(x)
        f = torch.tanh(self.fc(h[:, -1]))
        return self.out(f), f


class Graph(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.conv = torch.nn.Conv2d(3, 8, 1)
        self.fc = torch.nn.Linear(8, 3)

    def forward(self, x):  # (N, 3, T, V, M)
        n, c, t, v, m = x.shape
        y = x.permute(0, 4, 1, 2, 3).reshape(n * m, c, t, v)
        f = torch.relu(self.conv(y)).mean(dim=(2, 3)).reshape(n, m, -1).mean(1)
        return self.fc(f), f


class One(torch.nn.Module):
    def forward(self, x):
        return x.mean(1)


class Wide(torch.nn.Module):
    def forward(self, x):
        f = x.mean(1)
        return f[:, :7], f


class Nan(torch.nn.Module):
    def forward(self, x):
        f = x.mean(1) * float("nan")
        return f[:, :3], f


def save(name, module, example, sidecar):
    module.eval()
    torch.jit.trace(module, example).save(f"{out}/{name}.pt")
    with open(f"{out}/{name}.json", "w") as f:
        json.dump(sidecar, f)


ntc = {"format": "dsag-extractor", "topology": "smpl24", "classes": classes,
       "input": {"layout": "ntc", "frames": T, "persons": 1, "center_joint": None, "crop": 1.0}}
flat = torch.from_numpy(joints.reshape(N, T, J * 3))
gru = Gru().eval()
save("gru", gru, flat[:2], dict(ntc, features=30))
with torch.no_grad():
    logits, feats = gru(flat)
np.savez(f"{out}/gru_expected.npz", logits=logits.numpy(), features=feats.numpy())

nctvm = {"format": "dsag-extractor", "topology": "smpl24", "classes": classes,
         "input": {"layout": "nctvm", "frames": T, "persons": 2, "center_joint": "pelvis", "crop": 1.0}}
centred = joints - joints[:, :1, :1, :]  # actor 1's pelvis at the first frame
x = np.zeros((N, 3, T, J, 2), dtype=np.float32)
x[..., 0] = centred.transpose(0, 3, 1, 2)  # one actor: the second slot stays zero
graph = Graph().eval()
save("graph", graph, torch.from_numpy(x[:2]), nctvm)
with torch.no_grad():
    logits, feats = graph(torch.from_numpy(x))
np.savez(f"{out}/graph_expected.npz", logits=logits.numpy(), features=feats.numpy())

save("one", One(), flat[:2], ntc)
save("wide", Wide(), flat[:2], ntc)
save("nan", Nan(), flat[:2], ntc)
