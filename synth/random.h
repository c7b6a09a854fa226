// Random numbers for the synthetic corpus: one independent, reproducible
// stream per (seed, sequence, purpose), so a corpus is the same whatever the
// thread count and changing one knob does not reshuffle unrelated draws.
//
// The engine is std::mt19937_64, whose output is fixed by the standard; the
// distributions are written here because the standard library's are
// implementation-defined (libstdc++ and libc++ give different numbers).
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace dsag::synth {

// SplitMix64 (Steele, Lea, Flood 2014): a bijective mixer that turns nearby
// integers into unrelated 64-bit values, used to derive seeds.
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Seed of stream `purpose` of item `index` under the corpus seed.
inline uint64_t DeriveSeed(uint64_t seed, uint64_t index, uint64_t purpose) {
  return SplitMix64(SplitMix64(SplitMix64(seed) ^ index) ^ (purpose * 0xd1b54a32d192ed03ULL));
}

class SynthRng {
 public:
  explicit SynthRng(uint64_t seed) : engine_(seed) {}

  uint64_t Next() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [lo, hi] (inclusive), by rejection so it is unbiased.
  int UniformInt(int lo, int hi) {
    const uint64_t span = static_cast<uint64_t>(static_cast<int64_t>(hi) - lo) + 1;
    const uint64_t limit = UINT64_MAX - UINT64_MAX % span;
    uint64_t x;
    do {
      x = engine_();
    } while (x >= limit);
    return lo + static_cast<int>(x % span);
  }
  bool Bernoulli(double p) { return Uniform() < p; }
  // Standard normal by Box-Muller (both values of a pair are used).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1;
    do {
      u1 = Uniform();
    } while (u1 <= 0.0);
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * M_PI * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  double Normal(double mean, double sd) { return mean + sd * Normal(); }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace dsag::synth
