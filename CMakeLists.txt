cmake_minimum_required(VERSION 3.25)
# C is enabled because FindHDF5 probes the C compiler wrapper.
project(dsag VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(DSAG_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(DSAG_FUZZ "Build libFuzzer targets (needs clang); otherwise fuzz targets build as corpus replay tests" OFF)
option(DSAG_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DSAG_BUILD_BENCH "Build the benchmarks" ON)
option(DSAG_WITH_TORCH "Build the libtorch parts (classifier, model)" ON)

include(cmake/DsagHelpers.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(ZLIB REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ceres REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(GIF REQUIRED)  # giflib: animated GIFs of render
if(DSAG_WITH_TORCH)
  find_package(Torch REQUIRED)
  # libtorch's intra-op threads are OpenMP's (AT_PARALLEL_OPENMP); code that
  # calls ATen's inline parallel_for must be compiled with it (classifier/).
  find_package(OpenMP REQUIRED COMPONENTS CXX)
  # Data-parallel training (model/distributed.cc) needs c10d's Gloo headers;
  # Debian's libtorch is built with libgloo-dev. Without them dsag trains in
  # one process and refuses a launcher's WORLD_SIZE > 1.
  find_package(Gloo CONFIG QUIET)
  find_path(DSAG_C10D_GLOO_HEADER torch/csrc/distributed/c10d/ProcessGroupGloo.hpp
            HINTS ${TORCH_INCLUDE_DIRS})
  if(Gloo_FOUND AND DSAG_C10D_GLOO_HEADER)
    set(DSAG_WITH_GLOO ON)
  else()
    set(DSAG_WITH_GLOO OFF)
    message(STATUS "dsag: no Gloo (libgloo-dev): data-parallel training is off")
  endif()
endif()

add_subdirectory(core)
add_subdirectory(formats)
add_subdirectory(refine)
add_subdirectory(prep)
add_subdirectory(synth)
add_subdirectory(classifier)
add_subdirectory(metrics)
add_subdirectory(model)
add_subdirectory(render)
add_subdirectory(cli)

if(DSAG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DSAG_BUILD_BENCH)
  add_subdirectory(bench)
endif()
