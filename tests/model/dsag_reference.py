"""The DSAG network of skelemoa/dsag model.py (Model, BasicBlock,
BasicBlockTranspose, Self_Attn_Seq) restated in PyTorch for dsag's parity
tests, with every dimension written from (T, P, Jb, Jh, Z, C, K) as
model/dsag_config.cc derives them: at T=64, P=2, Jb=22, Jh=30, Z=768,
C=K=120 it has the release's 835 state_dict entries, names and shapes and
its 3,559,505 parameters. The loss is dsag's (model/dsag_net.h ComputeLoss:
the release's terms, the trajectory masked by the sequence's steps).

  dsag_reference.py make DIR T P Jb Jh Z C K   weights, inputs and outputs
  dsag_reference.py check DIR                  DIR/state_cpp.pt equals DIR/state.pt
  dsag_reference.py count T P Jb Jh Z C K      prints the parameter count
"""
import json
import math
import sys

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F


def swish(x):
    return x * torch.sigmoid(x)


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, k=1, transpose=False):
        super().__init__()
        conv = nn.ConvTranspose2d if transpose else nn.Conv2d
        self.transpose = transpose
        self.conv1 = conv(cin, cout, kernel_size=k)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = conv(cout, cout, kernel_size=1)
        self.bn2 = nn.BatchNorm2d(cout)
        self.shortcut = nn.Sequential()
        self.shortcut.add_module("conv", conv(cin, cout, kernel_size=k))
        self.shortcut.add_module("bn", nn.BatchNorm2d(cout))

    def forward(self, x):
        if self.transpose:
            y = swish(self.bn1(self.conv1(x)))
            y = swish(self.bn2(self.conv2(y)))
        else:  # the release's BasicBlock never calls bn1, bn2
            y = swish(self.conv1(x))
            y = swish(self.conv2(y))
        return swish(y + self.shortcut(x))


class Attention(nn.Module):
    def __init__(self, dim, heads=3):
        super().__init__()
        self.h = heads
        self.d = dim // heads
        self.w_q = nn.Linear(dim, heads * self.d)
        self.w_k = nn.Linear(dim, heads * self.d)
        self.w_v = nn.Linear(dim, heads * self.d)
        self.softmax = nn.Softmax(dim=2)
        self.linear2 = nn.Linear(heads * self.d, dim)
        self.layer_norm = nn.LayerNorm(dim)
        self.gamma = nn.Parameter(torch.zeros(1))

    def forward(self, x):
        bs, n, _ = x.shape
        H, d = self.h, self.d
        def split(t):
            return t.view(bs, n, H, d).permute(2, 0, 1, 3).contiguous().view(-1, n, d)
        q, k, v = split(self.w_q(x)), split(self.w_k(x)), split(self.w_v(x))
        mask = torch.triu(torch.ones((n, n), dtype=torch.uint8), diagonal=1).gt(0)
        attn = torch.bmm(q, k.transpose(1, 2)) / np.power(d, 0.5)
        attn = self.softmax(attn.masked_fill(mask.unsqueeze(0), -np.inf))
        out = torch.bmm(attn, v).view(H, bs, n, d).permute(1, 2, 0, 3).contiguous().view(bs, n, -1)
        return self.gamma * self.linear2(out) + x


class Model(nn.Module):
    def __init__(self, T, P, Jb, Jh, Z, C, K):
        super().__init__()
        d = T // 16
        Rb, Rh = P * Jb, P * Jh
        self.T, self.P, self.Jb, self.Jh, self.Rb, self.Rh = T, P, Jb, Jh, Rb, Rh
        self.Eb, self.Eh = d * (Rb - 4) * 2, d * (Rh - 4) * 2
        B = BasicBlock
        self.encoder1 = B(1, 1, 3)
        self.encoder2 = B(1, 1, 3)
        self.encoder1_hand = B(1, 1, 3)
        self.encoder2_hand = B(1, 1, 3)
        self.encoder_attn0 = Attention(144)
        self.encoder_attn1 = Attention((Rb - 2) * 4)
        self.encoder_attn2 = Attention((Rb - 4) * 2)
        self.encoder_attn1_hand = Attention((Rh - 2) * 4)
        self.encoder_attn2_hand = Attention((Rh - 4) * 2)
        self.encode_t = B(T - 2, T // 2)
        self.encode_t0 = B(T // 2, T // 4)
        self.encode_t1 = B(T // 4 - 2, T // 8)
        self.encode_t2 = B(T // 8, T // 16)
        self.encode_s1 = B(Rb - 2, Rb - 2, (3, 1))
        self.encode_s2 = B(Rb - 4, Rb - 4, (3, 1))
        self.encode_t1_hand = B(T - 2, T // 2)
        self.encode_t2_hand = B(T // 2, T // 4)
        self.encode_t1_hand1 = B(T // 4 - 2, T // 8)
        self.encode_t2_hand1 = B(T // 8, T // 16)
        self.encode_hand_s1 = B(Rh - 2, Rh - 2, (3, 1))
        self.encode_hand_s2 = B(Rh - 4, Rh - 4, (3, 1))
        self.conv1 = B(1, 1)
        self.conv2 = B(1, 1)
        self.conv3 = B(1, 1)
        self.conv4 = B(1, 1)
        self.decode_t = B(d, T // 8)
        self.decode_t1 = B(T // 8, T // 4 - 2)
        self.decode_t2 = B(T // 4, T // 2)
        self.decode_t3 = B(T // 2, T - 2)
        self.decode_t_hand = B(d, T // 8)
        self.decode_t1_hand = B(T // 8, T // 4 - 2)
        self.decode_t_hand1 = B(T // 4, T // 2)
        self.decode_t1_hand1 = B(T // 2, T - 2)
        self.decoder_attn1 = Attention((Rb - 4) * 2)
        self.decoder_attn2 = Attention((Rb - 2) * 4)
        self.decoder_attn1_hand = Attention((Rh - 4) * 2)
        self.decoder_attn2_hand = Attention((Rh - 2) * 4)
        self.decoder = nn.Linear((Rb - 4) * 2, (Rb - 2) * 4)
        self.decoder1 = nn.Linear((Rb - 2) * 4, Rb * 6)
        self.decoder_hand = nn.Linear((Rh - 4) * 2, (Rh - 2) * 4)
        self.decoder_hand1 = nn.Linear((Rh - 2) * 4, Rh * 6)
        self.decode_s1 = B(Rb - 4, Rb - 4, (3, 1), True)
        self.decode_s2 = B(Rb - 2, Rb - 2, (3, 1), True)
        self.decode_s1_hand = B(Rh - 4, Rh - 4, (3, 1), True)
        self.decode_s2_hand = B(Rh - 2, Rh - 2, (3, 1), True)
        self.root1 = nn.Conv1d(d, 2 * d, 1)
        self.root2 = nn.Conv1d(2 * d, 4 * d, 1)
        self.root3 = nn.Conv1d(4 * d, 8 * d, 1)
        self.root4 = nn.Conv1d(8 * d, 16 * d, 1)
        self.root5 = nn.Linear(self.Eb // d, 3 * P)
        self.r_encoder0 = nn.Conv1d(T, T // 2, 1)
        self.r_encoder1 = nn.Conv1d(T // 2, T // 4, 1)
        self.r_encoder2 = nn.Conv1d(T // 4, T // 8, 1)
        self.r_encoder3 = nn.Conv1d(T // 8, T // 16, 1)
        self.r_encoder4 = nn.Linear(d * 3 * P, 20)
        self.seq_encoder0 = nn.Conv1d(T, T // 2, 1)
        self.seq_encoder1 = nn.Conv1d(T // 2, T // 4, 1)
        self.seq_encoder2 = nn.Conv1d(T // 4, T // 8, 1)
        self.seq_encoder3 = nn.Conv1d(T // 8, T // 16, 1)
        self.seq_encoder4 = nn.Linear(d, 4)
        self.seq_decoder1 = nn.Linear(self.Eb + self.Eh, d)
        self.seq_decoder2 = nn.Conv1d(d, 2 * d, 1)
        self.seq_decoder3 = nn.Conv1d(2 * d, 4 * d, 1)
        self.seq_decoder4 = nn.Conv1d(4 * d, 8 * d, 1)
        self.seq_decoder5 = nn.Conv1d(8 * d, 16 * d, 1)
        self.wrist_encoder0 = nn.Conv1d(T, T // 2, 1)
        self.wrist_encoder1 = nn.Conv1d(T // 2, T // 4, 1)
        self.wrist_encoder2 = nn.Conv1d(T // 4, T // 8, 1)
        self.wrist_encoder3 = nn.Conv1d(T // 8, T // 16, 1)
        self.wrist_encoder4 = nn.Linear(d * 6 * P, 10)
        E = self.Eb + self.Eh
        self.hidden2latent = nn.Linear(E + 20 + 10 + C + 6 + 4, 2 * Z)
        self.latent2hidden = nn.Linear(Z + C + 6, E)
        self.K = K
        self.z_pre = nn.Parameter(torch.randn(1, 2 * K, Z) / np.sqrt(K * Z))
        self.pi = nn.Parameter(torch.ones(K) / K, requires_grad=False)

    def encode(self, x, R, enc1, s1, ta, tb, attn1, enc2, s2, tc, td, attn2):
        N, T = x.shape[0], self.T
        x = enc1(x.reshape(N * T, 1, R, 6))
        x = s1(x.reshape(N, T, R - 2, 4).transpose(2, 1)).transpose(2, 1)
        x = tb(ta(x))
        x = attn1(x.reshape(N, T // 4, -1))
        x = enc2(x.reshape(N * T // 4, 1, R - 2, 4))
        x = s2(x.reshape(N, T // 4, R - 4, 2).transpose(2, 1)).transpose(2, 1)
        x = td(tc(x))
        return attn2(x.reshape(N, T // 16, -1)).reshape(N, -1)

    def decode(self, z, R, a1, ta, tb, s1, c1, l1, a2, tc, td, s2, c2, l2):
        N, T = z.shape[0], self.T
        x = a1(z.reshape(N, T // 16, -1))
        x = tb(ta(x.reshape(N, T // 16, R - 4, 2)))
        x = s1(x.transpose(2, 1)).transpose(2, 1)
        x = c1(x.reshape(N * T // 4, 1, R - 4, 2)).reshape(N, T // 4, -1)
        x = a2(l1(x))
        x = td(tc(x.reshape(N, T // 4, R - 2, 4)))
        x = s2(x.transpose(2, 1)).transpose(2, 1)
        x = c2(x.reshape(N * T, 1, R - 2, 4)).reshape(N, T, -1)
        return l2(x)

    @staticmethod
    def gaussian(h, dim):
        m, h = torch.split(h, h.size(dim) // 2, dim=dim)
        return m, F.softplus(h) + 1e-8

    @staticmethod
    def log_normal(x, m, v):
        const = -0.5 * x.size(-1) * math.log(2 * math.pi)
        return const - 0.5 * torch.sum(torch.log(v), -1) - 0.5 * torch.sum((x - m) ** 2 / v, -1)

    def forward(self, body, hand, y, rot, root, seq, wrist, noise, cumulative=True):
        N = body.shape[0]
        z = self.encode(body, self.Rb, self.encoder1, self.encode_s1, self.encode_t, self.encode_t0,
                        self.encoder_attn1, self.encoder2, self.encode_s2, self.encode_t1,
                        self.encode_t2, self.encoder_attn2)
        zh = self.encode(hand, self.Rh, self.encoder1_hand, self.encode_hand_s1, self.encode_t1_hand,
                         self.encode_t2_hand, self.encoder_attn1_hand, self.encoder2_hand,
                         self.encode_hand_s2, self.encode_t1_hand1, self.encode_t2_hand1,
                         self.encoder_attn2_hand)
        r = root
        for c in (self.r_encoder0, self.r_encoder1, self.r_encoder2, self.r_encoder3):
            r = swish(c(r))
        r = self.r_encoder4(r.reshape(N, -1))
        w = wrist
        for c in (self.wrist_encoder0, self.wrist_encoder1, self.wrist_encoder2, self.wrist_encoder3):
            w = swish(c(w))
        w = self.wrist_encoder4(w.reshape(N, -1))
        s = seq
        for c in (self.seq_encoder0, self.seq_encoder1, self.seq_encoder2, self.seq_encoder3):
            s = F.relu(c(s))
        s = F.relu(self.seq_encoder4(s.reshape(N, -1)))
        h = self.hidden2latent(torch.cat((z, zh, r, w, s, rot, y), 1))
        mean, var = self.gaussian(h, 1)
        zz = mean + var ** 0.5 * noise
        m, v = self.gaussian(self.z_pre, 1)
        lp = self.log_normal(zz.unsqueeze(1), m, v)
        mx = torch.max(lp, 1)[0]
        log_p = mx + (lp - mx.unsqueeze(1)).exp().sum(1).log() - np.log(lp.size(1))
        kl = torch.mean(self.log_normal(zz, mean, var) - log_p)
        out = self.decode_all(zz, y, rot, cumulative)
        out["kl"] = kl
        out["mean"] = mean
        out["var"] = var
        return out

    def decode_all(self, z, y, rot, cumulative=True):
        N, T, P = z.shape[0], self.T, self.P
        h = self.latent2hidden(torch.cat((z, rot, y), 1))
        q = F.relu(self.seq_decoder1(h)).unsqueeze(-1)
        for c in (self.seq_decoder2, self.seq_decoder3, self.seq_decoder4):
            q = F.relu(c(q))
        q = self.seq_decoder5(q)
        if cumulative:
            q = torch.sigmoid(torch.cat((q[:, :1], F.softplus(q[:, 1:])), 1).cumsum(1))
        else:
            q = torch.sigmoid(q)
        zb, zh = h[:, :self.Eb], h[:, self.Eb:]
        r = zb.reshape(N, T // 16, -1)
        for c in (self.root1, self.root2, self.root3, self.root4):
            r = swish(c(r))
        r = self.root5(r)
        b = self.decode(zb, self.Rb, self.decoder_attn1, self.decode_t, self.decode_t1, self.decode_s1,
                        self.conv1, self.decoder, self.decoder_attn2, self.decode_t2, self.decode_t3,
                        self.decode_s2, self.conv2, self.decoder1)
        hd = self.decode(zh, self.Rh, self.decoder_attn1_hand, self.decode_t_hand, self.decode_t1_hand,
                         self.decode_s1_hand, self.conv3, self.decoder_hand, self.decoder_attn2_hand,
                         self.decode_t_hand1, self.decode_t1_hand1, self.decode_s2_hand, self.conv4,
                         self.decoder_hand1)
        return {"body": b.reshape(N, T, P, self.Jb, 6), "hand": hd.reshape(N, T, P, self.Jh, 6),
                "root": r, "duration": q}


def rot6d_to_rotmat(x):  # the release's rotation.py
    x = x.reshape(-1, 3, 2)
    b1 = F.normalize(x[:, :, 0], dim=1, eps=1e-6)
    b2 = F.normalize(x[:, :, 1] - torch.sum(b1 * x[:, :, 1], dim=1, keepdim=True) * b1, dim=-1, eps=1e-6)
    return torch.stack([b1, b2, torch.cross(b1, b2, dim=1)], dim=-1)


def fk(rot6d, offsets, parents):
    """(B,T,P,J,6), (B,P,J,3) -> (B,T,P,J,3): batch_rigid_transform with rest offsets."""
    B, T, P, J, _ = rot6d.shape
    R = rot6d_to_rotmat(rot6d).reshape(B * T * P, J, 3, 3)
    off = offsets.unsqueeze(1).expand(B, T, P, J, 3).reshape(B * T * P, J, 3)
    G, pos = [R[:, 0]], [off[:, 0]]
    for j in range(1, J):
        p = parents[j]
        G.append(G[p] @ R[:, j])
        pos.append(pos[p] + (G[p] @ off[:, j].unsqueeze(-1)).squeeze(-1))
    return torch.stack(pos, 1).reshape(B, T, P, J, 3)


def loss(out, inp, offsets, mask, leg, parents, Jb, legs):
    B, T = mask.shape
    def masked(a, b):
        d = (a - b).abs().reshape(B, T, -1)
        m = mask.unsqueeze(-1).expand_as(d)
        return (d * m).sum() / (m.sum() + 1e-7)
    body_true = inp["body"].reshape(out["body"].shape)
    hand_true = inp["hand"].reshape(out["hand"].shape)
    pred = fk(torch.cat((out["body"], out["hand"]), 3), offsets, parents)
    true = fk(torch.cat((body_true, hand_true), 3), offsets, parents)
    l3d = masked(pred[:, :, :, :Jb], true[:, :, :, :Jb])
    l3h = masked(pred[:, :, :, Jb:], true[:, :, :, Jb:])
    l6d = masked(out["body"], body_true)
    d = (out["body"][:, :, :, legs] - body_true[:, :, :, legs]).abs().reshape(B, T, -1)
    m = mask.unsqueeze(-1).expand_as(d)
    lleg = ((d * m).sum((1, 2)) / (m.sum((1, 2)) + 1e-7) * leg).mean()
    l6h = masked(out["hand"], hand_true)
    lroot = masked(out["root"], inp["root"])
    llen = (out["duration"] - inp["seq"]).abs().mean()
    return 10 * (l3d + 10 * l6d + 10 * lleg + l3h + l6h) + 0.1 * out["kl"] + lroot + 2 * llen


def perturb(model, g):
    with torch.no_grad():
        for name, t in model.state_dict().items():
            if name.endswith("gamma"):
                t.copy_(torch.rand(t.shape, generator=g) * 0.8 + 0.2)
            elif name.endswith("running_mean"):
                t.copy_(torch.randn(t.shape, generator=g) * 0.1)
            elif name.endswith("running_var"):
                t.copy_(torch.rand(t.shape, generator=g) + 0.5)
            elif name.endswith("bn1.weight") or name.endswith("bn2.weight") or name.endswith("bn.weight"):
                t.copy_(torch.rand(t.shape, generator=g) + 0.5)


def main():
    mode, d = sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else ""
    if mode == "count":
        dims = [int(a) for a in sys.argv[2:9]]
        m = Model(*dims)
        print(json.dumps({"parameters": sum(p.numel() for p in m.parameters()),
                          "state_dict": len(m.state_dict())}))
        return
    if mode == "check":
        a = torch.load(d + "/state.pt")
        b = torch.load(d + "/state_cpp.pt")
        assert list(a.keys()) == list(b.keys()), "names or order differ"
        dims = json.load(open(d + "/dims.json"))
        m = Model(*dims)
        m.load_state_dict(b, strict=True)
        for k in a:
            assert a[k].shape == b[k].shape and torch.equal(a[k], b[k]), k
        print("ok")
        return
    dims = [int(a) for a in sys.argv[3:10]]
    T, P, Jb, Jh, Z, C, K = dims
    torch.manual_seed(3)
    g = torch.Generator().manual_seed(5)
    m = Model(*dims)
    perturb(m, g)
    torch.save(m.state_dict(), d + "/state.pt")
    json.dump(dims, open(d + "/dims.json", "w"))
    N = 3
    inp = {
        "body": torch.randn(N, T, P * Jb * 6, generator=g),
        "hand": torch.randn(N, T, P * Jh * 6, generator=g),
        "y": F.one_hot(torch.tensor([0, C - 1, C // 2]), C).float(),
        "rot": torch.randn(N, 6, generator=g),
        "root": torch.randn(N, T, 3 * P, generator=g) * 0.3,
        "seq": torch.rand(N, T, 1, generator=g),
        "wrist": torch.randn(N, T, 6 * P, generator=g) * 0.3,
        "noise": torch.randn(N, Z, generator=g),
        "offsets": torch.randn(N, P, Jb + Jh, 3, generator=g) * 0.1,
    }
    lengths = [T, T // 2, 5]
    mask = torch.zeros(N, T)
    for i, L in enumerate(lengths):
        mask[i, :L] = 1
    leg = torch.tensor([1.0, 0.0, 1.0])
    for k, v in inp.items():
        np.save(d + "/in_" + k + ".npy", v.numpy())
    np.save(d + "/in_mask.npy", mask.numpy())
    np.save(d + "/in_leg.npy", leg.numpy())
    parents = json.load(open(d + "/parents.json"))
    legs = [1, 2, 4, 5, 7, 8, 10, 11]
    args = (inp["body"], inp["hand"], inp["y"], inp["rot"], inp["root"], inp["seq"], inp["wrist"], inp["noise"])
    m.eval()
    with torch.no_grad():
        out = m(*args)
    for k in ("body", "hand", "root", "duration", "kl", "mean", "var"):
        np.save(d + "/eval_" + k + ".npy", out[k].numpy())
    m.train()
    out = m(*args)
    total = loss(out, inp, inp["offsets"], mask, leg, parents, Jb, legs)
    for k in ("body", "hand", "root", "duration", "kl"):
        np.save(d + "/train_" + k + ".npy", out[k].detach().numpy())
    np.save(d + "/train_loss.npy", total.detach().numpy().reshape(1))
    print(json.dumps({"parameters": sum(p.numel() for p in m.parameters()), "loss": float(total)}))


if __name__ == "__main__":
    main()
