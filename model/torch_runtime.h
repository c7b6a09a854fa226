// The libtorch runtime as dsag commands set it up: version, device, threads,
// determinism. Kept free of torch types so callers need no torch headers.
#pragma once

#include <cstdint>
#include <string>

namespace dsag::model {

// libtorch's version string (e.g. "1.13.1"), or "not built" without libtorch.
std::string TorchVersion();

// "cuda (N devices)" or "cpu".
std::string TorchDevices();

// Sets libtorch's intra-op threads (it starts at 1 on Debian's build) and
// holds OpenBLAS single-threaded: libtorch's own threads do the parallel
// work, and OpenBLAS's pool, woken by each linear layer's sgemm, spun against
// them on the same cores (docs/BENCHMARKS.md: training 2-4x slower).
void SetTorchThreads(int threads);
int TorchThreads();

// Seeds libtorch's generators and asks for deterministic algorithms, so a
// training or sampling run with the same seed gives the same numbers.
void MakeTorchDeterministic(uint64_t seed);

}  // namespace dsag::model
