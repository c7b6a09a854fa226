"""DSAG training and sampling throughput in PyTorch eager, the restated
release network (tests/model/dsag_reference.py) on random inputs, for
bench/dsag_train_vs_pytorch.sh. Prints one JSON line.

  dsag_train_pytorch.py T P Jb Jh Z C K batch threads seconds
"""
import json, os, resource, sys, time
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "model"))
import torch
import dsag_reference as ref

T, P, Jb, Jh, Z, C, K, B, threads = (int(a) for a in sys.argv[1:10])
seconds = float(sys.argv[10])
torch.set_num_threads(threads)
torch.manual_seed(0)
m = ref.Model(T, P, Jb, Jh, Z, C, K)
opt = torch.optim.Adam(m.parameters(), lr=1.5e-2, weight_decay=1e-3)
parents = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 22, 23, 20, 25, 26,
           20, 28, 29, 20, 31, 32, 20, 34, 35, 21, 37, 38, 21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50]
inp = {"body": torch.randn(B, T, P * Jb * 6), "hand": torch.randn(B, T, P * Jh * 6),
       "y": torch.nn.functional.one_hot(torch.arange(B) % C, C).float(), "rot": torch.randn(B, 6),
       "root": torch.randn(B, T, 3 * P), "seq": torch.rand(B, T, 1), "wrist": torch.randn(B, T, 6 * P)}
offsets = torch.randn(B, P, Jb + Jh, 3) * 0.1
mask = torch.ones(B, T)
leg = torch.zeros(B)
legs = [1, 2, 4, 5, 7, 8, 10, 11]

def step():
    opt.zero_grad()
    noise = torch.randn(B, Z)
    out = m(inp["body"], inp["hand"], inp["y"], inp["rot"], inp["root"], inp["seq"], inp["wrist"], noise)
    loss = ref.loss(out, inp, offsets, mask, leg, parents, Jb, legs)
    loss.backward()
    opt.step()

m.train()
step()
n, t0 = 0, time.time()
while time.time() - t0 < seconds or n < 2:
    step()
    n += 1
train_rate = n * B / (time.time() - t0)
m.eval()
d, t1 = 0, time.time()
with torch.no_grad():
    while time.time() - t1 < seconds / 3 or d < 2:
        mm, v = m.gaussian(m.z_pre.squeeze(0), 0)
        k = torch.arange(B) % K
        z = mm[k] + v[k] ** 0.5 * torch.randn(B, Z)
        out = m.decode_all(z, inp["y"], inp["rot"])
        ref.fk(torch.cat((out["body"], out["hand"]), 3), offsets, parents)
        d += 1
gen_rate = d * B / (time.time() - t1)
print(json.dumps({"impl": "pytorch", "batch": B, "threads": threads,
                  "parameters": sum(p.numel() for p in m.parameters()),
                  "train_samples_per_s": round(train_rate, 3), "generate_sequences_per_s": round(gen_rate, 3),
                  "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}))
