#include "formats/input_limits.h"

#include <algorithm>
#include <atomic>

namespace dsag::formats {

namespace {
std::atomic<uint64_t> g_max_bytes{InputLimits{}.max_bytes};
std::atomic<uint64_t> g_floor_bytes{InputLimits{}.floor_bytes};
std::atomic<uint64_t> g_max_ratio{InputLimits{}.max_ratio};
}  // namespace

InputLimits GetInputLimits() {
  InputLimits limits;
  limits.max_bytes = g_max_bytes.load();
  limits.floor_bytes = g_floor_bytes.load();
  limits.max_ratio = g_max_ratio.load();
  return limits;
}

void SetInputLimits(const InputLimits& limits) {
  g_max_bytes = limits.max_bytes;
  g_floor_bytes = limits.floor_bytes;
  g_max_ratio = limits.max_ratio;
}

InputLimits InputLimitsOfMaxBytes(uint64_t max_bytes) {
  InputLimits limits;
  limits.max_bytes = max_bytes;
  limits.floor_bytes = max_bytes;
  return limits;
}

uint64_t MaxInflatedBytes(uint64_t compressed) {
  const InputLimits l = GetInputLimits();
  const uint64_t by_ratio =
      compressed > UINT64_MAX / std::max<uint64_t>(l.max_ratio, 1) ? UINT64_MAX
                                                                   : compressed * l.max_ratio;
  return std::min(l.max_bytes, std::max(l.floor_bytes, by_ratio));
}

std::string CheckInflatedSize(uint64_t compressed, uint64_t inflated) {
  const uint64_t limit = MaxInflatedBytes(compressed);
  if (inflated <= limit) return "";
  return "inflates to " + std::to_string(inflated) + " bytes from " + std::to_string(compressed) +
         " compressed, more than the " + std::to_string(limit) +
         " bytes such an input can plausibly hold (a decompression bomb?); give "
         "--max-input-bytes N to accept inputs up to N bytes";
}

}  // namespace dsag::formats
