#pragma once

// ATen's parallel_for, for the classifier's own kernels. Debian's libtorch is
// built with OpenMP (AT_PARALLEL_OPENMP), and ATen's parallel_for is inline:
// its `#pragma omp parallel` is compiled into the caller. A translation unit
// built without -fopenmp ignores the pragma and runs every range on one
// thread while libtorch's own workers spin (the fused GRU and the CTR-GC
// relation products ran that way until the guard below existed).
#include <ATen/Parallel.h>

#if AT_PARALLEL_OPENMP && !defined(_OPENMP)
#error "ATen's parallel_for would run serially here: compile this file with OpenMP (OpenMP::OpenMP_CXX)"
#endif
