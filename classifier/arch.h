// The classifier architectures and their shapes, without libtorch types, so
// commands and sidecars can name them without loading torch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dsag::classifier {

// A classifier network's shape.
// - "ctrgcn", "ctrgcn-lite": the CTR-GCN family (Uason-Chen/CTR-GCN
//   model/ctrgcn.py): one TCN_GCN_unit per entry of `channels`, named l1, l2,
//   ... as the reference names them; `strides[i]` is unit i's temporal stride.
// - "a2m-gru": action2motion's evaluator (EricGuo5513/action-to-motion
//   MotionDiscriminator, the one ACTOR and MDM score HumanAct12 and UESTC
//   with): an nn.GRU of len(channels) layers of channels[0] hidden units
//   over the frames, then a `features`-wide tanh layer (the features FID
//   uses) and the class layer. `strides` is empty.
struct ArchSpec {
  std::string arch;  // "ctrgcn" | "ctrgcn-lite" | "a2m-gru"
  std::vector<int> channels;
  std::vector<int> strides;
  int features = 0;         // a2m-gru: the tanh layer's width (30); CTR-GCN: unused (its last channels)
  // a2m-gru's initial hidden state: "randn" as the reference (h0 ~ N(0, 1),
  // drawn per sequence from a generator keyed by the sequence's input, so
  // the same input always gives the same output) or "zeros".
  std::string hidden_init;
  int in_channels = 3;
  int num_person = 2;  // M
  int window = 64;     // T of the input
  double dropout = 0.0;

  bool IsGru() const { return arch == "a2m-gru"; }
  // The width of the features a forward pass returns.
  int FeatureDim() const { return IsGru() ? features : (channels.empty() ? 0 : channels.back()); }

  // "" when usable, else the reason (channels multiples of 8 except a first
  // 3-channel input, strides 1 or 2, ...).
  std::string Check() const;
};

// The reference's shape: 10 units, 64,64,64,64,128,128,128,256,256,256,
// stride 2 at units 5 and 8, T = 64.
ArchSpec CtrGcnSpec();
// The CPU default (docs/CLASSIFIER.md gives its shape, size and speed).
ArchSpec CtrGcnLiteSpec();
// action2motion's evaluator: 2 GRU layers of 128, a 30-d tanh layer, one
// actor, 60 consecutive frames.
ArchSpec A2mGruSpec();
// By name; UsageError naming the accepted ones otherwise.
ArchSpec SpecFromName(const std::string& arch);
std::vector<std::string> ArchNames();

}  // namespace dsag::classifier
