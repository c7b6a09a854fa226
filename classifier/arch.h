// The classifier architectures and their shapes, without libtorch types, so
// commands and sidecars can name them without loading torch.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dsag::classifier {

// A CTR-GCN-family network (Uason-Chen/CTR-GCN model/ctrgcn.py): one
// TCN_GCN_unit per entry of `channels`, named l1, l2, ... as the reference
// names them; `strides[i]` is unit i's temporal stride.
struct ArchSpec {
  std::string arch;  // "ctrgcn" | "ctrgcn-lite"
  std::vector<int> channels;
  std::vector<int> strides;
  int in_channels = 3;
  int num_person = 2;  // M
  int window = 64;     // T of the input
  double dropout = 0.0;

  // "" when usable, else the reason (channels multiples of 8 except a first
  // 3-channel input, strides 1 or 2, ...).
  std::string Check() const;
};

// The reference's shape: 10 units, 64,64,64,64,128,128,128,256,256,256,
// stride 2 at units 5 and 8, T = 64.
ArchSpec CtrGcnSpec();
// The CPU default (docs/CLASSIFIER.md gives its shape, size and speed).
ArchSpec CtrGcnLiteSpec();
// By name; UsageError naming the accepted ones otherwise.
ArchSpec SpecFromName(const std::string& arch);
std::vector<std::string> ArchNames();

}  // namespace dsag::classifier
