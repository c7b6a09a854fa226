# metrics/: MMD, Frechet distance, diversity, multimodality, replication
# intervals and their JSON/text reports, on plain arrays.
#
# The MMD distance GEMMs call OpenBLAS (already in the process through
# libtorch): for the 128 x 128 x 156 blocks of the MMD-A benchmark its kernels
# ran about 5x faster than Eigen's SSE2 baseline on the build machine.
find_path(DSAG_OPENBLAS_INCLUDE_DIR cblas.h
          PATH_SUFFIXES openblas-pthread openblas x86_64-linux-gnu/openblas-pthread
          REQUIRED)
find_library(DSAG_OPENBLAS_LIBRARY NAMES openblas REQUIRED)

dsag_library(metrics
  SOURCES
    mmd.cc
    exp_sum.cc
    frechet.cc
    diversity.cc
    numpy_random.cc
    replication.cc
    arrays.cc
    files.cc
    report.cc
    score.cc
    score_report.cc
    saved_real.cc
  DEPS
    dsag_core dsag_formats TBB::tbb Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
    ${DSAG_OPENBLAS_LIBRARY})
target_include_directories(dsag_metrics SYSTEM PRIVATE ${DSAG_OPENBLAS_INCLUDE_DIR})
# exp_sum.cc is written to be auto-vectorised: if-conversion needs
# -fno-trapping-math, GCC's -O2 cost model needs to allow an epilogue, and no
# FMA contraction keeps every target clone bit-identical.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(exp_sum.cc PROPERTIES COMPILE_OPTIONS
    "-fno-trapping-math;-ftree-vectorize;-fvect-cost-model=dynamic;-ffp-contract=off")
elseif(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set_source_files_properties(exp_sum.cc PROPERTIES COMPILE_OPTIONS
    "-fno-trapping-math;-ffp-contract=off")
endif()
