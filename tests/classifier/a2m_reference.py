"""A restatement of action2motion's evaluator for the interop tests:
EricGuo5513/action-to-motion's MotionDiscriminator, as ACTOR and MDM reuse
it for HumanAct12 (their copy picks the GRU output at each clip's last valid
frame; for full-length clips that is the last one): nn.GRU(input, hidden, layers),
linear1 (hidden -> 30) with tanh as the features, linear2 (30 -> classes).
The input is (bs, joints, 3, frames), flattened to (frames, bs, joints*3);
the initial hidden state is `hidden_unit` when given, else N(0, 1) as the
reference draws it on every call.
"""
import torch
import torch.nn as nn


class MotionDiscriminator(nn.Module):
    def __init__(self, input_size, hidden_size=128, hidden_layer=2, output_size=12):
        super().__init__()
        self.input_size = input_size
        self.hidden_size = hidden_size
        self.hidden_layer = hidden_layer
        self.recurrent = nn.GRU(input_size, hidden_size, hidden_layer)
        self.linear1 = nn.Linear(hidden_size, 30)
        self.linear2 = nn.Linear(30, output_size)

    def _last(self, motion, hidden_unit):
        bs, njoints, nfeats, num_frames = motion.shape
        seq = motion.reshape(bs, njoints * nfeats, num_frames).permute(2, 0, 1)
        if hidden_unit is None:
            hidden_unit = torch.randn(self.hidden_layer, bs, self.hidden_size)
        gru_o, _ = self.recurrent(seq.float(), hidden_unit)
        return gru_o[-1, :, :]

    def features(self, motion, hidden_unit=None):
        # MotionDiscriminatorForFID.forward
        return torch.tanh(self.linear1(self._last(motion, hidden_unit)))

    def forward(self, motion, hidden_unit=None):
        return self.linear2(self.features(motion, hidden_unit))
