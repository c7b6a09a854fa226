#include "metrics/numpy_random.h"

#include <fmt/core.h>

#include "core/error.h"

namespace dsag::metrics {

int64_t LegacyRandomState::RandInt(int64_t high) {
  if (high < 1 || high > (int64_t{1} << 32))
    throw core::UsageError(fmt::format("randint(0, {}): high must be in [1, 2^32]", high));
  const uint64_t range = static_cast<uint64_t>(high - 1);  // Inclusive maximum.
  if (range == 0) return 0;
  if (range == 0xFFFFFFFFull) return NextUint32();
  uint64_t mask = range;
  mask |= mask >> 1;
  mask |= mask >> 2;
  mask |= mask >> 4;
  mask |= mask >> 8;
  mask |= mask >> 16;
  uint64_t value;
  while ((value = (NextUint32() & mask)) > range) {
  }
  return static_cast<int64_t>(value);
}

}  // namespace dsag::metrics
