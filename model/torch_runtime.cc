#include "model/torch_runtime.h"

#ifdef DSAG_WITH_TORCH
#include <ATen/Parallel.h>
#include <torch/cuda.h>
#include <torch/utils.h>
#include <torch/version.h>
#endif

#ifdef DSAG_WITH_TORCH
// OpenBLAS's own call (libtorch's BLAS on Debian); declared here so that this
// file needs no cblas.h.
extern "C" void openblas_set_num_threads(int num_threads);
#endif

namespace dsag::model {

#ifdef DSAG_WITH_TORCH
std::string TorchVersion() { return TORCH_VERSION; }

std::string TorchDevices() {
  if (torch::cuda::is_available())
    return "cuda (" + std::to_string(torch::cuda::device_count()) + " devices)";
  return "cpu";
}

void SetTorchThreads(int threads) {
  if (threads > 0) at::set_num_threads(threads);
  openblas_set_num_threads(1);
}

int TorchThreads() { return at::get_num_threads(); }

void MakeTorchDeterministic(uint64_t seed) {
  torch::manual_seed(seed);
  at::globalContext().setDeterministicAlgorithms(true, /*warn_only=*/true);
}
#else
std::string TorchVersion() { return "not built"; }
std::string TorchDevices() { return "none"; }
void SetTorchThreads(int) {}
int TorchThreads() { return 0; }
void MakeTorchDeterministic(uint64_t) {}
#endif

}  // namespace dsag::model
