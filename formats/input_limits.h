// How large an input may inflate (docs/DEVELOPING.md, "Readers"): every
// compressed member or stream (npz members, joblib/gzip pickles) is bounded
// before it is allocated, so a small file cannot make a reader allocate
// gigabytes (a 305 KB pickle inflating to 300 MB, a 360 KB npz holding a
// (30M, 3) array).
//
// Real motion data compresses a few times at most; an inflated size is
// accepted when it is at most max(floor_bytes, max_ratio x the compressed
// size) and at most max_bytes. `--max-input-bytes N` raises both the floor and
// the cap to N for inputs the user vouches for.
#pragma once

#include <cstdint>
#include <string>

namespace dsag::formats {

struct InputLimits {
  uint64_t max_bytes = uint64_t{16} << 30;   // 16 GiB: no input inflates beyond this.
  uint64_t floor_bytes = uint64_t{64} << 20;  // 64 MiB: always plausible.
  uint64_t max_ratio = 100;                   // Inflated / compressed, above the floor.
};

// The process's limits (the defaults until a command sets them).
InputLimits GetInputLimits();
void SetInputLimits(const InputLimits& limits);
// The limits for --max-input-bytes N: floor and cap N.
InputLimits InputLimitsOfMaxBytes(uint64_t max_bytes);

// The most bytes `compressed` compressed bytes may inflate to.
uint64_t MaxInflatedBytes(uint64_t compressed);
// "" when `inflated` bytes from `compressed` are plausible, else the reason,
// naming both sizes and --max-input-bytes.
std::string CheckInflatedSize(uint64_t compressed, uint64_t inflated);

}  // namespace dsag::formats
