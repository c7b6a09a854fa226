// NumPy's legacy RandomState stream (numpy.random.RandomState / np.random.*),
// reproduced so that sampled metrics equal the reference implementations'
// numbers for the same seed (PROTOCOL.md §5).
//
// RandomState(seed) seeds MT19937 with init_genrand(seed), which is exactly
// std::mt19937(seed). randint(low, high) with high - low - 1 < 2^32 - 1 (the
// default int64 dtype, scalar or with size=) draws 32-bit outputs, masks them
// with the smallest 2^k - 1 covering the range and rejects values above it; a
// range of one value consumes no output.
#pragma once

#include <cstdint>
#include <random>

namespace dsag::metrics {

class LegacyRandomState {
 public:
  // Seeds as RandomState(seed) does for an integer seed in [0, 2^32 - 1].
  explicit LegacyRandomState(uint32_t seed) : engine_(seed) {}

  // One 32-bit output of the generator (RandomState's genrand_int32).
  uint32_t NextUint32() { return static_cast<uint32_t>(engine_()); }

  // randint(0, high) for 1 <= high <= 2^32; throws core::UsageError otherwise.
  int64_t RandInt(int64_t high);

 private:
  std::mt19937 engine_;
};

}  // namespace dsag::metrics
