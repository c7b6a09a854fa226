#include "classifier/arch.h"

#include "core/error.h"

namespace dsag::classifier {

std::string ArchSpec::Check() const {
  if (channels.empty()) return "channels is empty";
  if (IsGru()) {
    if (!strides.empty()) return "a2m-gru has no strides (its channels are the GRU layers' widths)";
    if (channels.size() > 8) return "a2m-gru takes 1..8 GRU layers";
    for (size_t i = 0; i < channels.size(); ++i)
      if (channels[i] != channels[0] || channels[i] < 1 || channels[i] > 4096)
        return "channels[" + std::to_string(i) + "] = " + std::to_string(channels[i]) +
               ": a2m-gru's layers share one hidden width in 1..4096";
    if (features < 1 || features > 4096) return "features must be in 1..4096";
    if (hidden_init != "randn" && hidden_init != "zeros") return "hidden_init must be randn or zeros";
  } else if (channels.size() != strides.size()) {
    return "channels and strides differ in length";
  }
  for (size_t i = 0; i < channels.size() && !IsGru(); ++i) {
    // MultiScale_TemporalConv splits the output into 4 branches; CTRGC's
    // relation channels are in/8 (in = the previous unit's output).
    if (channels[i] <= 0 || channels[i] % 8 != 0)
      return "channels[" + std::to_string(i) + "] = " + std::to_string(channels[i]) +
             ": expected a positive multiple of 8";
    if (strides[i] != 1 && strides[i] != 2)
      return "strides[" + std::to_string(i) + "] = " + std::to_string(strides[i]) +
             ": expected 1 or 2";
  }
  if (in_channels != 3) return "in_channels must be 3 (x, y, z)";
  if (num_person < 1 || num_person > 8) return "num_person must be in 1..8";
  if (window < 8 || window > 4096) return "window must be in 8..4096";
  if (!(dropout >= 0.0 && dropout < 1.0)) return "dropout must be in [0, 1)";
  return "";
}

ArchSpec CtrGcnSpec() {
  ArchSpec s;
  s.arch = "ctrgcn";
  s.channels = {64, 64, 64, 64, 128, 128, 128, 256, 256, 256};
  s.strides = {1, 1, 1, 1, 2, 1, 1, 2, 1, 1};
  return s;
}

ArchSpec CtrGcnLiteSpec() {
  ArchSpec s;
  s.arch = "ctrgcn-lite";
  // Four units, the first strided, on 32 frames: the CPU-speed shape
  // (docs/CLASSIFIER.md). On the 20-class synthetic corpus it reaches 0.853
  // top-1, short of the 0.95 target; wider units reach more but infer below
  // 200 sequences/s (docs/BENCHMARKS.md).
  s.channels = {16, 32, 32, 64};
  s.strides = {2, 1, 2, 1};
  s.window = 32;
  return s;
}

ArchSpec A2mGruSpec() {
  ArchSpec s;
  s.arch = "a2m-gru";
  // MotionDiscriminator(input_size, hidden_size=128, hidden_layer=2), the
  // 30-d linear1, and its input: one actor, 60 frames.
  s.channels = {128, 128};
  s.features = 30;
  s.hidden_init = "randn";
  s.num_person = 1;
  s.window = 60;
  return s;
}

std::vector<std::string> ArchNames() { return {"ctrgcn", "ctrgcn-lite", "a2m-gru"}; }

ArchSpec SpecFromName(const std::string& arch) {
  if (arch == "ctrgcn") return CtrGcnSpec();
  if (arch == "ctrgcn-lite") return CtrGcnLiteSpec();
  if (arch == "a2m-gru") return A2mGruSpec();
  throw core::UsageError("--arch: '" + arch + "' is not an architecture; expected ctrgcn, ctrgcn-lite or a2m-gru");
}

}  // namespace dsag::classifier
