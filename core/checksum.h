// FNV-1a 64-bit, the checksum of content keys (dataset and set checksums, the
// real-feature cache key): cheap, stable across platforms, not cryptographic.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

namespace dsag::core {

inline constexpr uint64_t kFnvOffset = 0xcbf29ce484222325ull;

// Continues hash `h` over `n` bytes.
inline uint64_t Fnv1a64(uint64_t h, const void* data, size_t n) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

// "fnv1a64:" and 16 hex digits.
inline std::string FnvText(uint64_t h) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "fnv1a64:%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace dsag::core
