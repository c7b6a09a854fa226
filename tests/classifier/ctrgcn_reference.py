"""CTR-GCN restated in PyTorch, module for module and name for name as
Uason-Chen/CTR-GCN model/ctrgcn.py builds it (Model, TCN_GCN_unit, unit_gcn,
CTRGC, MultiScale_TemporalConv, unit_tcn), with the unit list configurable
so the same code is dsag's ctrgcn (the reference's 10 units) and
ctrgcn-lite. The interchange tests load dsag's exported weights into it with
load_state_dict(strict=True) and compare logits; the benchmark times it.
"""
import numpy as np
import torch
import torch.nn as nn

CTRGCN = dict(channels=[64, 64, 64, 64, 128, 128, 128, 256, 256, 256],
              strides=[1, 1, 1, 1, 2, 1, 1, 2, 1, 1])
CTRGCN_LITE = dict(channels=[16, 32, 32, 64], strides=[2, 1, 2, 1])  # window 32


def spatial_graph(parents):
    """tools.get_spatial_graph with inward = child -> parent edges."""
    v = len(parents)
    def edge2mat(link):
        a = np.zeros((v, v))
        for i, j in link:
            a[j, i] = 1
        return a
    def normalize(a):
        d = a.sum(0)
        dn = np.zeros((v, v))
        for i in range(v):
            if d[i] > 0:
                dn[i, i] = 1.0 / d[i]
        return a @ dn
    inward = [(j, p) for j, p in enumerate(parents) if p >= 0]
    outward = [(p, j) for j, p in inward]
    return np.stack((edge2mat([(i, i) for i in range(v)]), normalize(edge2mat(inward)),
                     normalize(edge2mat(outward))))


class TemporalConv(nn.Module):
    def __init__(self, cin, cout, k, stride=1, dilation=1):
        super().__init__()
        pad = (k + (k - 1) * (dilation - 1) - 1) // 2
        self.conv = nn.Conv2d(cin, cout, (k, 1), padding=(pad, 0), stride=(stride, 1),
                              dilation=(dilation, 1))
        self.bn = nn.BatchNorm2d(cout)

    def forward(self, x):
        return self.bn(self.conv(x))


class MultiScale_TemporalConv(nn.Module):
    def __init__(self, cin, cout, kernel_size=5, stride=1, dilations=(1, 2)):
        super().__init__()
        nb = len(dilations) + 2
        bc = cout // nb
        self.branches = nn.ModuleList([
            nn.Sequential(nn.Conv2d(cin, bc, 1), nn.BatchNorm2d(bc), nn.ReLU(inplace=True),
                          TemporalConv(bc, bc, kernel_size, stride, d)) for d in dilations])
        self.branches.append(nn.Sequential(
            nn.Conv2d(cin, bc, 1), nn.BatchNorm2d(bc), nn.ReLU(inplace=True),
            nn.MaxPool2d((3, 1), stride=(stride, 1), padding=(1, 0)), nn.BatchNorm2d(bc)))
        self.branches.append(nn.Sequential(nn.Conv2d(cin, bc, 1, stride=(stride, 1)),
                                           nn.BatchNorm2d(bc)))

    def forward(self, x):
        return torch.cat([b(x) for b in self.branches], dim=1)


class CTRGC(nn.Module):
    def __init__(self, cin, cout):
        super().__init__()
        rel = 8 if cin in (3, 9) else cin // 8
        self.conv1 = nn.Conv2d(cin, rel, 1)
        self.conv2 = nn.Conv2d(cin, rel, 1)
        self.conv3 = nn.Conv2d(cin, cout, 1)
        self.conv4 = nn.Conv2d(rel, cout, 1)
        self.tanh = nn.Tanh()

    def forward(self, x, A, alpha):
        x1, x2, x3 = self.conv1(x).mean(-2), self.conv2(x).mean(-2), self.conv3(x)
        x1 = self.tanh(x1.unsqueeze(-1) - x2.unsqueeze(-2))
        x1 = self.conv4(x1) * alpha + A.unsqueeze(0).unsqueeze(0)
        return torch.einsum('ncuv,nctv->nctu', x1, x3)


class unit_tcn(nn.Module):
    def __init__(self, cin, cout, kernel_size=1, stride=1):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, (kernel_size, 1), padding=((kernel_size - 1) // 2, 0),
                              stride=(stride, 1))
        self.bn = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x):
        return self.bn(self.conv(x))


class unit_gcn(nn.Module):
    def __init__(self, cin, cout, A):
        super().__init__()
        self.convs = nn.ModuleList([CTRGC(cin, cout) for _ in range(A.shape[0])])
        if cin != cout:
            self.down = nn.Sequential(nn.Conv2d(cin, cout, 1), nn.BatchNorm2d(cout))
        else:
            self.down = lambda x: x
        self.PA = nn.Parameter(torch.from_numpy(A.astype(np.float32)))
        self.alpha = nn.Parameter(torch.zeros(1))
        self.bn = nn.BatchNorm2d(cout)
        self.soft = nn.Softmax(-2)
        self.relu = nn.ReLU(inplace=True)

    def forward(self, x):
        y = None
        for i, conv in enumerate(self.convs):
            z = conv(x, self.PA[i], self.alpha)
            y = z + y if y is not None else z
        y = self.bn(y)
        y += self.down(x)
        return self.relu(y)


class TCN_GCN_unit(nn.Module):
    def __init__(self, cin, cout, A, stride=1, residual=True):
        super().__init__()
        self.gcn1 = unit_gcn(cin, cout, A)
        self.tcn1 = MultiScale_TemporalConv(cout, cout, stride=stride)
        self.relu = nn.ReLU(inplace=True)
        if not residual:
            self.residual = lambda x: 0
        elif cin == cout and stride == 1:
            self.residual = lambda x: x
        else:
            self.residual = unit_tcn(cin, cout, kernel_size=1, stride=stride)

    def forward(self, x):
        return self.relu(self.tcn1(self.gcn1(x)) + self.residual(x))


class Model(nn.Module):
    def __init__(self, num_class, parents, num_person=2, channels=None, strides=None):
        super().__init__()
        channels = channels or CTRGCN['channels']
        strides = strides or CTRGCN['strides']
        A = spatial_graph(parents)
        v = len(parents)
        self.num_point = v
        self.data_bn = nn.BatchNorm1d(num_person * 3 * v)
        cin = 3
        for i, (c, s) in enumerate(zip(channels, strides)):
            setattr(self, 'l%d' % (i + 1), TCN_GCN_unit(cin, c, A, stride=s, residual=i != 0))
            cin = c
        self.units = len(channels)
        self.fc = nn.Linear(cin, num_class)

    def features(self, x):
        N, C, T, V, M = x.size()
        x = x.permute(0, 4, 3, 1, 2).contiguous().view(N, M * V * C, T)
        x = self.data_bn(x)
        x = x.view(N, M, V, C, T).permute(0, 1, 3, 4, 2).contiguous().view(N * M, C, T, V)
        for i in range(self.units):
            x = getattr(self, 'l%d' % (i + 1))(x)
        c_new = x.size(1)
        return x.view(N, M, c_new, -1).mean(3).mean(1)

    def forward(self, x):
        return self.fc(self.features(x))
