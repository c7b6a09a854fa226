// OpenBLAS single-threaded for the lifetime of the guard, for code that runs
// one sgemm per task spread over its own threads (libtorch's or oneTBB's:
// nested BLAS threads would oversubscribe the cores); the previous count
// comes back on scope exit, exceptions included. Header only: for targets
// that link OpenBLAS (metrics/, classifier/).
#pragma once

#include <cblas.h>

namespace dsag::core {

class SingleThreadedBlas {
 public:
  SingleThreadedBlas() : previous_(openblas_get_num_threads()) { openblas_set_num_threads(1); }
  ~SingleThreadedBlas() { openblas_set_num_threads(previous_); }
  SingleThreadedBlas(const SingleThreadedBlas&) = delete;
  SingleThreadedBlas& operator=(const SingleThreadedBlas&) = delete;

 private:
  int previous_;
};

}  // namespace dsag::core
